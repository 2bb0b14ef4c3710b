"""Expert demonstrations: regret from the exact cost-to-go, soft labels, and which cells get labelled."""

import numpy as np
import pytest

from lopa.train.demonstrations import (
    DemoSampler,
    SamplerConfig,
    expert_path,
    label_cells,
    soft_targets,
)
from terrain.cost import PaperCost
from terrain.graph import best_moves, cost_to_go, move_values
from terrain.maps import TerrainMap


def test_soft_targets_rank_moves_by_regret_and_skip_impassable_ones():
    regret = np.array([[0.0, 0.03, 1.0, np.inf, np.inf, 0.0, 2.0, 0.5]])
    p = soft_targets(regret, temperature=0.03)
    assert p.sum() == pytest.approx(1.0) and p[0, 3] == 0 and p[0, 4] == 0
    assert p[0, 0] == p[0, 5] > p[0, 1] > p[0, 7] > p[0, 2] > p[0, 6]
    assert p[0, 0] / p[0, 1] == pytest.approx(np.e, rel=1e-5)


def test_labels_follow_the_exact_cost_to_go(small_map):
    model = PaperCost()
    edges = model.edge_costs(small_map)
    goal = (25, 25)
    to_go = cost_to_go(small_map, goal, model, edges)
    values = move_values(edges, to_go)
    cells = np.array([[3, 4], [10, 20], [24, 25]])
    demos = label_cells(0, goal, cells, values, edges, model.flat_move_cost(small_map.cell_size), 0.03)
    best = best_moves(small_map, to_go, model, edges)
    for k, (r, c) in enumerate(cells):
        assert demos.regret[k, best[r, c]] == 0.0 and demos.targets[k].argmax() == best[r, c]
        assert (demos.regret[k][~demos.passable[k]] == np.inf).all()
    np.testing.assert_array_equal(demos.states[:, 3:], [goal] * 3)
    path = expert_path(np.argmin(values, axis=0), (3, 4), goal, limit=1000)
    assert path[0] == (3, 4) and goal not in path
    assert max(abs(path[-1][0] - goal[0]), abs(path[-1][1] - goal[1])) == 1  # one move before the goal


def test_sampler_labels_only_reachable_free_cells_and_never_the_goal(small_map):
    nogo = np.zeros(small_map.shape, dtype=bool)
    nogo[10:20, 10:20] = True
    terrain = TerrainMap(small_map.elevation, small_map.cell_size, name="lake", nogo=nogo)
    model = PaperCost()
    edges = model.edge_costs(terrain)
    sampler = DemoSampler([terrain], [edges], np.ones(1), SamplerConfig(min_start_cells=10), model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        demos = sampler.sample(rng)
        assert len(demos) > 40
        cells, goal = demos.states[:, 1:3], demos.states[0, 3:5]
        assert not nogo[cells[:, 0], cells[:, 1]].any()
        assert not (cells == goal).all(axis=1).any()
        to_go = cost_to_go(terrain, tuple(goal), model, edges)
        assert np.isfinite(to_go[cells[:, 0], cells[:, 1]]).all()
        np.testing.assert_allclose(demos.targets.sum(axis=1), 1.0, rtol=1e-5)
