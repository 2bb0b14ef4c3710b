"""``h3dm``: an H3DM-style hybrid-heuristic planner (fewer expansions, near-optimal paths).

The paper describes H3DM only as "pure heuristic planning with fewer search points",
faster than A* with slightly worse paths, and "a complex model behind its heuristic
values". This is our design in that spirit, not a re-implementation of the original.

It is best-first search (:func:`planners.search.best_first_search`) with priority
``g + weight * h_mix``, where the heuristic mixes two models of the cost to go:

* ``LB``, the consistent lower bound of :func:`terrain.cost.cost_lower_bound`: 3-D distance
  from the octile horizontal distance and the *net* height change, energy from rolling
  resistance plus the *net* climb. It ignores every hill between a cell and the goal.
* ``P``, a terrain look-ahead: the Cost of driving the elevation profile of the straight line
  from the cell to the goal, priced piece by piece with the shared model (3-D length
  ``sum sqrt(d^2 + dz_i^2)``, energy ``sum max(0, m g (mu d + dz_i))``, ``d`` the piece's
  share of the octile distance). It counts the climbs that lie in the way, so it is (up
  to interpolation) never below ``LB``, but it overestimates where a detour avoids a hill.

``h_mix = LB + blend * (max(P, LB) - LB)``. ``blend`` pulls the estimate from the optimistic
bound towards the terrain-aware one, and ``weight`` inflates it; both make the search greedier
(far fewer expansions than ``astar``) at the price of a few per cent of Cost at most. Neither
is admissible, so no optimality bound holds; the benchmark measures the ratio to the optimum.

How the look-ahead stays cheap: ``P`` is evaluated only on a lattice of cells ``stride``
apart (every 8th row and column: 1/64 of the cells), in one numpy pass of ``samples``
bilinear elevation samples per lattice point, and its excess over the bound,
``max(P - LB, 0)``, is interpolated bilinearly to the cells in between (the excess varies slowly:
it is a sum of the climbs along a line, and neighbouring lines share most of them). Under a model
with a compiled kernel the search computes a cell's ``LB`` and interpolated excess only when it first
reaches the cell, inside the compiled core (:class:`planners.search.Heuristic`, the numbers of the
whole-map version to the last bit), so only the lattice is computed per query; under one without,
the heuristic is computed for every cell first. What stays: the lattice is a dozen numpy and scipy
calls, about 0.4 ms a query on 100 x 100 maps (median over ``test``, measured on a loaded machine),
more than A*'s whole search there, so H3DM is slower than A* on the 100 x 100 families and faster
on large maps (4000 x 4000: about 4 500 expansions against A*'s 500 000 to 900 000). Compiling the
lattice too, bit for bit (scipy's order-1 ``map_coordinates`` and numpy's pairwise sums), is left.

Tuned on the val sets of every family (``val``, ``rugged-val``, ``canyon-val``): blend 0.15,
weight 1.1, 16 samples, stride 8. A larger blend saves expansions on rough terrain but
costs more than 2% of Cost there (rugged-val 1.021 at blend 0.3).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.ndimage

from planners.base import Param, PlannerError, PlanningProblem, PlanResult
from planners.registry import register_planner
from planners.search import Heuristic, SearchPlanner, problem_pricing, search_problem
from terrain.cost import CostModel, cost_lower_bound
from terrain.kernels import lower_bound_at
from terrain.maps import TerrainMap
from terrain.moves import Cell

SQRT2_MINUS_1 = math.sqrt(2.0) - 1.0


def lattice_excess(
    terrain: TerrainMap, goal: Cell, model: CostModel, samples: int, stride: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``max(P - LB, 0)`` on the lattice of cells ``stride`` apart: (excess, lattice rows, lattice cols).

    ``P`` at a lattice cell ``u``: the straight line to ``goal`` sampled at ``samples + 1``
    equally spaced points (bilinear elevation), each piece priced as a move of horizontal
    length ``octile(u, goal) / samples``. ``LB`` is the model's lower bound at the lattice cells
    (:func:`terrain.kernels.lower_bound_at`: by its kernel, without pricing the rest of the map).
    """
    rows, cols = terrain.shape
    lattice_r = np.minimum(np.arange(0, rows + stride - 1, stride), rows - 1)
    lattice_c = np.minimum(np.arange(0, cols + stride - 1, stride), cols - 1)
    rr, cc = (a.ravel().astype(np.float64) for a in np.meshgrid(lattice_r, lattice_c, indexing="ij"))
    dr, dc = np.abs(rr - goal[0]), np.abs(cc - goal[1])
    octile = terrain.cell_size * (np.maximum(dr, dc) + SQRT2_MINUS_1 * np.minimum(dr, dc))
    step = (octile / samples)[:, None]
    t = np.linspace(0.0, 1.0, samples + 1)
    points = [
        (rr[:, None] + (goal[0] - rr[:, None]) * t).ravel(),
        (cc[:, None] + (goal[1] - cc[:, None]) * t).ravel(),
    ]
    heights = scipy.ndimage.map_coordinates(terrain.elevation, points, order=1, mode="nearest")
    heights = heights.reshape(len(rr), samples + 1)
    climbs = np.diff(heights, axis=1)
    lookahead = model.move_terms(step, climbs, terrain=terrain, z_to=heights[:, 1:])[2].sum(axis=1)
    bound = lower_bound_at(terrain, goal, model, rr.astype(np.int64), cc.astype(np.int64))
    excess = np.maximum(lookahead - bound, 0.0).reshape(len(lattice_r), len(lattice_c))
    return excess, lattice_r, lattice_c


def interpolate_axis(values: np.ndarray, points: np.ndarray, n: int, axis: int) -> np.ndarray:
    """Linear interpolation of ``values`` along ``axis`` from the sorted lattice ``points`` to ``0 .. n - 1``.

    Separable: bilinear interpolation of a lattice is this along rows, then along columns,
    two gathers and a blend per axis (a few passes over the grid, no per-cell work).
    """
    if len(points) == 1:
        return np.repeat(values, n, axis=axis)
    cells = np.arange(n, dtype=np.float64)
    left = np.clip(np.searchsorted(points, cells, side="right") - 1, 0, len(points) - 2)
    frac = (cells - points[left]) / (points[left + 1] - points[left])
    shape = [1, 1]
    shape[axis] = n
    frac = frac.reshape(shape)
    low, high = np.take(values, left, axis=axis), np.take(values, left + 1, axis=axis)
    return low + frac * (high - low)


@register_planner("h3dm")
class H3DMPlanner(SearchPlanner):
    """Greedy best-first search on a blend of the cost lower bound and a terrain look-ahead."""

    parameters = (
        Param("blend", 0.15, "0 uses only the lower bound, 1 only the straight-line profile estimate", float),
        Param("weight", 1.1, "inflation of the blended heuristic (>= 1)", float),
        Param("samples", 16, "points of the look-ahead profile per lattice cell (>= 1)", int),
        Param("stride", 8, "cells between lattice points where the look-ahead is evaluated (>= 1)", int),
    )

    def check_params(self) -> None:
        p = self.params
        if not 0.0 <= p["blend"] <= 1.0:
            raise PlannerError(f"planner {self.name!r}: blend must be in [0, 1], got {p['blend']!r}")
        self.check_weight()
        for name in ("samples", "stride"):
            if p[name] < 1:
                raise PlannerError(f"planner {self.name!r}: {name} must be >= 1, got {p[name]!r}")

    def heuristic(self, terrain: TerrainMap, goal: Cell, model: CostModel, lazy: bool) -> Heuristic:
        """``weight * (LB + blend * max(P - LB, 0))``: computed per cell when the search reaches it
        (``lazy``: the model has a kernel; only the lattice is computed here), else for every cell."""
        p = self.params
        if p["blend"] == 0.0:
            return (
                Heuristic.bound(p["weight"])
                if lazy
                else Heuristic.from_table(p["weight"] * cost_lower_bound(terrain, goal, model))
            )
        excess, lattice_r, lattice_c = lattice_excess(terrain, goal, model, p["samples"], p["stride"])
        if lazy:
            return Heuristic.blended(p["weight"], p["blend"], excess, lattice_r, lattice_c, p["stride"])
        rows, cols = terrain.shape
        full = interpolate_axis(interpolate_axis(excess, lattice_r, rows, axis=0), lattice_c, cols, axis=1)
        return Heuristic.from_table(
            p["weight"] * (cost_lower_bound(terrain, goal, model) + p["blend"] * full)
        )

    def solve(self, problem: PlanningProblem) -> PlanResult:
        pricing = problem_pricing(problem)
        heuristic = self.heuristic(problem.terrain, problem.goal, problem.options.cost_model, pricing.lazy)
        return search_problem(problem, pricing, heuristic)
