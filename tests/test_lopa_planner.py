"""The ``lopa`` planner: weights errors name the file; returned paths are valid; any map size."""

import numpy as np
import pytest

from lopa.agent import lopa_spec
from lopa.planner import WEIGHTS_ENV, LopaPlanner
from lopa.weights import save_weights
from planners.base import PlannerError, PlanOptions
from planners.registry import get_planner
from terrain.cost import validate_path
from terrain.generator import GeneratorParams, generate_map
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
        LopaPlanner(missing)
    monkeypatch.setenv(WEIGHTS_ENV, str(missing))
    with pytest.raises(PlannerError, match="absent.safetensors"):
        get_planner("lopa")


def test_corrupt_weights_name_the_file(tmp_path):
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"not a safetensors file")
    with pytest.raises(PlannerError, match="bad.safetensors"):
        LopaPlanner(bad)


def test_corridor_forces_the_path_and_it_is_valid(random_weights, monkeypatch):
    z = np.full((3, 12), 1000.0)
    z[1] = np.linspace(0, 20, 12)  # only the middle row is passable; loop-free greedy must follow it
    terrain = TerrainMap(z, 100.0, name="corridor")
    monkeypatch.setenv(WEIGHTS_ENV, str(random_weights))
    planner = get_planner("lopa")
    assert planner.model_files() == [random_weights]
    result = planner.run(terrain, (1, 0), (1, 11), PlanOptions())
    validate_path(terrain, result.path, (1, 0), (1, 11))
    assert result.expanded == 11 and result.time_s > 0


@pytest.mark.parametrize("shape", [(100, 100), (37, 150)])
def test_any_map_size_gives_a_valid_path_or_a_reason(random_weights, shape):
    terrain = generate_map(5, GeneratorParams(rows=shape[0], cols=shape[1]), name="m")
    planner = LopaPlanner(random_weights)
    start, goal = (2, 3), (shape[0] - 3, shape[1] - 4)
    result = planner.run(terrain, start, goal, PlanOptions())
    if result.path is None:
        assert result.error
    else:
        validate_path(terrain, result.path, start, goal)
    assert result.expanded >= 1
