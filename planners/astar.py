"""``astar`` and ``wastar``: the paper's "improved A*" on the shared cost model, done right.

The heuristic is :func:`terrain.cost.cost_lower_bound`: the 3-D distance lower bound
(octile horizontal distance and the net height change) plus the energy lower bound
(rolling resistance over the octile distance plus the net climb). It is consistent, so
A* closes each cell once and its Cost equals the optimum (the ``dijkstra`` reference).

``wastar`` multiplies the same heuristic by ``weight`` (1.5): fewer expansions, and a Cost
at most ``weight`` times the optimum (weighted A* without reopening on a consistent
heuristic keeps that bound).
"""

from __future__ import annotations

from planners.base import Planner, PlannerError, PlanOptions, PlanResult
from planners.registry import register_planner
from planners.search import best_first_search
from terrain.cost import cost_lower_bound
from terrain.maps import TerrainMap
from terrain.moves import Cell
from terrain.query import check_query, isolation_error


@register_planner("astar")
class AStarPlanner(Planner):
    """A* with the consistent cost-model lower bound, optionally inflated by ``weight >= 1``."""

    def __init__(self, weight: float = 1.0) -> None:
        if not weight >= 1.0:
            raise PlannerError(f"A* weight must be >= 1, got {weight!r}")
        self.weight = float(weight)

    def plan(self, terrain: TerrainMap, start: Cell, goal: Cell, options: PlanOptions) -> PlanResult:
        check_query(terrain, start, goal)
        model = options.cost_model
        edges = model.edge_costs(terrain)
        isolated = isolation_error(edges.passable, start, goal, model.max_slope_deg)
        if isolated:
            return PlanResult(path=None, expanded=0, error=isolated)
        heuristic = self.weight * cost_lower_bound(terrain, goal, model)
        outcome = best_first_search(edges.cost, heuristic, start, goal, options.time_limit)
        return PlanResult(
            path=outcome.path,
            expanded=outcome.expanded,
            error=outcome.error,
            extras={"expanded_cells": outcome.expanded_cells, "weight": self.weight},
        )


@register_planner("wastar")
class WeightedAStarPlanner(AStarPlanner):
    """Weighted A* with weight 1.5: Cost <= 1.5 * optimum, far fewer expansions."""

    def __init__(self, weight: float = 1.5) -> None:
        super().__init__(weight)
