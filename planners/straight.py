"""``straight``: the digital straight line from start to goal, a calibration baseline.

It plans nothing: it walks :func:`terrain.moves.line_cells` and fails where a move on the
line is steeper than the slope limit. On terrain whose optimum hugs the straight line, any
planner should beat it; a learned or heuristic planner whose mean ratio to the optimum is
above this line's has not learned to read the terrain. ``expanded`` is ``None`` (nothing is
searched).
"""

from __future__ import annotations

from planners.base import Planner, PlanOptions, PlanResult
from planners.registry import register_planner
from planners.search import check_query
from terrain.maps import TerrainMap
from terrain.moves import Cell, action_of, line_cells


@register_planner("straight")
class StraightLinePlanner(Planner):
    """The 8-connected straight line; a failure row where it crosses an impassable slope."""

    def plan(self, terrain: TerrainMap, start: Cell, goal: Cell, options: PlanOptions) -> PlanResult:
        check_query(terrain, start, goal)
        passable = options.cost_model.edge_costs(terrain).passable
        path = line_cells(start, goal)
        for a, b in zip(path[:-1], path[1:], strict=True):
            if not passable[action_of(a, b), a[0], a[1]]:
                return PlanResult(
                    path=None,
                    error=f"no path: the straight line is impassable at {a} -> {b} "
                    f"(steeper than {options.cost_model.max_slope_deg:g} degrees)",
                )
        return PlanResult(path=path)
