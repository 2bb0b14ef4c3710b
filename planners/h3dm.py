"""``h3dm``: an H3DM-style hybrid-heuristic planner (fewer expansions, near-optimal paths).

The paper describes H3DM only as "pure heuristic planning with fewer search points",
faster than A* with slightly worse paths, and "a complex model behind its heuristic
values". This is our design in that spirit, not a re-implementation of the original.

It is best-first search (:func:`planners.search.best_first_search`) with priority
``g + weight * h_mix``, where the heuristic mixes two models of the cost to go:

* ``LB``, the consistent lower bound of :func:`terrain.cost.cost_lower_bound`: 3-D distance
  from the octile horizontal distance and the *net* height change, energy from rolling
  resistance plus the *net* climb. It ignores every hill between a cell and the goal.
* ``P``, a terrain look-ahead: the elevation profile along the straight line from the cell to
  the goal, sampled at ``samples`` points (bilinear), priced move by move with the shared
  model as if the vehicle drove that profile over the octile distance: 3-D length
  ``sum sqrt(d^2 + dz_i^2)`` and energy ``sum max(0, m g (mu d + dz_i))``. It counts the
  climbs that lie in the way, so it is never below ``LB`` (triangle inequality and
  ``sum max(0, x) >= max(0, sum x)``), but it overestimates where a detour avoids a hill.

``h_mix = LB + blend * (P - LB)``. ``blend`` pulls the estimate from the optimistic bound
towards the terrain-aware one, and ``weight`` inflates it; both make the search greedier
(far fewer expansions than ``astar``) at the price of a few per cent of Cost. Neither is
admissible, so no optimality bound holds; the benchmark measures the ratio to the optimum.
The look-ahead is computed for every cell at once with numpy (chunked to bound memory);
it is the planner's "extensive heuristic value computation".
"""

from __future__ import annotations

import numpy as np
import scipy.ndimage

from planners.base import Planner, PlannerError, PlanOptions, PlanResult
from planners.registry import register_planner
from planners.search import best_first_search
from terrain.cost import CostModel, cost_lower_bound
from terrain.maps import TerrainMap
from terrain.moves import Cell
from terrain.query import check_query, isolation_error

CHUNK_CELLS = 65536
"""Cells whose look-ahead profile is evaluated at once (bounds memory to ~samples * 1.5 MB)."""


def profile_cost_estimate(terrain: TerrainMap, goal: Cell, model: CostModel, samples: int) -> np.ndarray:
    """``P`` for every cell: the shared Cost of driving the straight-line elevation profile to ``goal``.

    The profile from cell ``u`` to the goal is sampled at ``samples + 1`` equally spaced
    points (bilinear interpolation of the elevation); each of the ``samples`` pieces is
    priced as a move of horizontal length ``octile(u, goal) / samples``. Shape (rows, cols).
    """
    z = terrain.elevation
    rows, cols = z.shape
    rr, cc = np.meshgrid(np.arange(rows, dtype=np.float64), np.arange(cols, dtype=np.float64), indexing="ij")
    rr, cc = rr.ravel(), cc.ravel()
    dr, dc = np.abs(rr - goal[0]), np.abs(cc - goal[1])
    octile = terrain.cell_size * (np.maximum(dr, dc) + (np.sqrt(2.0) - 1.0) * np.minimum(dr, dc))
    step = octile / samples
    t = np.linspace(0.0, 1.0, samples + 1)
    estimate = np.empty(rows * cols)
    for lo in range(0, rows * cols, CHUNK_CELLS):
        hi = min(lo + CHUNK_CELLS, rows * cols)
        pr = rr[lo:hi, None] + (goal[0] - rr[lo:hi, None]) * t
        pc = cc[lo:hi, None] + (goal[1] - cc[lo:hi, None]) * t
        heights = scipy.ndimage.map_coordinates(z, [pr.ravel(), pc.ravel()], order=1, mode="nearest")
        climbs = np.diff(heights.reshape(hi - lo, samples + 1), axis=1)
        _, _, cost, _ = model.move_terms(step[lo:hi, None], climbs)
        estimate[lo:hi] = cost.sum(axis=1)
    return estimate.reshape(rows, cols)


@register_planner("h3dm")
class H3DMPlanner(Planner):
    """Greedy best-first search on a blend of the cost lower bound and a terrain look-ahead.

    Arguments:
        blend: 0 uses only the lower bound, 1 only the straight-line profile estimate.
        weight: inflation of the blended heuristic (>= 1).
        samples: points of the look-ahead profile per cell.
    """

    def __init__(self, blend: float = 0.5, weight: float = 1.1, samples: int = 16) -> None:
        if not 0.0 <= blend <= 1.0:
            raise PlannerError(f"h3dm blend must be in [0, 1], got {blend!r}")
        if not weight >= 1.0:
            raise PlannerError(f"h3dm weight must be >= 1, got {weight!r}")
        if samples < 1:
            raise PlannerError(f"h3dm samples must be >= 1, got {samples!r}")
        self.blend, self.weight, self.samples = float(blend), float(weight), int(samples)

    def heuristic(self, terrain: TerrainMap, goal: Cell, model: CostModel) -> np.ndarray:
        """``weight * (LB + blend * (P - LB))`` for every cell, shape (rows, cols)."""
        lower = cost_lower_bound(terrain, goal, model)
        if self.blend == 0.0:
            return self.weight * lower
        lookahead = profile_cost_estimate(terrain, goal, model, self.samples)
        return self.weight * (lower + self.blend * (np.maximum(lookahead, lower) - lower))

    def plan(self, terrain: TerrainMap, start: Cell, goal: Cell, options: PlanOptions) -> PlanResult:
        check_query(terrain, start, goal)
        model = options.cost_model
        edges = model.edge_costs(terrain)
        isolated = isolation_error(edges.passable, start, goal, model.max_slope_deg)
        if isolated:
            return PlanResult(path=None, expanded=0, error=isolated)
        heuristic = self.heuristic(terrain, goal, model)
        outcome = best_first_search(edges.cost, heuristic, start, goal, options.time_limit)
        return PlanResult(
            path=outcome.path,
            expanded=outcome.expanded,
            error=outcome.error,
            extras={"expanded_cells": outcome.expanded_cells},
        )
