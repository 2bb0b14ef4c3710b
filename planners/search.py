"""The best-first search core shared by the grid planners (``astar``, ``wastar``, ``h3dm``).

One function, :func:`best_first_search`, runs A*-style search (priority ``g + h``) over the
precomputed edge costs of the shared model; :func:`search_problem` runs it on a planner's
:class:`PlanningProblem` and answers a :class:`PlanResult`. The caller decides the heuristic array ``h``
(already weighted): a consistent lower bound gives the exact optimum (A*), an inflated one
gives fewer expansions and a bounded-suboptimal path (weighted A*, H3DM).

Why it is written the way it is: graph search in interpreted Python is dominated by object
overhead (the previous core, on Python lists and ``heapq``, spent ~9 s on one 2000 x 2000 query),
so the loop is compiled with numba (``cache=True``: compiled once per machine, loaded from
numba's cache afterwards; the harness's warm-up query keeps even the load out of the timing).
The open list is an indexed binary heap keyed by ``(g + h, cell index)`` with decrease-key: it
pops the open cell of least priority, ties to the lowest cell index (row-major), which is
the order the previous lazy ``heapq`` of ``(priority, index)`` tuples popped its live entries
in, so the same cells close in the same order and the paths are the same. A closed cell is
never reopened: with a consistent heuristic it could not improve anyway; with a consistent one
inflated by ``weight`` (``wastar``) this is weighted A* without reopening, whose Cost is still at
most ``weight * optimum``; H3DM's mixed heuristic is not consistent, so no such bound holds.

The time limit: a compiled loop cannot read Python's clock, so the search runs in chunks of
:data:`CLOCK_CHECK_EVERY` expansions and returns to Python between chunks, which looks at the
clock and resumes (the whole state lives in arrays, so resuming costs nothing).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numba
import numpy as np

from planners.base import Planner, PlannerError, PlanningProblem, PlanResult
from terrain.cost import PaperCost
from terrain.maps import TerrainMap
from terrain.moves import MOVE_ARRAY, Cell

CLOCK_CHECK_EVERY = 1024
"""Expansions between two looks at the clock (as the interpreted core had: well under a millisecond)."""

_FOUND, _EXHAUSTED, _PAUSED = 0, 1, 2
_CLOSED, _UNSEEN = -2, -1


@dataclass
class SearchOutcome:
    """What :func:`best_first_search` found.

    Arguments:
        path: cells from start to goal, or ``None``.
        expanded: number of cells closed (expanded).
        expanded_cells: (expanded, 2) int array of the closed cells, in closing order.
        error: why ``path`` is ``None``.
    """

    path: list[Cell] | None
    expanded: int
    expanded_cells: np.ndarray
    error: str = ""


@numba.njit(cache=True, inline="always")
def _before(heap_f: np.ndarray, heap_node: np.ndarray, i: int, j: int) -> bool:
    """Heap slot ``i`` pops before slot ``j``: lower priority, ties to the lower cell index."""
    return heap_f[i] < heap_f[j] or (heap_f[i] == heap_f[j] and heap_node[i] < heap_node[j])


@numba.njit(cache=True)
def _swap(heap_f: np.ndarray, heap_node: np.ndarray, pos: np.ndarray, i: int, j: int) -> None:
    heap_f[i], heap_f[j] = heap_f[j], heap_f[i]
    heap_node[i], heap_node[j] = heap_node[j], heap_node[i]
    pos[heap_node[i]] = i
    pos[heap_node[j]] = j


@numba.njit(cache=True)
def _sift_up(heap_f: np.ndarray, heap_node: np.ndarray, pos: np.ndarray, i: int) -> None:
    while i > 0:
        up = (i - 1) >> 1
        if not _before(heap_f, heap_node, i, up):
            return
        _swap(heap_f, heap_node, pos, i, up)
        i = up


@numba.njit(cache=True)
def _sift_down(heap_f: np.ndarray, heap_node: np.ndarray, pos: np.ndarray, size: int) -> None:
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            return
        if child + 1 < size and _before(heap_f, heap_node, child + 1, child):
            child += 1
        if not _before(heap_f, heap_node, child, i):
            return
        _swap(heap_f, heap_node, pos, i, child)
        i = child


@numba.njit(cache=True)
def _expand(
    cost: np.ndarray,
    h: np.ndarray,
    moves: np.ndarray,
    target: int,
    g: np.ndarray,
    parent: np.ndarray,
    pos: np.ndarray,
    heap_f: np.ndarray,
    heap_node: np.ndarray,
    closed: np.ndarray,
    counts: np.ndarray,
    budget: int,
) -> int:
    """Close up to ``budget`` cells; ``counts`` = [heap size, cells closed] is updated in place.

    Returns ``_FOUND`` (the target closed), ``_EXHAUSTED`` (open list empty) or ``_PAUSED``.
    ``cost`` is (8, rows, cols) with ``inf`` for impassable moves, ``h`` (rows * cols,).
    """
    n_moves, rows, cols = cost.shape
    size, n_closed = counts[0], counts[1]
    status = _EXHAUSTED
    stop = n_closed + budget
    while size > 0:
        u = heap_node[0]
        gu = g[u]
        size -= 1
        if size > 0:
            heap_f[0] = heap_f[size]
            heap_node[0] = heap_node[size]
            pos[heap_node[0]] = 0
            _sift_down(heap_f, heap_node, pos, size)
        pos[u] = _CLOSED
        closed[n_closed] = u
        n_closed += 1
        if u == target:
            status = _FOUND
            break
        r, c = u // cols, u % cols
        for a in range(n_moves):
            step = cost[a, r, c]
            if step == np.inf:
                continue
            v = (r + moves[a, 0]) * cols + c + moves[a, 1]
            if pos[v] == _CLOSED:
                continue
            ng = gu + step
            if ng < g[v]:
                g[v] = ng
                parent[v] = u
                if pos[v] == _UNSEEN:
                    pos[v] = size
                    heap_node[size] = v
                    size += 1
                heap_f[pos[v]] = ng + h[v]
                _sift_up(heap_f, heap_node, pos, pos[v])
        if n_closed == stop:
            status = _PAUSED
            break
    counts[0], counts[1] = size, n_closed
    return status


def check_off_map_moves(cost: np.ndarray) -> None:
    """Raise ValueError unless every move off the map costs ``inf`` (the compiled loop relies on it
    instead of checking bounds)."""
    _, rows, cols = cost.shape
    for a, (dr, dc) in enumerate(MOVE_ARRAY):
        edge_rows = [0] if dr < 0 else [rows - 1] if dr > 0 else []
        edge_cols = [0] if dc < 0 else [cols - 1] if dc > 0 else []
        if np.isfinite(cost[a, edge_rows, :]).any() or np.isfinite(cost[a, :, edge_cols]).any():
            raise ValueError(f"edge costs: move {a} off the map has a finite cost (it must be inf)")


def best_first_search(
    cost: np.ndarray,
    heuristic: np.ndarray,
    start: Cell,
    goal: Cell,
    time_limit: float,
) -> SearchOutcome:
    """Best-first search from ``start`` to ``goal`` with priority ``g + heuristic``.

    Arguments:
        cost: (8, rows, cols) move costs (``inf`` where impassable: every move off the map
            is), :meth:`CostModel.edge_costs`.
        heuristic: (rows, cols) estimate of the cost to go, already weighted; finite.
        start, goal: cells inside the map.
        time_limit: seconds; the search gives up (``path=None``) when the clock passes it.
    """
    deadline = time.perf_counter() + time_limit
    _, rows, cols = cost.shape
    n = rows * cols
    check_off_map_moves(cost)
    cost = np.ascontiguousarray(cost, dtype=np.float64)
    h = np.ascontiguousarray(heuristic, dtype=np.float64).ravel()
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    pos = np.full(n, _UNSEEN, dtype=np.int64)
    heap_f = np.empty(n)
    heap_node = np.empty(n, dtype=np.int64)
    closed = np.empty(n, dtype=np.int64)
    source, target = start[0] * cols + start[1], goal[0] * cols + goal[1]
    g[source] = 0.0
    heap_f[0], heap_node[0], pos[source] = heuristic[start], source, 0
    counts = np.array([1, 0], dtype=np.int64)
    moves = MOVE_ARRAY
    while True:
        status = _expand(
            cost, h, moves, target, g, parent, pos, heap_f, heap_node, closed, counts, CLOCK_CHECK_EVERY
        )
        if status != _PAUSED or time.perf_counter() > deadline:
            break
    n_closed = int(counts[1])
    closed = closed[:n_closed]
    expanded_cells = np.stack([closed // cols, closed % cols], axis=1)
    if status == _FOUND:
        path = []
        node = target
        while node != -1:
            path.append((node // cols, node % cols))
            node = int(parent[node])
        path.reverse()
        return SearchOutcome(path, n_closed, expanded_cells)
    if status == _PAUSED:
        error = f"time limit {time_limit:g} s exceeded after {n_closed} expansions"
    else:
        error = f"no path: goal unreachable, all {n_closed} cells reachable from the start were expanded"
    return SearchOutcome(None, n_closed, expanded_cells, error)


_COMPILED = False


def ensure_compiled() -> None:
    """Load (or, the first time on a machine, compile) the search core in this process now.

    Planners that use the core call it when they are built, so the cost (about a second) is paid
    when the harness builds its planners, before it forks its workers, which inherit the code.
    """
    global _COMPILED
    if not _COMPILED:
        flat = TerrainMap(np.zeros((2, 2)), 1.0)
        best_first_search(PaperCost().edge_costs(flat).cost, np.zeros((2, 2)), (0, 0), (1, 1), 60.0)
        _COMPILED = True


class SearchPlanner(Planner):
    """Base of the planners on the search core (``astar``, ``wastar``, ``h3dm``): building one
    loads the core (:func:`ensure_compiled`), and :meth:`check_weight` checks their ``weight``."""

    def __init__(self, **params: object) -> None:
        super().__init__(**params)
        ensure_compiled()

    def check_weight(self) -> None:
        """:class:`PlannerError` unless the ``weight`` parameter (the heuristic's inflation) is >= 1."""
        weight = self.params["weight"]
        if not weight >= 1.0:
            raise PlannerError(f"planner {self.name!r}: weight must be >= 1, got {weight!r}")


def search_problem(problem: PlanningProblem, heuristic: np.ndarray, **extras: object) -> PlanResult:
    """:func:`best_first_search` on ``problem``'s priced edges, as the planner's result.

    The closed cells go into ``extras["expanded_cells"]`` (the expansion figures draw them),
    next to whatever the planner adds in ``extras`` (e.g. its weight).
    """
    outcome = best_first_search(
        problem.edges.cost, heuristic, problem.start, problem.goal, problem.options.time_limit
    )
    return PlanResult(
        path=outcome.path,
        expanded=outcome.expanded,
        error=outcome.error,
        extras={"expanded_cells": outcome.expanded_cells, **extras},
    )
