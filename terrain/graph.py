"""Exact costs-to-go on the map's 8-connected graph: the optimum of a query and the expert's values.

Node ``r * cols + c`` is cell ``(r, c)``; each passable move is an edge weighted by the shared
model's cost. :func:`cost_to_go` runs one Dijkstra from the goal over the reversed moves and so
gives the optimal Cost from *every* cell to the goal at once (the expert's next move for LOPA's
expert-guided training); :func:`query_optimum` runs the same search and stops when the start is
settled (the reference optimum of a query, contract section 2.5).

The search is compiled (numba) and prices each move when it relaxes it, with the model's kernel
(:mod:`terrain.kernels`; a model without one is priced for the whole map first, and a caller that
has the map's :class:`~terrain.cost.EdgeCosts` may pass them). It is a code path of its own, not
the planners' search core, so the optimum that scores A* does not share A*'s code. It gives
scipy's Dijkstra's numbers to the last bit: in floating point, Dijkstra's settled value of a cell is
the least over its moves of ``fl(value of the next cell + cost of the move)``, whatever the order
cells are settled in, so two exact implementations over the same move costs agree
(``tests/test_oracle.py`` checks it against :func:`grid_graph` and scipy on the shipped maps).
Its memory is the distances (8 bytes a cell), the heap positions (4) and the heap, touched only
where the search goes; the (8, rows, cols) price arrays and scipy's CSR graph (about 200 bytes a
cell between them) are never built.
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.sparse

from terrain.cost import CostModel, EdgeCosts, PaperCost
from terrain.kernels import lower_bound, map_pricing, octile, step_cost
from terrain.maps import TerrainMap
from terrain.moves import MOVE_ARRAY, Cell
from terrain.plumbing.errors import LopaBenchError


def grid_graph(
    terrain: TerrainMap, model: CostModel | None = None, edges: EdgeCosts | None = None
) -> scipy.sparse.csr_matrix:
    """The directed graph of passable moves, weighted by Cost, as a CSR matrix (nodes x nodes).

    For scipy's graph algorithms (the environment's connectivity check, the tests' cross-check of
    the compiled Dijkstra). ``edges`` are the map's priced moves when the caller has them already;
    otherwise they are computed with ``model``.
    """
    edges = edges if edges is not None else (model or PaperCost()).edge_costs(terrain)
    rows, cols = terrain.shape
    action, r, c = np.nonzero(edges.passable)
    src = r * cols + c
    dst = (r + MOVE_ARRAY[action, 0]) * cols + (c + MOVE_ARRAY[action, 1])
    n = rows * cols
    return scipy.sparse.csr_matrix((edges.cost[action, r, c], (src, dst)), shape=(n, n))


@numba.njit(cache=True)
def _heap_up(heap_d: np.ndarray, heap_node: np.ndarray, slot: np.ndarray, i: int) -> None:
    while i > 0:
        up = (i - 1) >> 1
        if heap_d[up] <= heap_d[i]:
            return
        heap_d[i], heap_d[up] = heap_d[up], heap_d[i]
        heap_node[i], heap_node[up] = heap_node[up], heap_node[i]
        slot[heap_node[i]], slot[heap_node[up]] = i + 1, up + 1
        i = up


@numba.njit(cache=True)
def _heap_down(heap_d: np.ndarray, heap_node: np.ndarray, slot: np.ndarray, size: int) -> None:
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            return
        if child + 1 < size and heap_d[child + 1] < heap_d[child]:
            child += 1
        if heap_d[i] <= heap_d[child]:
            return
        heap_d[i], heap_d[child] = heap_d[child], heap_d[i]
        heap_node[i], heap_node[child] = heap_node[child], heap_node[i]
        slot[heap_node[i]], slot[heap_node[child]] = i + 1, child + 1
        i = child


@numba.njit(cache=True)
def _reverse_dijkstra(pricing: tuple, goal: int, stop: int, dist: np.ndarray, slot: np.ndarray) -> None:
    """Dijkstra from ``goal`` over the reversed moves until ``stop`` is settled (``-1``: every cell).

    ``dist[u]`` becomes the least Cost from ``u`` to the goal where ``slot[u] != 0`` (``-1``: settled,
    ``k + 1``: open in heap slot ``k``); ``slot`` starts as zeros. A settled cell ``v`` relaxes every
    move ``u -> v`` into it, priced by :func:`terrain.kernels.step_cost` when it is relaxed.
    """
    z = pricing[3]
    moves = pricing[6]
    rows, cols = z.shape
    heap_d = np.empty(rows * cols)
    heap_node = np.empty(rows * cols, dtype=np.int32)
    heap_d[0], heap_node[0], dist[goal], slot[goal] = 0.0, goal, 0.0, 1
    size = 1
    while size > 0:
        v = heap_node[0]
        dv = heap_d[0]
        size -= 1
        if size > 0:
            heap_d[0], heap_node[0] = heap_d[size], heap_node[size]
            slot[heap_node[0]] = 1
            _heap_down(heap_d, heap_node, slot, size)
        slot[v] = -1
        if v == stop:
            return
        vr, vc = v // cols, v % cols
        for a in range(8):
            ur, uc = vr - moves[a, 0], vc - moves[a, 1]
            if ur < 0 or uc < 0 or ur >= rows or uc >= cols:
                continue
            u = ur * cols + uc
            seen = slot[u]
            if seen == -1:
                continue
            step = step_cost(pricing, a, ur, uc)
            if step == np.inf:
                continue
            nd = dv + step
            if seen == 0:
                heap_d[size], heap_node[size] = nd, u
                size += 1
                slot[u] = size
                dist[u] = nd
                _heap_up(heap_d, heap_node, slot, size - 1)
            elif nd < dist[u]:
                dist[u] = nd
                heap_d[seen - 1] = nd
                _heap_up(heap_d, heap_node, slot, seen - 1)


ROUNDING = 2.0**-52
"""Twice the unit roundoff of float64: the margin per move of :func:`heuristic_margin`."""


def heuristic_margin(cells: int) -> float:
    """The relative margin ``eps`` by which the oracle's reverse A* lowers its heuristic on a map of
    ``cells`` cells: a cell ``u`` reached at Cost ``g`` to the goal gets the priority
    ``g + max(0, h - eps * (g + h))``, ``h`` the model's lower bound from the start, and the start
    itself (``h = 0``) keeps ``g``.

    Why it keeps the optimum exact: the oracle must return Dijkstra's value ``D``, the floating-point
    sum along an optimal path ``p`` of its ``M <= cells`` moves, added from the goal. A* stops when it
    settles the start, so it is exact when, each time a costlier value ``D' > D`` of the start is
    about to be settled, some open cell ``n`` of ``p`` holding its own exact value ``g`` has a
    priority ``<= D``. In real numbers ``g + h(n) <= g + R``, ``R`` the Cost of ``p`` from the start
    to ``n``, since the bound is admissible. In floating point, ``D`` is ``g`` plus ``R`` added move
    by move, each addition rounded by at most half an ulp of a partial sum ``<= D``: ``D >= g + R -
    M u D`` (``u = 2**-53``); ``h`` itself comes out a few ulps high (``<= 8 u D``), and the priority's
    own addition one more. So ``g + h`` may exceed ``D`` by ``(M + 9) u D``, which grows with the
    path, not with ``h``: a fixed relative shrink of ``h`` (the ``1 - 1e-12`` this replaced) is not
    enough on paths of ``10**4`` moves and more when the bound is tight and ``n`` lies near the start
    (``h`` small, ``D`` large). With ``eps = (cells + 16) * 2**-52``, twice ``(M + 9) u`` at least:
    where ``g + h`` is within that of ``D`` (the only place it matters), ``eps * (g + h) >= (M + 9) u
    D``, so the priority is at most ``D``; elsewhere it is below ``D`` already. On a 100 x 100 map
    ``eps`` is 2.2e-12, on an 8000 x 8000 one 1.4e-8: the priorities move by that share, so the
    search opens about the cells it opened before. With no margin a flat 3 x 6000 map settles a start
    one ulp high (``tests/test_oracle.py``); no query found since (48 long ones tried) made the old
    fixed shrink err, so its replacement rests on this argument, not on a failure seen."""
    return (cells + 16) * ROUNDING


@numba.njit(cache=True)
def _reverse_astar(
    pricing: tuple, bound: tuple, goal: int, start: int, dist: np.ndarray, slot: np.ndarray, eps: float
) -> None:
    """A* from ``goal`` over the reversed moves until ``start`` is settled: :func:`_reverse_dijkstra`
    with each cell's priority its Cost to the goal plus a lower bound of the Cost from the start to
    it (``bound``: the model's kernel kind, constants and cell size), so the search spreads towards
    the start instead of in every direction. A cell reached again more cheaply after it was settled
    is opened again, so the Cost found at the start is the optimum whenever the bound is admissible
    (it is consistent too, so that never happens in exact arithmetic). ``eps`` lowers the bound so
    that rounding cannot end the search on a Cost above the optimum (:func:`heuristic_margin`)."""
    z = pricing[3]
    moves = pricing[6]
    kind, coef, cell_size = bound
    rows, cols = z.shape
    sr, sc = start // cols, start % cols
    heap_f = np.empty(rows * cols)
    heap_node = np.empty(rows * cols, dtype=np.int32)
    dist[goal], slot[goal] = 0.0, 1
    heap_node[0] = goal
    h0 = lower_bound(
        kind,
        coef,
        octile(cell_size, sr, sc, goal // cols, goal % cols),
        z[goal // cols, goal % cols] - z[sr, sc],
    )
    heap_f[0] = max(0.0, h0 - eps * h0)
    size = 1
    while size > 0:
        v = heap_node[0]
        size -= 1
        if size > 0:
            heap_f[0], heap_node[0] = heap_f[size], heap_node[size]
            slot[heap_node[0]] = 1
            _heap_down(heap_f, heap_node, slot, size)
        slot[v] = -1
        if v == start:
            return
        dv = dist[v]
        vr, vc = v // cols, v % cols
        for a in range(8):
            ur, uc = vr - moves[a, 0], vc - moves[a, 1]
            if ur < 0 or uc < 0 or ur >= rows or uc >= cols:
                continue
            u = ur * cols + uc
            seen = slot[u]
            if seen != 0 and dist[u] <= dv:  # no move costs less than nothing
                continue
            step = step_cost(pricing, a, ur, uc)
            if step == np.inf:
                continue
            nd = dv + step
            if seen != 0 and nd >= dist[u]:
                continue
            h = lower_bound(kind, coef, octile(cell_size, sr, sc, ur, uc), z[ur, uc] - z[sr, sc])
            h = max(0.0, h - eps * (nd + h))
            dist[u] = nd
            if seen > 0:  # open: its priority falls
                heap_f[seen - 1] = nd + h
                _heap_up(heap_f, heap_node, slot, seen - 1)
            else:  # new, or settled and reached more cheaply: (re)opened
                heap_f[size], heap_node[size] = nd + h, u
                size += 1
                slot[u] = size
                _heap_up(heap_f, heap_node, slot, size - 1)


@numba.njit(cache=True)
def _reverse_reach(pricing: tuple, goal: int, seen: np.ndarray) -> None:
    """Mark in ``seen`` every cell from which some path of passable moves reaches ``goal``: a
    breadth-first search over the reversed moves, a move passable where :func:`step_cost` is finite
    (the cells :func:`_reverse_dijkstra` reaches, without its heap and its distances)."""
    z = pricing[3]
    moves = pricing[6]
    rows, cols = z.shape
    queue = np.empty(rows * cols, dtype=np.int64)
    queue[0], seen[goal] = goal, True
    head, tail = 0, 1
    while head < tail:
        v = queue[head]
        head += 1
        vr, vc = v // cols, v % cols
        for a in range(8):
            ur, uc = vr - moves[a, 0], vc - moves[a, 1]
            if ur < 0 or uc < 0 or ur >= rows or uc >= cols:
                continue
            u = ur * cols + uc
            if not seen[u] and step_cost(pricing, a, ur, uc) != np.inf:
                seen[u] = True
                queue[tail] = u
                tail += 1


def reaches(terrain: TerrainMap, goal: Cell, model: CostModel | None = None) -> np.ndarray:
    """The cells from which a valid path reaches ``goal`` under ``model`` (the paper's if ``None``),
    a (rows, cols) bool array: where :func:`cost_to_go` is finite, found by a breadth-first search
    (9 bytes a cell, no heap: a few times quicker than the Dijkstra on a large map)."""
    pricing = map_pricing(terrain, model or PaperCost())
    rows, cols = terrain.shape
    seen = np.zeros(rows * cols, dtype=np.bool_)
    _reverse_reach(pricing.args, int(goal[0]) * cols + int(goal[1]), seen)
    return seen.reshape(terrain.shape)


def _search(
    terrain: TerrainMap, goal: Cell, model: CostModel | None, edges: EdgeCosts | None, stop: int
) -> tuple[np.ndarray, np.ndarray]:
    """The compiled reverse Dijkstra's ``dist`` and ``slot`` (see :func:`_reverse_dijkstra`)."""
    pricing = map_pricing(terrain, model or PaperCost(), edges)
    rows, cols = terrain.shape
    dist = np.empty(rows * cols)
    slot = np.zeros(rows * cols, dtype=np.int32)
    _reverse_dijkstra(pricing.args, int(goal[0]) * cols + int(goal[1]), stop, dist, slot)
    return dist, slot


def cost_to_go(
    terrain: TerrainMap, goal: Cell, model: CostModel | None = None, edges: EdgeCosts | None = None
) -> np.ndarray:
    """Optimal Cost from every cell to ``goal`` under ``model`` (the paper's if ``None``), shape
    (rows, cols); ``inf`` where unreachable. ``edges``: the map's priced moves, when the caller has
    them (otherwise the model's kernel prices the moves as the search relaxes them)."""
    dist, slot = _search(terrain, goal, model, edges, -1)
    dist[slot == 0] = np.inf
    return dist.reshape(terrain.shape)


def query_optimum(
    terrain: TerrainMap,
    start: Cell,
    goal: Cell,
    model: CostModel | None = None,
    edges: EdgeCosts | None = None,
) -> float | None:
    """The exact least Cost from ``start`` to ``goal`` (contract section 2.5), ``None`` when no valid
    path reaches the goal: :func:`cost_to_go`'s value at ``start``, by a reverse A* on the model's
    lower bound (:func:`_reverse_astar`; a model without a compiled kernel has no bound here, and
    its search is the reverse Dijkstra) that stops when the start is settled."""
    model = model or PaperCost()
    if model.kernel() is None:
        cols = terrain.shape[1]
        source = int(start[0]) * cols + int(start[1])
        dist, slot = _search(terrain, goal, model, edges, source)
        return float(dist[source]) if slot[source] != 0 else None
    _, dist, slot, source = _optimum_search(terrain, start, goal, model, edges)
    return float(dist[source]) if slot[source] == -1 else None


def _optimum_search(
    terrain: TerrainMap, start: Cell, goal: Cell, model: CostModel, edges: EdgeCosts | None
) -> tuple[tuple, np.ndarray, np.ndarray, int]:
    """:func:`_reverse_astar` from ``goal`` to ``start`` under ``model`` (which has a kernel): the
    pricing it used, its ``dist`` and ``slot``, and the start's node."""
    kernel = model.map_kernel(terrain)
    pricing = map_pricing(terrain, model, edges)
    rows, cols = terrain.shape
    source, target = int(start[0]) * cols + int(start[1]), int(goal[0]) * cols + int(goal[1])
    dist = np.empty(rows * cols)
    slot = np.zeros(rows * cols, dtype=np.int32)
    bound = (kernel.kind, np.array(kernel.coef, dtype=np.float64), float(terrain.cell_size))
    _reverse_astar(pricing.args, bound, target, source, dist, slot, heuristic_margin(rows * cols))
    return pricing.args, dist, slot, source


@numba.njit(cache=True)
def _walk_settled(pricing: tuple, dist: np.ndarray, slot: np.ndarray, start: int, goal: int) -> np.ndarray:
    """The nodes of an optimal path from ``start`` to ``goal`` after :func:`_reverse_astar`: from each
    cell, the move (first in action order) to a settled cell ``v`` that minimises the move's Cost
    plus ``dist[v]``. A settled cell's Cost to the goal came from a settled next cell, so the walk
    follows exact values down to the goal; an empty array if it is stuck (it never is)."""
    moves = pricing[6]
    cols = pricing[3].shape[1]
    path = [start]
    u = start
    while u != goal and len(path) <= slot.size:
        best, nxt = np.inf, -1
        for a in range(8):
            step = step_cost(pricing, a, u // cols, u % cols)
            if step == np.inf:
                continue
            v = (u // cols + moves[a, 0]) * cols + u % cols + moves[a, 1]
            if slot[v] == -1 and step + dist[v] < best:
                best, nxt = step + dist[v], v
        if nxt < 0:
            return np.empty(0, dtype=np.int64)
        path.append(nxt)
        u = nxt
    return np.array(path, dtype=np.int64)


def move_ends(terrain: TerrainMap, model: CostModel | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(leaves, enters)``, bool arrays of the map's shape: whether a passable move leaves a cell
    that is not no-go, and whether one enters a cell from a cell that is not no-go (the model's
    prices, as the searches see them). A query whose start leaves nothing or whose goal nothing
    enters has no path (unless start is goal): what lets a sampler skip its search."""
    pricing = map_pricing(terrain, model or PaperCost())
    leaves = np.zeros(terrain.shape, dtype=np.bool_)
    enters = np.zeros(terrain.shape, dtype=np.bool_)
    _move_ends(pricing.args, leaves, enters)
    return leaves, enters


@numba.njit(cache=True)
def _move_ends(pricing: tuple, leaves: np.ndarray, enters: np.ndarray) -> None:
    nogo, moves = pricing[4], pricing[6]
    rows, cols = leaves.shape
    for r in range(rows):
        for c in range(cols):
            if nogo.shape[0] > 0 and nogo[r, c]:
                continue
            for a in range(8):
                if step_cost(pricing, a, r, c) != np.inf:
                    leaves[r, c] = True
                    enters[r + moves[a, 0], c + moves[a, 1]] = True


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
    goal is unreachable. Under a model with a kernel, :func:`query_optimum`'s search walked down from
    the start (:func:`_walk_settled`: no cell outside the search is priced); otherwise
    :func:`best_moves` on the whole map's cost-to-go followed from the start."""
    model = model or PaperCost()
    if model.kernel() is not None:
        pricing, dist, slot, source = _optimum_search(terrain, start, goal, model, None)
        if slot[source] != -1:
            return []
        cols = terrain.shape[1]
        target = int(goal[0]) * cols + int(goal[1])
        nodes = _walk_settled(pricing, dist, slot, source, target)
        if nodes.size == 0 or nodes[-1] != target:  # a bug if ever: one line, not a wrong path
            raise LopaBenchError(
                f"map {terrain.name!r}: the optimal path's walk from {start} to {goal} got stuck"
            )
        return [(int(n) // cols, int(n) % cols) for n in nodes]
    edges = model.edge_costs(terrain)
    to_go = cost_to_go(terrain, goal, model, edges)
    if not np.isfinite(to_go[start]):
        return []
    pricing = map_pricing(terrain, model, edges)
    cells = _follow_best(pricing.args, to_go, int(start[0]), int(start[1]), int(goal[0]), int(goal[1]))
    return [(int(r), int(c)) for r, c in cells]


@numba.njit(cache=True)
def _follow_best(pricing: tuple, to_go: np.ndarray, r: int, c: int, goal_r: int, goal_c: int) -> np.ndarray:
    """The cells ``(k, 2)`` from ``(r, c)`` along each cell's best move (:func:`best_moves`'s: the
    lowest action of least ``step_cost + to_go[next]``) until the goal, a cell of ``to_go == 0`` or a
    cell without a finite move; at most one cell per map cell."""
    moves = pricing[6]
    rows, cols = to_go.shape
    out = np.empty((rows * cols, 2), dtype=np.int64)
    out[0, 0], out[0, 1] = r, c
    n = 1
    while (r != goal_r or c != goal_c) and to_go[r, c] != 0.0 and n < rows * cols:
        best, best_a = np.inf, -1
        for a in range(8):
            nr, nc = r + moves[a, 0], c + moves[a, 1]
            if nr < 0 or nc < 0 or nr >= rows or nc >= cols:
                continue
            value = step_cost(pricing, a, r, c) + to_go[nr, nc]
            if value < best:
                best, best_a = value, a
        if best_a < 0:
            break
        r, c = r + moves[best_a, 0], c + moves[best_a, 1]
        out[n, 0], out[n, 1] = r, c
        n += 1
    return out[:n]
