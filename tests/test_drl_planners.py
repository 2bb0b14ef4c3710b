"""``lopa-drl`` and ``ldqn-drl``: the cloned planners' networks with weights trained the paper's way."""

from __future__ import annotations

import pytest

from lopa.planner.agents import WEIGHTS_DIR, same_network
from planners.base import PlannerError, PlanOptions
from planners.registry import available_planners, get_planner
from terrain.cost import PaperCost, validate_path
from terrain.mapsets import load_map_set


def test_drl_planners_are_registered_beside_the_cloned_ones() -> None:
    assert {"lopa-drl", "ldqn-drl"} <= set(available_planners())
    assert same_network("lopa", "lopa-drl") and same_network("ldqn", "ldqn-drl")
    assert not same_network("lopa-drl", "ldqn-drl")


def test_shipped_lopa_drl_weights_plan_a_valid_path() -> None:
    planner = get_planner("lopa-drl")
    assert planner.model_files() == [WEIGHTS_DIR / "lopa-drl.safetensors", WEIGHTS_DIR / "lopa-drl.json"]
    assert planner.sidecar["method"].startswith("Double DQN")
    maps = load_map_set("test")
    query = maps.queries[0]
    terrain = maps.load(query.map)
    result = planner.run(terrain, query.start, query.goal, PlanOptions())
    assert result.path is not None, result.error
    validate_path(terrain, result.path, query.start, query.goal, PaperCost())


def test_weights_load_across_training_methods_but_not_across_networks() -> None:
    # cloned LDQN weights are LDQN's network: ldqn-drl takes them; LOPA's network is refused
    assert get_planner("ldqn-drl", {"weights": str(WEIGHTS_DIR / "ldqn.safetensors")}).agent == "ldqn-drl"
    with pytest.raises(PlannerError, match="weights are for planner 'lopa', whose network is not 'ldqn-drl'"):
        get_planner("ldqn-drl", {"weights": str(WEIGHTS_DIR / "lopa.safetensors")})
