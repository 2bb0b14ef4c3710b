"""lopa.evaluation.rollout.QueryEvaluator: what each evaluated query says (the rows the val scores,
the shipped weights' choice and experiment 1 are computed from)."""

from __future__ import annotations

import numpy as np

from lopa.evaluation.rollout import EvalResult, QueryEvaluator
from lopa.model.spec import state_columns
from terrain.cost import PaperCost, path_metrics
from terrain.graph import cost_to_go
from terrain.maps import TerrainMap
from terrain.mapsets import Query, load_map_set, write_map_set

EAST, WEST = 2, 6


def one_detour(table, states):
    """East along the row, but west once from column 2 (back to 1): a walk with one loop."""
    _, agents, _ = state_columns(states)
    q = np.zeros((len(states), 8))
    q[:, EAST] = 1.0
    q[:, WEST] = np.where((agents[:, 1] == 2) & ~one_detour.done, 2.0, 0.0)
    one_detour.done = one_detour.done | (agents[:, 1] == 2)
    return q


def corridor_evaluator(tmp_path, z: np.ndarray) -> QueryEvaluator:
    terrain = TerrainMap(z, 100.0, name="row")
    folder = write_map_set(tmp_path / "set", [terrain], [Query("row", "q0", (1, 0), (1, 5))])
    return QueryEvaluator(load_map_set(folder))


def test_a_row_scores_the_loop_erased_path_not_the_walk(tmp_path) -> None:
    evaluator = corridor_evaluator(tmp_path, np.zeros((3, 6)))
    one_detour.done = np.zeros(1, bool)
    (row,) = evaluator.evaluate(one_detour).rows
    straight = [(1, c) for c in range(6)]
    assert row["success"] and row["steps"] == 5  # the walk made 7 moves; its loop is erased
    assert row["cost"] == path_metrics(evaluator.maps[0], straight).cost and row["ratio"] == 1.0


def test_a_rollout_the_validator_rejects_is_a_failure(tmp_path) -> None:
    z = np.zeros((3, 6))
    z[:, 3] = 1000.0  # a wall across the corridor: the goal cannot be reached
    evaluator = corridor_evaluator(tmp_path, np.where(z > 0, 0.0, z))  # the queries need an optimum
    evaluator.maps[0] = TerrainMap(z, 100.0, name="row")  # the map the validator checks has the wall
    one_detour.done = np.ones(1, bool)  # straight east, through the wall
    result = evaluator.evaluate(one_detour)
    (row,) = result.rows
    assert not row["success"] and "steeper" in row["error"] and "ratio" not in row
    assert result.success_rate == 0.0 and result.mean_ratio == float("inf")
    assert not np.isfinite(cost_to_go(evaluator.maps[0], (1, 5), PaperCost())[1, 0])


def test_the_worst_ratio_is_the_largest_of_the_successes() -> None:
    rows = [{"success": True, "ratio": 1.0}, {"success": True, "ratio": 1.5}, {"success": False}]
    result = EvalResult(3, 2 / 3, 1.25, rows)
    assert result.worst_ratio == 1.5 and result.penalised_ratio(3.0) == (5.5 / 3, 3.0)
    assert EvalResult(1, 0.0, float("inf"), [{"success": False}]).worst_ratio == float("inf")
