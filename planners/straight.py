"""``straight``: the digital straight line from start to goal, a calibration baseline.

It plans nothing: it walks :func:`terrain.moves.line_cells` and fails where the shared
validator rejects the line (a move steeper than the slope limit). On terrain whose optimum
hugs the straight line, any planner should beat it; a learned or heuristic planner whose mean
ratio to the optimum is above this line's has not learned to read the terrain. ``expanded``
is ``None`` (nothing is searched).
"""

from __future__ import annotations

from planners.base import Planner, PlanOptions, PlanResult
from planners.registry import register_planner
from terrain.cost import validate_path
from terrain.errors import InvalidPathError
from terrain.maps import TerrainMap
from terrain.moves import Cell, line_cells
from terrain.query import check_query


@register_planner("straight")
class StraightLinePlanner(Planner):
    """The 8-connected straight line; a failure row where it crosses an impassable slope."""

    def plan(self, terrain: TerrainMap, start: Cell, goal: Cell, options: PlanOptions) -> PlanResult:
        check_query(terrain, start, goal)
        path = line_cells(start, goal)
        try:
            validate_path(terrain, path, start, goal, options.cost_model)
        except InvalidPathError as exc:
            return PlanResult(path=None, error=f"no path: the straight line is impassable ({exc})")
        return PlanResult(path=path)
