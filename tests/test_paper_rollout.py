"""The paper's greedy rollout (no loop protection) beside the planner's, and C1 read off it."""

from __future__ import annotations

import numpy as np
from conftest import detour_q, east_then_back

from lopa.evaluation.rollout import QueryEvaluator, greedy_rollouts
from lopa.model.spec import MapTable
from terrain.cost import PaperCost, path_metrics, validate_path
from terrain.maps import TerrainMap
from terrain.mapsets import Query, load_map_set, write_map_set


def flat_corridor() -> tuple[TerrainMap, MapTable, list[np.ndarray]]:
    """The 3 x 6 flat map the rollouts walk along row 1, from (1, 0) to (1, 5): the map, its
    :class:`MapTable` and its passable moves, as :func:`greedy_rollouts` takes them."""
    terrain = TerrainMap(np.zeros((3, 6)), 100.0, name="flat")
    return terrain, MapTable.from_maps([terrain]), [PaperCost().edge_costs(terrain).passable]


def test_without_loop_protection_a_looping_policy_fails_at_the_step_limit() -> None:
    _, table, passable = flat_corridor()
    (plain,) = greedy_rollouts(
        east_then_back, table, passable, [0], [(1, 0)], [(1, 5)], max_steps=20, loop_protection=False
    )
    assert plain.error == "step limit of 20 moves reached"
    assert plain.walk[:4] == [(1, 0), (1, 1), (1, 0), (1, 1)] and len(plain.walk) == 21
    (protected,) = greedy_rollouts(east_then_back, table, passable, [0], [(1, 0)], [(1, 5)], max_steps=20)
    assert protected.success and protected.path[-1] == (1, 5)


def test_the_evaluator_passes_the_paper_rollout_through(tmp_path) -> None:
    flat, _, _ = flat_corridor()
    folder = write_map_set(tmp_path / "set", [flat], [Query("flat", "q0", (1, 0), (1, 5))])
    evaluator = QueryEvaluator(load_map_set(folder))
    protected = evaluator.evaluate(east_then_back, max_steps=20)
    assert protected.success_rate == 1.0
    plain = evaluator.evaluate(east_then_back, max_steps=20, loop_protection=False)
    assert plain.success_rate == 0.0 and plain.rows[0]["error"] == "step limit of 20 moves reached"


def test_without_loop_protection_the_path_keeps_its_loops_and_pays_for_them() -> None:
    terrain, table, passable = flat_corridor()

    one_detour = detour_q()
    (plain,) = greedy_rollouts(one_detour, table, passable, [0], [(1, 0)], [(1, 5)], loop_protection=False)
    assert plain.success and plain.path == plain.walk
    assert plain.path == [(1, 0), (1, 1), (1, 2), (1, 1), (1, 2), (1, 3), (1, 4), (1, 5)]
    validate_path(terrain, plain.path, (1, 0), (1, 5))
    straight = [(1, c) for c in range(6)]
    assert path_metrics(terrain, plain.path).cost > path_metrics(terrain, straight).cost
