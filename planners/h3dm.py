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

How the look-ahead stays cheap (:class:`LookaheadHeuristic`): ``P`` is read off *rays* from
the goal. Ray ``k`` leaves the goal at angle ``2 pi k / rays``; its elevation is sampled once
per cell of radius (bilinear), and the running sum ``S[k, j]`` is the profile Cost from radius
``j`` back to the goal. A cell at angle ``theta`` and radius ``rho`` gets ``P`` by bilinear
interpolation of ``S`` between its two neighbouring rays. Rays are computed lazily, in
chunks of :data:`RAY_CHUNK`, the first time the search reaches a cell between them: a query's
search stays in a narrow wedge as seen from the goal, so a few chunks are computed, not the
grid. Within ``near`` cells of the goal, where every angle is close by, ``h_mix`` is ``LB``
alone. ``LB`` and ``h_mix`` are computed per reached cell too, so the heuristic's cost grows
with the cells the search touches (about three per expansion), not with the map.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.ndimage

from planners.base import Param, Planner, PlannerError, PlanningProblem, PlanResult
from planners.registry import register_planner
from planners.search import best_first_search
from terrain.cost import CostModel, cost_lower_bound
from terrain.maps import TerrainMap
from terrain.moves import Cell

RAY_CHUNK = 32
"""Rays computed together (one numpy pass), the first time the search reaches a cell between two of them."""

TWO_PI = 2.0 * math.pi
SQRT2_MINUS_1 = math.sqrt(2.0) - 1.0


class LookaheadHeuristic:
    """``weight * h_mix`` of one query, computed per cell on demand: ``heuristic(row, col)``.

    Arguments:
        terrain: the map.
        goal: the query's goal cell.
        model: the shared cost model.
        blend, weight: as in :class:`H3DMPlanner`.
        rays: rays around the goal (angular resolution of the look-ahead).
        near: radius in cells within which only ``LB`` is used.
    """

    def __init__(
        self,
        terrain: TerrainMap,
        goal: Cell,
        model: CostModel,
        blend: float,
        weight: float,
        rays: int,
        near: float,
    ) -> None:
        rows, cols = terrain.shape
        self._z = terrain.elevation
        self._goal = goal
        self._z_goal = float(terrain.elevation[goal])
        self._cell = terrain.cell_size
        self._model = model
        corner = max(math.hypot(r - goal[0], c - goal[1]) for r in (0, rows - 1) for c in (0, cols - 1))
        self._radius = math.ceil(corner) + 1
        self._rays = -(-rays // RAY_CHUNK) * RAY_CHUNK
        self._profiles: list[list[float] | None] = [None] * self._rays
        self.chunks_computed = 0
        self._call = self._make_call(cost_lower_bound(terrain, goal, model).tolist(), blend, weight, near)

    def __call__(self, row: int, col: int) -> float:
        return self._call(row, col)

    def _compute_chunk(self, chunk: int) -> None:
        """Profile Costs ``S[k, j]`` of the rays of one chunk, radius ``j = 0 .. radius`` (once)."""
        if self._profiles[chunk * RAY_CHUNK] is not None:
            return
        model, cell = self._model, self._cell
        k = np.arange(chunk * RAY_CHUNK, (chunk + 1) * RAY_CHUNK)
        angle = k * (TWO_PI / self._rays) - math.pi
        sin, cos = np.sin(angle), np.cos(angle)
        radius = np.arange(self._radius + 1, dtype=np.float64)
        rows = self._goal[0] + sin[:, None] * radius
        cols = self._goal[1] + cos[:, None] * radius
        heights = scipy.ndimage.map_coordinates(
            self._z, [rows.ravel(), cols.ravel()], order=1, mode="nearest"
        )
        heights = heights.reshape(len(k), len(radius))
        heights[:, 0] = self._z_goal
        climb = heights[:, :-1] - heights[:, 1:]  # driving inwards, from radius j + 1 to j
        octile = cell * (
            np.maximum(np.abs(sin), np.abs(cos)) + SQRT2_MINUS_1 * np.minimum(np.abs(sin), np.abs(cos))
        )
        energy = np.maximum(0.0, model.weight_kn * (model.mu * octile[:, None] + climb))
        piece = model.w_energy * energy + model.w_distance * np.hypot(octile[:, None], climb)
        profile = np.zeros((len(k), len(radius)))
        np.cumsum(piece, axis=1, out=profile[:, 1:])
        for ray, values in zip(k.tolist(), profile.tolist(), strict=True):
            self._profiles[ray] = values
        self.chunks_computed += 1

    def _make_call(
        self, lower_rows: list[list[float]], blend: float, weight: float, near: float
    ) -> Callable[[int, int], float]:
        """The per-cell function, with everything it reads bound to locals (it runs per reached cell)."""
        goal_r, goal_c = self._goal
        profiles, n_rays = self._profiles, self._rays
        per_radian = n_rays / TWO_PI
        compute_chunk, hypot, atan2, pi = self._compute_chunk, math.hypot, math.atan2, math.pi

        def heuristic(row: int, col: int) -> float:
            lower = lower_rows[row][col]
            dr, dc = row - goal_r, col - goal_c
            rho = hypot(dr, dc)
            if rho < near or blend == 0.0:
                return weight * lower
            t = (atan2(dr, dc) + pi) * per_radian
            k0 = int(t)
            f = t - k0
            k0 %= n_rays
            k1 = (k0 + 1) % n_rays
            ray0, ray1 = profiles[k0], profiles[k1]
            if ray0 is None or ray1 is None:
                compute_chunk(k0 // RAY_CHUNK)
                compute_chunk(k1 // RAY_CHUNK)
                ray0, ray1 = profiles[k0], profiles[k1]
            j = int(rho)
            s = rho - j
            near0 = ray0[j] + s * (ray0[j + 1] - ray0[j])
            near1 = ray1[j] + s * (ray1[j + 1] - ray1[j])
            extra = near0 + f * (near1 - near0) - lower
            return weight * (lower + blend * extra if extra > 0.0 else lower)

        return heuristic


@register_planner("h3dm")
class H3DMPlanner(Planner):
    """Greedy best-first search on a blend of the cost lower bound and a lazy terrain look-ahead."""

    parameters = (
        Param("blend", 0.15, "0 uses only the lower bound, 1 only the straight-line profile estimate", float),
        Param("weight", 1.1, "inflation of the blended heuristic (>= 1)", float),
        Param("rays", 256, f"rays around the goal carrying the look-ahead (a multiple of {RAY_CHUNK})", int),
        Param("near", 6.0, "radius (cells) around the goal within which only the lower bound is used", float),
    )

    def check_params(self) -> None:
        p = self.params
        if not 0.0 <= p["blend"] <= 1.0:
            raise PlannerError(f"planner {self.name!r}: blend must be in [0, 1], got {p['blend']!r}")
        if not p["weight"] >= 1.0:
            raise PlannerError(f"planner {self.name!r}: weight must be >= 1, got {p['weight']!r}")
        if p["rays"] < RAY_CHUNK:
            raise PlannerError(f"planner {self.name!r}: rays must be >= {RAY_CHUNK}, got {p['rays']!r}")
        if not p["near"] >= 0.0:
            raise PlannerError(f"planner {self.name!r}: near must be >= 0, got {p['near']!r}")

    def heuristic(self, terrain: TerrainMap, goal: Cell, model: CostModel) -> LookaheadHeuristic:
        """The query's lazy heuristic ``weight * h_mix``."""
        p = self.params
        return LookaheadHeuristic(terrain, goal, model, p["blend"], p["weight"], p["rays"], p["near"])

    def solve(self, problem: PlanningProblem) -> PlanResult:
        heuristic = self.heuristic(problem.terrain, problem.goal, problem.options.cost_model)
        outcome = best_first_search(
            problem.edges.cost, heuristic, problem.start, problem.goal, problem.options.time_limit
        )
        return PlanResult(
            path=outcome.path,
            expanded=outcome.expanded,
            error=outcome.error,
            extras={"expanded_cells": outcome.expanded_cells, "ray_chunks": heuristic.chunks_computed},
        )
