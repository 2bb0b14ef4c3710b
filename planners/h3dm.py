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

from planners.base import Param, Planner, PlannerError, PlanningProblem, PlanResult
from planners.registry import register_planner
from planners.search import best_first_search
from terrain.cost import CostModel, cost_lower_bound
from terrain.maps import TerrainMap
from terrain.moves import Cell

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
    """Greedy best-first search on a blend of the cost lower bound and a terrain look-ahead."""

    parameters = (
        Param("blend", 0.5, "0 uses only the lower bound, 1 only the straight-line profile estimate", float),
        Param("weight", 1.1, "inflation of the blended heuristic (>= 1)", float),
        Param("samples", 16, "points of the look-ahead profile per cell (>= 1)", int),
    )

    def check_params(self) -> None:
        blend, weight, samples = self.params["blend"], self.params["weight"], self.params["samples"]
        if not 0.0 <= blend <= 1.0:
            raise PlannerError(f"planner {self.name!r}: blend must be in [0, 1], got {blend!r}")
        if not weight >= 1.0:
            raise PlannerError(f"planner {self.name!r}: weight must be >= 1, got {weight!r}")
        if samples < 1:
            raise PlannerError(f"planner {self.name!r}: samples must be >= 1, got {samples!r}")

    def heuristic(self, terrain: TerrainMap, goal: Cell, model: CostModel) -> np.ndarray:
        """``weight * (LB + blend * (P - LB))`` for every cell, shape (rows, cols)."""
        blend, weight = self.params["blend"], self.params["weight"]
        lower = cost_lower_bound(terrain, goal, model)
        if blend == 0.0:
            return weight * lower
        lookahead = profile_cost_estimate(terrain, goal, model, self.params["samples"])
        return weight * (lower + blend * (np.maximum(lookahead, lower) - lower))

    def solve(self, problem: PlanningProblem) -> PlanResult:
        heuristic = self.heuristic(problem.terrain, problem.goal, problem.options.cost_model)
        outcome = best_first_search(
            problem.edges.cost, heuristic, problem.start, problem.goal, problem.options.time_limit
        )
        return PlanResult(
            path=outcome.path,
            expanded=outcome.expanded,
            error=outcome.error,
            extras={"expanded_cells": outcome.expanded_cells},
        )
