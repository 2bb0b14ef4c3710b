"""The classical grid planners: exact optimum, validity, failure modes, and expansion counts."""

from __future__ import annotations

import time

import numpy as np
import pytest
import scipy.ndimage
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import PlannerError, PlanOptions, available_planners, get_planner
from terrain.cost import path_metrics, validate_path
from terrain.errors import QueryError
from terrain.graph import cost_to_go
from terrain.maps import TerrainMap

ALL_CLASSICAL = ["dijkstra", "astar", "wastar", "h3dm", "rrt", "rrtstar"]


def rough_map(seed: int, size: int = 30) -> TerrainMap:
    """Smooth hills (0..200 m) plus rough detail on 100 m cells: paths must bend round relief."""
    rng = np.random.default_rng(seed)
    hills = scipy.ndimage.gaussian_filter(rng.normal(size=(size, size)), 3.0)
    detail = scipy.ndimage.gaussian_filter(rng.normal(size=(size, size)), 1.0)
    z = 200.0 * (hills - hills.min()) / np.ptp(hills) + 40.0 * detail / np.abs(detail).max()
    return TerrainMap(z, 100.0, name=f"rough{seed}")


MAPS = [rough_map(seed) for seed in range(3)]


def walled_goal_map(size: int = 30) -> tuple[TerrainMap, tuple[int, int], tuple[int, int]]:
    """A map whose goal sits inside a ring of 1000 m walls: reachable cells around it, none from outside."""
    z = rough_map(7, size).elevation.copy()
    goal = (size // 2, size // 2)
    ring = np.zeros_like(z, dtype=bool)
    ring[goal[0] - 2 : goal[0] + 3, goal[1] - 2 : goal[1] + 3] = True
    ring[goal[0] - 1 : goal[0] + 2, goal[1] - 1 : goal[1] + 2] = False
    z[ring] += 1000.0
    return TerrainMap(z, 100.0, name="walled"), (1, 1), goal


def plan_cost(name: str, terrain: TerrainMap, start, goal) -> float:
    result = get_planner(name).run(terrain, start, goal, PlanOptions())
    assert result.path is not None, result.error
    validate_path(terrain, result.path, start, goal)
    return path_metrics(terrain, result.path).cost


cells = st.tuples(st.integers(0, 29), st.integers(0, 29))


@settings(max_examples=40, deadline=None)
@given(map_index=st.integers(0, len(MAPS) - 1), start=cells, goal=cells)
def test_astar_cost_equals_dijkstra_optimum(map_index, start, goal):
    if start == goal:
        return
    terrain = MAPS[map_index]
    optimum = cost_to_go(terrain, goal)[start]
    assert plan_cost("dijkstra", terrain, start, goal) == pytest.approx(optimum, rel=1e-9)
    assert plan_cost("astar", terrain, start, goal) == pytest.approx(optimum, rel=1e-6)


@pytest.mark.parametrize("name", ALL_CLASSICAL)
def test_every_planner_returns_a_valid_path(name):
    terrain = MAPS[0]
    for start, goal in [((0, 0), (29, 29)), ((29, 3), (2, 25))]:
        result = get_planner(name).run(terrain, start, goal, PlanOptions(seed=3))
        assert result.path is not None, result.error
        validate_path(terrain, result.path, start, goal)
        assert result.expanded is not None and result.expanded > 0


@pytest.mark.parametrize("name", ALL_CLASSICAL)
def test_walled_in_goal_fails_cleanly_and_fast(name):
    terrain, start, goal = walled_goal_map()
    t0 = time.perf_counter()
    result = get_planner(name).run(terrain, start, goal, PlanOptions(time_limit=30.0))
    assert time.perf_counter() - t0 < 10.0
    assert result.path is None
    assert result.error.startswith("no path:"), result.error


@pytest.mark.parametrize("name", ALL_CLASSICAL)
def test_goal_on_a_pillar_is_reported_unreachable_without_search(name):
    z = MAPS[1].elevation.copy()
    z[10, 10] += 1000.0
    result = get_planner(name).run(TerrainMap(z, 100.0), (0, 0), (10, 10), PlanOptions())
    assert result.path is None
    assert "goal unreachable" in result.error and result.expanded == 0


@pytest.mark.parametrize("name", ["astar", "h3dm"])
def test_time_limit_stops_the_search(name):
    terrain, start, goal = walled_goal_map(60)
    result = get_planner(name).run(terrain, start, goal, PlanOptions(time_limit=0.0))
    assert result.path is None
    assert result.error.startswith("time limit 0 s exceeded"), result.error


def test_unknown_planner_lists_the_names():
    with pytest.raises(PlannerError, match="unknown planner 'nope'") as info:
        get_planner("nope")
    for name in ALL_CLASSICAL:
        assert name in str(info.value) and name in available_planners()


@pytest.mark.parametrize(("start", "goal"), [((0, 0), (0, 0)), ((0, 0), (30, 3)), ((-1, 0), (5, 5))])
def test_bad_query_raises_query_error(start, goal):
    with pytest.raises(QueryError):
        get_planner("astar").run(MAPS[0], start, goal, PlanOptions())


def test_expanded_cells_are_the_closed_cells():
    result = get_planner("astar").run(MAPS[2], (3, 4), (27, 20), PlanOptions())
    closed = result.extras["expanded_cells"]
    assert closed.shape == (result.expanded, 2)
    assert tuple(closed[0]) == (3, 4) and tuple(closed[-1]) == (27, 20)
    assert len({tuple(c) for c in closed}) == result.expanded


def queries(terrain: TerrainMap, count: int, seed: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        s, g = (tuple(int(v) for v in rng.integers(0, terrain.rows, 2)) for _ in range(2))
        if max(abs(s[0] - g[0]), abs(s[1] - g[1])) >= terrain.rows // 2:
            out.append((s, g))
    return out


def test_h3dm_expands_fewer_cells_than_astar_and_stays_near_optimal():
    terrain = rough_map(11, 60)
    astar_expanded = h3dm_expanded = 0
    for start, goal in queries(terrain, 6, seed=1):
        optimum = cost_to_go(terrain, goal)[start]
        astar = get_planner("astar").run(terrain, start, goal, PlanOptions())
        h3dm = get_planner("h3dm").run(terrain, start, goal, PlanOptions())
        validate_path(terrain, h3dm.path, start, goal)
        assert path_metrics(terrain, h3dm.path).cost <= 1.05 * optimum
        astar_expanded += astar.expanded
        h3dm_expanded += h3dm.expanded
    assert h3dm_expanded < 0.7 * astar_expanded


def test_weighted_astar_cost_is_within_its_weight_of_the_optimum():
    planner = get_planner("wastar")
    for terrain in MAPS:
        for start, goal in queries(terrain, 5, seed=2):
            optimum = cost_to_go(terrain, goal)[start]
            result = planner.run(terrain, start, goal, PlanOptions())
            validate_path(terrain, result.path, start, goal)
            cost = path_metrics(terrain, result.path).cost
            assert optimum * (1 - 1e-9) <= cost <= planner.weight * optimum * (1 + 1e-9)


def test_weight_below_one_is_refused():
    from planners.astar import AStarPlanner

    with pytest.raises(PlannerError, match="weight"):
        AStarPlanner(weight=0.5)


def test_straight_line_is_optimal_on_flat_ground_and_fails_on_a_wall():
    flat = TerrainMap(np.zeros((20, 20)), 100.0)
    result = get_planner("straight").run(flat, (2, 3), (17, 9), PlanOptions())
    validate_path(flat, result.path, (2, 3), (17, 9))
    assert path_metrics(flat, result.path).cost == pytest.approx(cost_to_go(flat, (17, 9))[2, 3], rel=1e-9)
    walled = np.zeros((20, 20))
    walled[:, 10] = 1000.0  # a wall across the map, no way through
    result = get_planner("straight").run(TerrainMap(walled, 100.0), (5, 2), (5, 17), PlanOptions())
    assert result.path is None and result.error.startswith("no path: the straight line is impassable")
