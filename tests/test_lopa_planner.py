"""The ``lopa`` planner: weights errors name the file; returned paths are valid; any map size."""

import numpy as np
import pytest
from conftest import dead_end_map, east_first

from lopa.evaluation.rollout import greedy_rollouts
from lopa.model import attention
from lopa.model.spec import MapTable, lopa_spec
from lopa.model.weights import save_weights
from lopa.planner.learned import LopaPlanner
from planners.base import PlannerError, PlanOptions
from planners.paths import erase_loops
from planners.registry import get_planner
from terrain.cost import PaperCost, validate_path
from terrain.maps import TerrainMap


@pytest.fixture
def random_weights(tmp_path):
    spec = lopa_spec()
    path = tmp_path / "lopa.safetensors"
    save_weights(path, spec.build_network().state_dict(), {"network_kwargs": spec.network_kwargs})
    return path


def test_missing_weights_name_the_file(tmp_path, monkeypatch):
    missing = tmp_path / "absent.safetensors"
    with pytest.raises(PlannerError, match="absent.safetensors"):
        LopaPlanner(weights=str(missing))
    with pytest.raises(PlannerError, match="absent.safetensors"):
        get_planner("lopa", {"weights": str(missing)})
    monkeypatch.setenv("LOPA_WEIGHTS", str(missing))
    with pytest.raises(PlannerError, match="absent.safetensors"):
        get_planner("lopa")


def test_the_weights_parameter_beats_the_environment_variable(random_weights, tmp_path, monkeypatch):
    monkeypatch.setenv("LOPA_WEIGHTS", str(tmp_path / "elsewhere.safetensors"))
    planner = get_planner("lopa", {"weights": str(random_weights)})
    assert planner.model_files() == [random_weights, random_weights.with_suffix(".json")]
    assert planner.params == {"weights": str(random_weights)}
    with pytest.raises(PlannerError, match="weights are for planner 'dqn'"):
        spec = lopa_spec()
        other = tmp_path / "dqn_named.safetensors"
        save_weights(other, spec.build_network().state_dict(), {"planner": "dqn"})
        LopaPlanner(weights=str(other))


def test_corrupt_weights_name_the_file(tmp_path):
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"not a safetensors file")
    with pytest.raises(PlannerError, match="bad.safetensors"):
        LopaPlanner(weights=str(bad))


def test_corridor_forces_the_path_and_it_is_valid(random_weights, monkeypatch):
    z = np.full((3, 12), 1000.0)
    z[1] = np.linspace(0, 20, 12)  # only the middle row is passable; loop-free greedy must follow it
    terrain = TerrainMap(z, 100.0, name="corridor")
    monkeypatch.setenv("LOPA_WEIGHTS", str(random_weights))
    planner = get_planner("lopa")
    assert planner.model_files() == [random_weights, random_weights.with_suffix(".json")]
    result = planner.run(terrain, (1, 0), (1, 11), PlanOptions())
    validate_path(terrain, result.path, (1, 0), (1, 11))
    assert result.expanded == 11 and result.time_s > 0


@pytest.mark.parametrize("shape", [(3, 40), (3, 250), (250, 3)])
def test_maps_of_any_size_are_planned_on(random_weights, shape):
    """Maps narrower and wider than the 100-cell canvas (250: downsampled by 3): the only path is found."""
    long_side = max(shape)
    z = np.full((3, long_side), 1000.0)
    z[1] = np.linspace(0, 20, long_side)  # the middle row is the only passable way
    terrain = TerrainMap(z if shape[0] == 3 else z.T, 100.0, name="corridor")
    start, goal = ((1, 0), (1, long_side - 1)) if shape[0] == 3 else ((0, 1), (long_side - 1, 1))
    result = LopaPlanner(weights=str(random_weights)).run(terrain, start, goal, PlanOptions())
    validate_path(terrain, result.path, start, goal)
    assert result.expanded == long_side - 1


def test_each_query_builds_its_own_block_sums_once(random_weights, monkeypatch):
    """A map wider than the canvas is downsampled from its block sums: built once per query, at every
    step of that query read again, and never handed to the next query (each query pays for its own)."""
    built = []

    class CountedSums(attention.BlockSums):
        def __init__(self, elevation, nogo=None) -> None:
            built.append(elevation.shape)
            super().__init__(elevation, nogo)

    monkeypatch.setattr(attention, "BlockSums", CountedSums)
    z = np.full((3, 250), 1000.0)
    z[1] = np.linspace(0, 20, 250)
    terrain = TerrainMap(z, 100.0, name="corridor")
    planner = LopaPlanner(weights=str(random_weights))
    for query in range(2):
        result = planner.run(terrain, (1, 0), (1, 249), PlanOptions())
        assert result.expanded == 249 and built == [(3, 250)] * (query + 1)


def test_a_walled_in_start_fails_at_the_step_limit(random_weights):
    z = np.zeros((8, 8))
    z[:, 4] = 5000.0  # a wall from top to bottom: the goal cannot be reached
    result = LopaPlanner(weights=str(random_weights)).run(TerrainMap(z, 100.0), (2, 1), (6, 6), PlanOptions())
    assert (
        result.path is None and result.error == "step limit of 150 moves reached" and result.expanded == 150
    )


def test_loops_are_erased_from_a_walk():
    walk = [(0, 0), (0, 1), (1, 1), (1, 2), (1, 1), (0, 1), (0, 2), (0, 3), (0, 2), (1, 3)]
    assert erase_loops(walk) == [(0, 0), (0, 1), (0, 2), (1, 3)]
    assert erase_loops([(2, 2)]) == [(2, 2)]


def test_a_rollout_steps_back_out_of_a_dead_end_and_returns_a_simple_path():
    terrain = dead_end_map()
    passable = PaperCost().edge_costs(terrain).passable
    table = MapTable.from_maps([terrain])
    (strict,) = greedy_rollouts(east_first, table, [passable], [0], [(2, 0)], [(0, 6)], revisit=False)
    assert not strict.success and strict.error.startswith("stuck at (2, 6)")
    (rollout,) = greedy_rollouts(east_first, table, [passable], [0], [(2, 0)], [(0, 6)])
    assert rollout.success and len(rollout.walk) > len(rollout.path)
    assert len(set(rollout.path)) == len(rollout.path)  # simple: the dead end's loop is erased
    validate_path(terrain, rollout.path, (2, 0), (0, 6))
    assert rollout.path[:3] == [(2, 0), (2, 1), (1, 0)]
