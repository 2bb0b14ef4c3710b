"""A reference A*: about 60 lines of plain numba that price the paper model's moves only when relaxed.

Not a shipped planner, and independent of :mod:`planners.search` and :mod:`terrain.kernels` (it
repeats the paper model of docs/contract.md section 2.1 and its octile-and-climb lower bound in its
own words): the yardstick of issue 36's "A*'s ``time_s + setup_s`` within 2x of a 60-line numba A*
that prices lazily". A binary heap with lazy deletion, the default :class:`~terrain.cost.PaperCost`
constants, no no-go cells (the benchmark's maps have none). Returns the Cost to the goal (``inf``
when unreachable) and the cells it closed.
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np

MG_KJ, MU, MAX_SLOPE = 1000.0 * 9.81 / 1000.0, 0.1, math.radians(30.0)
"""The paper model's ``mass * g / 1000``, rolling resistance and slope limit (radians)."""


@numba.njit(cache=True)
def _bound(z: np.ndarray, cell: float, r: int, c: int, gr: int, gc: int) -> float:
    dr, dc = abs(r - gr), abs(c - gc)
    flat = cell * (max(dr, dc) + (math.sqrt(2.0) - 1.0) * min(dr, dc))
    dz = z[gr, gc] - z[r, c]
    return max(0.0, MG_KJ * (MU * flat + dz)) + math.hypot(flat, dz)


@numba.njit(cache=True)
def reference_astar(z: np.ndarray, cell: float, sr: int, sc: int, gr: int, gc: int) -> tuple[float, int]:
    """A* from ``(sr, sc)`` to ``(gr, gc)`` on elevations ``z`` with square cells of ``cell`` metres."""
    rows, cols = z.shape
    g = np.full(rows * cols, np.inf)
    closed = np.zeros(rows * cols, dtype=np.bool_)
    steps = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
    g[sr * cols + sc] = 0.0
    heap = [(_bound(z, cell, sr, sc, gr, gc), 0.0, sr * cols + sc)]
    expanded = 0
    while heap:
        _, gu, u = heapq.heappop(heap)
        if closed[u]:
            continue
        closed[u] = True
        expanded += 1
        if u == gr * cols + gc:
            return gu, expanded
        r, c = u // cols, u % cols
        for dr, dc in steps:
            nr, nc = r + dr, c + dc
            if nr < 0 or nc < 0 or nr >= rows or nc >= cols or closed[nr * cols + nc]:
                continue
            d_xy = cell * (math.sqrt(2.0) if dr != 0 and dc != 0 else 1.0)
            dh = z[nr, nc] - z[r, c]
            if abs(math.atan2(dh, d_xy)) > MAX_SLOPE:
                continue
            step = max(0.0, MG_KJ * (MU * d_xy + dh)) + math.hypot(d_xy, dh)
            v = nr * cols + nc
            if gu + step < g[v]:
                g[v] = gu + step
                heapq.heappush(heap, (g[v] + _bound(z, cell, nr, nc, gr, gc), g[v], v))
    return np.inf, expanded
