"""Every planner honours no-go cells: on a map with a lake across the straight line, each returns a
valid path round the lake (the mask lives in the shared cost model, so none needs its own code)."""

import pytest
from conftest import LAKE_GOAL, LAKE_START

from planners.base import PlanOptions
from planners.registry import get_planner
from terrain.cost import path_metrics, validate_path
from terrain.graph import cost_to_go


@pytest.mark.parametrize("name", ["dijkstra", "astar", "h3dm", "rrt", "lopa"])
def test_planners_go_round_the_lake(lake_map, name):
    if name == "lopa":
        import lopa  # noqa: F401  (registers the learned planners, with the shipped weights)
    result = get_planner(name).run(lake_map, LAKE_START, LAKE_GOAL, PlanOptions(seed=0))
    assert result.path is not None, result.error
    validate_path(lake_map, result.path, LAKE_START, LAKE_GOAL)
    assert not any(lake_map.is_nogo(cell) for cell in result.path)
    optimum = cost_to_go(lake_map, LAKE_GOAL)[LAKE_START]
    assert path_metrics(lake_map, result.path).cost >= optimum * (1 - 1e-9)


def test_straight_line_fails_on_the_lake(lake_map):
    result = get_planner("straight").run(lake_map, LAKE_START, LAKE_GOAL, PlanOptions())
    assert result.path is None and "no-go cell" in result.error
