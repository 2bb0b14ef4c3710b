"""OMPL RRT / RRT*: exact repeatability under a seed, grid conversion of segments, tree extras."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import rough_map
from hypothesis import given
from hypothesis import strategies as st

from planners import PlanOptions, get_planner
from planners.paths import erase_loops
from planners.rrt import GridSegments, allowed_cells
from terrain.cost import PaperCost, path_metrics, validate_path
from terrain.maps import TerrainMap
from terrain.moves import line_cells

TERRAIN = rough_map(5)
START, GOAL = (2, 3), (27, 26)

cells = st.tuples(st.integers(-20, 20), st.integers(-20, 20))


@given(a=cells, b=cells)
def test_line_cells_is_an_8_connected_walk_between_the_end_points(a, b):
    line = line_cells(a, b)
    assert line[0] == a and line[-1] == b
    assert len(line) == max(abs(b[0] - a[0]), abs(b[1] - a[1])) + 1
    steps = np.abs(np.diff(np.array(line).reshape(-1, 2), axis=0))
    assert (steps.max(axis=1, initial=1) == 1).all()


def test_joined_walks_drop_repeats_and_cut_loops():
    walks = [[(0, 0), (0, 1), (1, 2)], [(1, 2), (1, 1), (0, 1)], [(0, 1), (0, 2)]]
    assert erase_loops(itertools.chain.from_iterable(walks)) == [(0, 0), (0, 1), (0, 2)]


def test_impassable_diagonal_is_split_into_two_straight_steps():
    # the diagonal climbs 100 m over 141 m (35 deg), each straight half 50 m over 100 m (27 deg)
    terrain = TerrainMap(np.array([[0.0, 50.0], [50.0, 100.0]]), 100.0)
    edges = PaperCost().edge_costs(terrain)
    walk, cost = GridSegments(edges, np.ones((2, 2), bool)).walk((0, 0), (1, 1))
    assert walk is not None and len(walk) == 3 and walk[1] in {(0, 1), (1, 0)}
    validate_path(terrain, walk, (0, 0), (1, 1))
    assert cost == pytest.approx(path_metrics(terrain, walk).cost)
    blocked = np.ones((2, 2), bool)
    blocked[0, 1] = blocked[1, 0] = False
    assert GridSegments(edges, blocked).walk((0, 0), (1, 1)) == (None, np.inf)


def test_segment_cost_is_the_shared_cost_of_its_walk():
    segments = GridSegments(PaperCost().edge_costs(TERRAIN), np.ones(TERRAIN.shape, bool))
    walk, cost = segments.walk((3, 4), (11, 9))
    validate_path(TERRAIN, walk, (3, 4), (11, 9))
    assert cost == pytest.approx(path_metrics(TERRAIN, walk).cost, rel=1e-12)


def test_filter_rejects_peaks_and_valleys_but_keeps_start_and_goal():
    z = TERRAIN.elevation.copy()
    z[10, 10] += 150.0
    z[20, 5] -= 150.0
    allowed = allowed_cells(TerrainMap(z, 100.0), START, GOAL, 0.05, 1.5, 0.25)
    assert not allowed[10, 10] and not allowed[20, 5]
    assert allowed[START] and allowed[GOAL] and allowed.mean() > 0.5


@pytest.mark.parametrize("name", ["rrt", "rrtstar"])
def test_seeded_run_repeats_exactly(name):
    first = get_planner(name).run(TERRAIN, START, GOAL, PlanOptions(seed=11))
    other = get_planner(name).run(TERRAIN, START, GOAL, PlanOptions(seed=12))
    again = get_planner(name).run(TERRAIN, START, GOAL, PlanOptions(seed=11))
    assert first.path is not None, first.error
    validate_path(TERRAIN, first.path, START, GOAL)
    assert again.path == first.path and again.expanded == first.expanded
    np.testing.assert_array_equal(again.extras["tree"], first.extras["tree"])
    assert not np.array_equal(other.extras["tree"], first.extras["tree"])


def test_tree_extras_are_the_tree_edges():
    result = get_planner("rrt").run(TERRAIN, START, GOAL, PlanOptions(seed=1))
    tree = result.extras["tree"]
    assert tree.shape == (result.expanded - 1, 2, 2)
    assert (tree >= 0).all() and (tree <= TERRAIN.rows - 1).all()
    assert any(tuple(edge[0]) == START for edge in tree)


def test_rrtstar_improves_on_unsimplified_rrt_on_average():
    raw_rrt = get_planner("rrt", {"simplify": False})
    rrt = rrtstar = 0.0
    for seed in range(3):
        options = PlanOptions(seed=seed)
        rrt += path_metrics(TERRAIN, raw_rrt.run(TERRAIN, START, GOAL, options).path).cost
        rrtstar += path_metrics(TERRAIN, get_planner("rrtstar").run(TERRAIN, START, GOAL, options).path).cost
    assert rrtstar < rrt


@pytest.mark.parametrize("simplify_max", [False, True])
def test_simplified_path_is_valid_and_no_costlier_than_the_raw_one(simplify_max):
    simplified = get_planner("rrt", {"simplify_max": simplify_max})
    raw = get_planner("rrt", {"simplify": False})
    terrain = rough_map(8, 40)
    start, goal = (3, 2), (36, 37)
    gains = []
    for seed in range(6):
        options = PlanOptions(seed=seed)
        result = simplified.run(terrain, start, goal, options)
        unsimplified = raw.run(terrain, start, goal, options)  # the same seed grows the same tree
        for path in (result.path, unsimplified.path):
            assert path is not None
            validate_path(terrain, path, start, goal)
        cost, raw_cost = (path_metrics(terrain, p).cost for p in (result.path, unsimplified.path))
        assert result.extras["raw_cost"] == pytest.approx(raw_cost, rel=1e-9)
        assert cost <= raw_cost * (1 + 1e-12)
        assert result.extras["simplified"] == (cost < raw_cost)
        gains.append(raw_cost - cost)
    assert max(gains) > 0  # simplification does shorten some paths


def test_bidirectional_rrt_finds_valid_paths():
    planner = get_planner("rrt", {"bidirectional": True})
    result = planner.run(TERRAIN, START, GOAL, PlanOptions(seed=4))
    validate_path(TERRAIN, result.path, START, GOAL)
    assert result.extras["tree"].shape[0] > 0


def test_time_limit_is_a_safety_net():
    result = get_planner("rrtstar").run(TERRAIN, START, GOAL, PlanOptions(time_limit=0.0))
    assert result.path is None and result.error.startswith("time limit 0 s exceeded")
