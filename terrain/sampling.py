"""Random queries for a map: the draw every map set's queries come from (families, real DEMs, imports).

:func:`sample_query` draws start and goal cells at a given distance apart, never on a no-go cell,
and keeps only queries whose goal the start reaches (the exact cost-to-go is finite).

The work is bounded before any search: a map on which no two cells with a passable move lie the
asked distance apart (every move too steep, or a passable island too small) fails at once, without
a draw; otherwise at most :data:`_MAX_DRAWS` draws are made, and a draw is searched only when a
passable move leaves its start and one enters its goal (:func:`terrain.graph.move_ends`). Neither
changes a query the sampler returns: the draws are the same, only draws that have no path are
skipped.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from terrain.cost import PaperCost
from terrain.graph import move_ends, query_optimum
from terrain.kernels import lower_bound_at
from terrain.maps import TerrainMap
from terrain.moves import Cell
from terrain.plumbing.errors import QueryError
from terrain.query import Query

_MAX_DRAWS = 100_000
"""Draws of (start, goal) before the sampler gives up."""

_last_ends: list[tuple[TerrainMap, tuple[np.ndarray, np.ndarray]]] = []
"""The last map sampled and its :func:`terrain.graph.move_ends` (a pass over every move of the map),
kept for the next query on the same map object: a set's queries are drawn map by map."""


def _passable_ends(terrain: TerrainMap) -> tuple[np.ndarray, np.ndarray]:
    if not (_last_ends and _last_ends[0][0] is terrain):
        _last_ends[:] = [(terrain, move_ends(terrain, PaperCost()))]
    return _last_ends[0][1]


QueryFilter = Callable[[Cell, Cell], bool]
"""``accept(start, goal)``: whether :func:`sample_query` may return that query."""


def sample_query(
    terrain: TerrainMap,
    query_id: str,
    rng: np.random.Generator,
    min_distance_m: float,
    max_distance_m: float = float("inf"),
    candidates: int = 1,
    taken: set[tuple[Cell, Cell]] | None = None,
    accept: QueryFilter | None = None,
) -> Query:
    """A random query whose goal is reachable and whose start-goal distance is in range.

    Start and goal are never no-go cells, and ``accept(start, goal)`` must hold where given.
    Of ``candidates`` such draws, the one with the largest ratio of optimum to
    :func:`terrain.cost.cost_lower_bound` wins. ``taken`` (start, goal) pairs are skipped
    and the new one is added to it.
    """
    taken = set() if taken is None else taken
    model = PaperCost()  # each draw's optimum is a lazy search: the map is never priced whole
    leaves, enters = _passable_ends(terrain)
    _check_ends(terrain, leaves, enters, min_distance_m)
    best: tuple[float, Cell, Cell] | None = None
    found = 0
    for _ in range(_MAX_DRAWS):
        if found == candidates:
            break
        start = (int(rng.integers(terrain.rows)), int(rng.integers(terrain.cols)))
        goal = (int(rng.integers(terrain.rows)), int(rng.integers(terrain.cols)))
        distance = terrain.cell_size * float(np.hypot(start[0] - goal[0], start[1] - goal[1]))
        if not min_distance_m <= distance <= max_distance_m or (start, goal) in taken:
            continue
        if (
            terrain.is_nogo(start)
            or terrain.is_nogo(goal)
            or (start != goal and not (leaves[start] and enters[goal]))  # no path: no search
            or (accept is not None and not accept(start, goal))
        ):
            continue
        optimum = query_optimum(terrain, start, goal, model)
        if optimum is None:
            continue
        found += 1
        ratio = float(optimum / lower_bound_at(terrain, goal, model, [start[0]], [start[1]])[0])
        if best is None or ratio > best[0]:
            best = (ratio, start, goal)
    if best is None:
        raise QueryError(
            f"map {terrain.name!r}: no reachable start/goal {min_distance_m:g}..{max_distance_m:g} m apart "
            f"in {_MAX_DRAWS} draws"
        )
    taken.add((best[1], best[2]))
    return Query(terrain.name, query_id, best[1], best[2])


def _check_ends(terrain: TerrainMap, leaves: np.ndarray, enters: np.ndarray, min_distance_m: float) -> None:
    """A one-line :class:`QueryError` when no start (a cell a passable move leaves) and goal (a cell
    one enters) could lie ``min_distance_m`` apart: their bounding boxes' farthest corners are closer."""
    if not leaves.any():
        raise QueryError(
            f"map {terrain.name!r}: no reachable start/goal: no passable move on the map "
            "(every move is too steep or enters a no-go cell)"
        )
    starts, goals = np.nonzero(leaves), np.nonzero(enters)
    span = [max(s.max() - g.min(), g.max() - s.min()) for s, g in zip(starts, goals, strict=True)]
    farthest = terrain.cell_size * float(np.hypot(*span))
    if farthest < min_distance_m:
        raise QueryError(
            f"map {terrain.name!r}: no reachable start/goal {min_distance_m:g} m apart: the cells with a "
            f"passable move lie at most {farthest:g} m apart"
        )
