"""The best-first search core shared by the grid planners (``astar``, ``wastar``, ``h3dm``).

One function, :func:`best_first_search`, runs A*-style search (priority ``g + h``) over the
precomputed edge costs of the shared model; :func:`search_problem` runs it on a planner's
:class:`PlanningProblem` and answers a :class:`PlanResult`. The caller decides the heuristic array ``h``
(already weighted): a consistent lower bound gives the exact optimum (A*), an inflated one
gives fewer expansions and a bounded-suboptimal path (weighted A*, H3DM).

Why it is written the way it is: Python object overhead dominates graph search, so the
search runs on flat Python lists over a grid padded by one border cell. Border cells hold
``g = -inf`` and every move into them costs ``inf``, so the inner loop needs no bounds
check; a closed cell's ``g`` is set to ``-inf`` too, so no relaxation can ever reopen it and
stale heap entries are skipped by one comparison (lazy deletion). With a consistent
heuristic no closed cell could improve anyway; with an inflated one this is weighted A*
without reopening, whose Cost is still at most ``weight * optimum``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from heapq import heappop, heappush

import numpy as np

from planners.base import PlanningProblem, PlanResult
from terrain.moves import MOVES, Cell

CLOCK_CHECK_EVERY = 1024
"""Expansions between two looks at the clock (a power of two: checked with a bit mask)."""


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


def best_first_search(
    cost: np.ndarray,
    heuristic: np.ndarray,
    start: Cell,
    goal: Cell,
    time_limit: float,
) -> SearchOutcome:
    """Best-first search from ``start`` to ``goal`` with priority ``g + heuristic``.

    Arguments:
        cost: (8, rows, cols) move costs (``inf`` where impassable), :meth:`CostModel.edge_costs`.
        heuristic: (rows, cols) estimate of the cost to go, already weighted; finite.
        start, goal: cells inside the map.
        time_limit: seconds; the search gives up (``path=None``) when the clock passes it.
    """
    deadline = time.perf_counter() + time_limit
    n_moves, rows, cols = cost.shape
    width = cols + 2
    n_padded = (rows + 2) * width

    cost_padded = np.full((rows + 2, width, n_moves), np.inf)
    cost_padded[1:-1, 1:-1, :] = np.moveaxis(cost, 0, -1)
    cost_rows = cost_padded.reshape(n_padded, n_moves)
    h_padded = np.zeros((rows + 2, width))
    h_padded[1:-1, 1:-1] = heuristic
    h = h_padded.ravel().tolist()
    g_padded = np.full((rows + 2, width), -np.inf)
    g_padded[1:-1, 1:-1] = np.inf
    g = g_padded.ravel().tolist()
    parent = [-1] * n_padded
    offsets = [dr * width + dc for dr, dc in MOVES]

    source = (start[0] + 1) * width + start[1] + 1
    target = (goal[0] + 1) * width + goal[1] + 1
    closed: list[int] = []
    closed_append = closed.append
    neg_inf = -np.inf
    clock = time.perf_counter
    g[source] = 0.0
    heap = [(h[source], source)]
    found = False
    timed_out = False
    while heap:
        _, u = heappop(heap)
        gu = g[u]
        if gu == neg_inf:
            continue
        g[u] = neg_inf
        closed_append(u)
        if u == target:
            found = True
            break
        if not len(closed) & (CLOCK_CHECK_EVERY - 1) and clock() > deadline:
            timed_out = True
            break
        for off, c in zip(offsets, cost_rows[u].tolist(), strict=True):
            v = u + off
            ng = gu + c
            if ng < g[v]:
                g[v] = ng
                parent[v] = u
                heappush(heap, (ng + h[v], v))

    closed_arr = np.array(closed, dtype=np.int64)
    expanded_cells = np.stack([closed_arr // width - 1, closed_arr % width - 1], axis=1)
    if found:
        path = []
        node = target
        while node != -1:
            path.append((node // width - 1, node % width - 1))
            node = parent[node]
        path.reverse()
        return SearchOutcome(path, len(closed), expanded_cells)
    if timed_out:
        error = f"time limit {time_limit:g} s exceeded after {len(closed)} expansions"
    else:
        error = f"no path: goal unreachable, all {len(closed)} cells reachable from the start were expanded"
    return SearchOutcome(None, len(closed), expanded_cells, error)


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
