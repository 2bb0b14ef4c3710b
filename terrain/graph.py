"""The map as a weighted 8-connected graph, and exact costs-to-go on it.

Node ``r * cols + c`` is cell ``(r, c)``; each passable move is an edge weighted by the
shared model's cost. :func:`cost_to_go` runs one Dijkstra from the goal over the
reversed graph and so gives the optimal Cost from *every* cell to the goal at once:
the reference optimum of a query, and the expert's next move for LOPA's
expert-guided training.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph

from terrain.cost import CostModel, EdgeCosts, PaperCost
from terrain.maps import TerrainMap
from terrain.moves import MOVE_ARRAY, Cell


def grid_graph(
    terrain: TerrainMap, model: CostModel | None = None, edges: EdgeCosts | None = None
) -> scipy.sparse.csr_matrix:
    """The directed graph of passable moves, weighted by Cost, as a CSR matrix (nodes x nodes).

    ``edges`` are the map's priced moves when the caller has them already (pricing a map is
    the costliest part of building the graph); otherwise they are computed with ``model``.
    """
    edges = edges if edges is not None else (model or PaperCost()).edge_costs(terrain)
    rows, cols = terrain.shape
    action, r, c = np.nonzero(edges.passable)
    src = r * cols + c
    dst = (r + MOVE_ARRAY[action, 0]) * cols + (c + MOVE_ARRAY[action, 1])
    n = rows * cols
    return scipy.sparse.csr_matrix((edges.cost[action, r, c], (src, dst)), shape=(n, n))


def reversed_graph(
    terrain: TerrainMap, model: CostModel | None = None, edges: EdgeCosts | None = None
) -> scipy.sparse.csr_matrix:
    """:func:`grid_graph` with every move reversed (CSR): what :func:`cost_to_go` searches from the goal."""
    return grid_graph(terrain, model, edges).T.tocsr()


def cost_to_go(
    terrain: TerrainMap,
    goal: Cell,
    model: CostModel | None = None,
    edges: EdgeCosts | None = None,
    reverse: scipy.sparse.csr_matrix | None = None,
) -> np.ndarray:
    """Optimal Cost from every cell to ``goal``, shape (rows, cols); ``inf`` where unreachable.

    ``reverse``: the map's :func:`reversed_graph` when the caller keeps it (building it takes about
    three times as long as the search on a 1000 x 1000 map, measured: 1.33 s against 0.40 s).
    """
    graph = reverse if reverse is not None else reversed_graph(terrain, model, edges)
    rows, cols = terrain.shape
    dist = scipy.sparse.csgraph.dijkstra(graph, directed=True, indices=goal[0] * cols + goal[1])
    return dist.reshape(rows, cols)


def move_values(edges: EdgeCosts, to_go: np.ndarray) -> np.ndarray:
    """``Q*(s, a) = cost(s, a) + V*(s')`` for every move, shape (8, rows, cols); ``inf`` if impassable."""
    rows, cols = to_go.shape
    padded = np.pad(to_go, 1, constant_values=np.inf)
    values = np.empty_like(edges.cost)
    for a, (dr, dc) in enumerate(MOVE_ARRAY):
        values[a] = edges.cost[a] + padded[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
    return values


def best_moves(
    terrain: TerrainMap, to_go: np.ndarray, model: CostModel | None = None, edges: EdgeCosts | None = None
) -> np.ndarray:
    """For every cell, the action of an optimal next move given ``to_go``; -1 at the goal or if stuck.

    ``to_go`` is :func:`cost_to_go`'s result; the action minimises ``cost(move) + to_go[next]``.
    ``edges`` as in :func:`grid_graph`.
    """
    edges = edges if edges is not None else (model or PaperCost()).edge_costs(terrain)
    total = move_values(edges, to_go)
    action = np.argmin(total, axis=0)
    stuck = ~np.isfinite(np.min(total, axis=0)) | (to_go == 0)
    return np.where(stuck, -1, action)


def follow_moves(actions: np.ndarray, start: Cell, goal: Cell, max_moves: int | None = None) -> list[Cell]:
    """The cells from ``start`` along ``actions`` (each cell's action id, as :func:`best_moves`
    gives them; -1: no move) up to ``goal``, included: the walk stops there, at a cell without a
    move, or after ``max_moves`` moves."""
    path, goal = [(int(start[0]), int(start[1]))], (int(goal[0]), int(goal[1]))
    while path[-1] != goal and (max_moves is None or len(path) <= max_moves):
        action = int(actions[path[-1]])
        if action < 0:
            break
        path.append((path[-1][0] + int(MOVE_ARRAY[action, 0]), path[-1][1] + int(MOVE_ARRAY[action, 1])))
    return path


def optimal_path(terrain: TerrainMap, start: Cell, goal: Cell, model: CostModel | None = None) -> list[Cell]:
    """An optimal path from ``start`` to ``goal`` under ``model`` (default: the paper's), empty if the
    goal is unreachable: :func:`best_moves` followed from the start."""
    edges = (model or PaperCost()).edge_costs(terrain)
    to_go = cost_to_go(terrain, goal, model, edges)
    if not np.isfinite(to_go[start]):
        return []
    return follow_moves(best_moves(terrain, to_go, model, edges), start, goal)
