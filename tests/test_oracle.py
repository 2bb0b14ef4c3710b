"""The compiled lazy oracle (terrain.graph) against scipy's Dijkstra: the same numbers, bit for bit.

``terrain.graph.cost_to_go`` is the training expert (``lopa.train``): retrainings stay comparable
only if it returns exactly what the scipy version returned, so the comparisons are exact
(``np.array_equal``), on shipped train maps and on the rugged and canyon families (slope limit and
no-go cells), under the paper model and under ``energy`` (moves that cost nothing).
"""

from __future__ import annotations

from unittest import mock

import numpy as np
import pytest
import scipy.sparse.csgraph

import planners  # noqa: F401 (registers the built-in planners)
from planners.base import PlanOptions
from planners.registry import get_planner
from terrain.cost_models import get_cost_model
from terrain.graph import cost_to_go, grid_graph, query_optimum
from terrain.mapsets import load_map_set


def scipy_cost_to_go(terrain, goal, model) -> np.ndarray:
    """The previous implementation: scipy's Dijkstra from the goal over the reversed CSR graph."""
    reverse = grid_graph(terrain, model).T.tocsr()
    cols = terrain.shape[1]
    return scipy.sparse.csgraph.dijkstra(reverse, directed=True, indices=goal[0] * cols + goal[1]).reshape(
        terrain.shape
    )


def sample_goals(terrain, count: int, seed: int) -> list[tuple[int, int]]:
    rng = np.random.default_rng(seed)
    free = np.argwhere(~terrain.nogo_mask)
    return [tuple(int(v) for v in free[i]) for i in rng.choice(len(free), count, replace=False)]


@pytest.mark.parametrize("index", [0, 17, 49])
def test_the_training_expert_equals_scipy_on_shipped_train_maps(index):
    map_set = load_map_set("train")
    terrain = map_set.load(map_set.map_names()[index])
    model = get_cost_model("paper")
    for goal in sample_goals(terrain, 3, index):
        want = scipy_cost_to_go(terrain, goal, model)
        assert np.array_equal(cost_to_go(terrain, goal, model), want)
        assert np.array_equal(cost_to_go(terrain, goal), want)  # the default model is the paper's
        edges = model.edge_costs(terrain)  # the trainers pass the map's priced moves
        assert np.array_equal(cost_to_go(terrain, goal, model, edges), want)


@pytest.mark.parametrize(("set_name", "model_name"), [("rugged-train", "paper"), ("canyon-train", "energy")])
def test_cost_to_go_and_the_query_optimum_equal_scipy_with_walls_and_free_moves(set_name, model_name):
    map_set = load_map_set(set_name)
    terrain = map_set.load(map_set.map_names()[0])
    model = get_cost_model(model_name)
    goals = sample_goals(terrain, 4, 3)
    for goal, start in zip(goals, goals[1:] + goals[:1], strict=True):
        want = scipy_cost_to_go(terrain, goal, model)
        got = cost_to_go(terrain, goal, model)
        assert np.array_equal(got, want)
        assert (~np.isfinite(want)).any() or set_name == "rugged-train"  # canyon walls cut cells off
        optimum = query_optimum(terrain, start, goal, model)
        assert optimum == (want[start] if np.isfinite(want[start]) else None)


def test_query_optimum_is_none_for_an_unreachable_goal_and_matches_dijkstra_planner():
    map_set = load_map_set("canyon-test")
    terrain = map_set.load(map_set.map_names()[0])
    model = get_cost_model("paper")
    walled = np.argwhere(~np.isfinite(scipy_cost_to_go(terrain, map_set.queries[0].goal, model)))
    walled = [tuple(int(v) for v in cell) for cell in walled if not terrain.nogo_mask[tuple(cell)]]
    if walled:
        assert query_optimum(terrain, walled[0], map_set.queries[0].goal, model) is None
    dijkstra = get_planner("dijkstra")
    for q in [q for q in map_set.queries if q.map == map_set.map_names()[0]]:
        optimum = query_optimum(terrain, q.start, q.goal, model)
        result = dijkstra.run(terrain, q.start, q.goal, PlanOptions(cost_model=model))
        assert optimum is not None and result.path is not None
        assert result.extras["cost"] == pytest.approx(optimum, rel=1e-12)


@pytest.mark.parametrize(
    ("set_name", "model_name"),
    [("test", "paper"), ("rugged-test", "paper"), ("canyon-test", "paper"), ("real-test", "paper"),
     ("canyon-test", "energy"), ("rugged-test", "passage-v1-energy"), ("real-test", "distance")],
)  # fmt: skip
def test_the_query_optimum_is_scipys_to_the_last_bit_on_every_query_of_a_map(set_name, model_name):
    """The oracle is an A* on the model's lower bound (it reaches far fewer cells than Dijkstra):
    its Cost must still be exactly the Dijkstra value, whatever the start."""
    map_set = load_map_set(set_name)
    model = get_cost_model(model_name)
    for name in map_set.map_names()[:2]:
        terrain = map_set.load(name)
        for q in [q for q in map_set.queries if q.map == name]:
            want = scipy_cost_to_go(terrain, q.goal, model)[q.start]
            assert query_optimum(terrain, q.start, q.goal, model) == (want if np.isfinite(want) else None)


@pytest.mark.parametrize(("set_name", "model_name"), [("rugged-test", "paper"), ("canyon-test", "energy")])
def test_the_lazy_optimal_path_walks_the_optimum_the_whole_map_walk_finds(set_name, model_name):
    """optimal_path walks the query optimum's own search down from the start (nothing outside it
    priced): the path costs the optimum, and it is the path best_moves gives on the whole map's
    cost-to-go (the first optimal move in action order at each cell, wherever the search reached)."""
    from terrain.cost import path_metrics, validate_path
    from terrain.graph import best_moves, follow_moves, optimal_path

    map_set = load_map_set(set_name)
    model = get_cost_model(model_name)
    for name in map_set.map_names()[:3]:
        terrain = map_set.load(name)
        for q in [q for q in map_set.queries if q.map == name]:
            path = optimal_path(terrain, q.start, q.goal, model)
            to_go = cost_to_go(terrain, q.goal, model)
            validate_path(terrain, path, q.start, q.goal, model)
            assert path_metrics(terrain, path, model).cost == pytest.approx(to_go[q.start], rel=1e-12)
            assert path == follow_moves(best_moves(terrain, to_go, model), q.start, q.goal)


def test_the_heuristic_margin_grows_with_the_map_and_keeps_long_optima_exact():
    from terrain.cost import PaperCost
    from terrain.graph import heuristic_margin
    from terrain.maps import TerrainMap

    assert heuristic_margin(100 * 100) == pytest.approx(2.2e-12, rel=0.01)
    assert heuristic_margin(8000 * 8000) == pytest.approx(1.42e-8, rel=0.01)
    # a path of 3 x 10^3 moves on flat ground, where the bound is tight (octile distance) and each
    # move's cost is inexact in binary: with no margin the reverse A* settles the start one ulp high
    # (the sum along the path rounds below the bound), with the margin its value is Dijkstra's
    terrain, model = TerrainMap(np.zeros((3, 6000)), 3.3), PaperCost()
    start, goal = (0, 3122), (1, 0)
    exact = cost_to_go(terrain, goal, model)[start]
    assert query_optimum(terrain, start, goal, model) == exact
    with mock.patch("terrain.graph.heuristic_margin", lambda cells: 0.0):
        assert query_optimum(terrain, start, goal, model) == np.nextafter(exact, np.inf)


@pytest.mark.parametrize("set_name", ["canyon-test", "rugged-test"])
def test_reaches_is_where_the_cost_to_go_is_finite(set_name):
    from terrain.graph import reaches

    terrain = load_map_set(set_name).load(load_map_set(set_name).map_names()[0])
    for goal in ((0, 0), (terrain.rows // 2, terrain.cols // 3)):
        if terrain.is_nogo(goal):
            continue
        reached = reaches(terrain, goal)
        assert np.array_equal(reached, np.isfinite(cost_to_go(terrain, goal)))
        assert set_name != "canyon-test" or not reached.all()  # its walls and lakes cut cells off
