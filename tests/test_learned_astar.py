"""``learned-astar``: its network is fully convolutional, training and planning read the same inputs,
the planner is ``astar`` when the network says ``cf == 1``, its weights round-trip through
safetensors with their sidecar, and a tiny training run writes its files and resumes."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

import lopa  # noqa: F401  (registers learned-astar)
from lopa.model.heuristic_net import N_INPUTS, HeuristicUNet, heuristic_inputs, predict_cf
from lopa.model.weights import save_weights
from lopa.planner import learned_astar
from lopa.planner.learned_astar import NAME, load_heuristic_network
from lopa.train.heuristic import (
    HeuristicConfig,
    HeuristicTrainer,
    correction_factor,
    dihedral,
    make_labels,
    training_sample,
)
from planners import PlannerError, PlanOptions, get_planner
from planners.base import MapSetup, PlanningProblem
from terrain.cost import PaperCost, path_metrics, validate_path
from terrain.generator import GeneratorParams, generate_map
from terrain.graph import cost_to_go
from terrain.maps import TerrainMap
from terrain.mapsets import write_map_set
from terrain.query import Query

MODEL = PaperCost()


def walled_map(seed: int = 3, rows: int = 24, cols: int = 30) -> TerrainMap:
    """A small generated map with a no-go wall that has one gap, so paths must detour."""
    terrain = generate_map(seed, GeneratorParams(rows=rows, cols=cols), name=f"walled_{seed}")
    nogo = np.zeros((rows, cols), dtype=bool)
    nogo[2:, cols // 2] = True
    return TerrainMap(terrain.elevation, terrain.cell_size, terrain.name, nogo=nogo)


def stub_weights(tmp_path, cf_one: bool, width: int = 4, depth: int = 2):
    """Weights of a small U-Net with a sidecar: with ``cf_one`` every output is exactly 1 (zero
    weights, a large head bias), else a fixed random network."""
    torch.manual_seed(0)
    network = HeuristicUNet(width=width, depth=depth)
    if cf_one:
        with torch.no_grad():
            for p in network.parameters():
                p.zero_()
            network.head.bias.fill_(40.0)
    path = tmp_path / ("one.safetensors" if cf_one else "random.safetensors")
    save_weights(
        path, network.state_dict(), {"planner": NAME, "network_kwargs": {"width": width, "depth": depth}}
    )
    return path, network


@pytest.mark.parametrize("shape", [(16, 16), (37, 53)])
def test_the_network_is_fully_convolutional(shape):
    network = HeuristicUNet(width=4, depth=3)
    terrain = generate_map(1, GeneratorParams(rows=shape[0], cols=shape[1]))
    inputs = heuristic_inputs(terrain, (shape[0] // 2, 3), MODEL)
    assert inputs.shape == (N_INPUTS, *shape)
    cf = predict_cf(network, inputs)
    assert cf.shape == shape and np.all((cf > 0) & (cf < 1))
    # a map's prediction does not depend on another map in the batch
    batch = np.stack([inputs, heuristic_inputs(terrain, (1, 1), MODEL)])
    np.testing.assert_allclose(predict_cf(network, batch)[0], cf, rtol=1e-5, atol=1e-6)


def test_training_and_planning_read_the_same_inputs(monkeypatch, tmp_path):
    terrain = walled_map()
    goal = (20, 25)
    labels = make_labels([terrain], 2, np.random.default_rng(0), MODEL)
    inputs, _ = training_sample(labels, 0, 0, MODEL)
    sample_goal = tuple(int(v) for v in labels.goals[0])
    np.testing.assert_array_equal(inputs, heuristic_inputs(terrain, sample_goal, MODEL))
    seen = []

    def spy(network, planner_inputs):
        seen.append(planner_inputs)
        return np.ones(planner_inputs.shape[1:])

    monkeypatch.setattr(learned_astar, "predict_cf", spy)
    path, _ = stub_weights(tmp_path, cf_one=False)
    get_planner(NAME, {"weights": str(path)}).run(terrain, (3, 2), goal, PlanOptions())
    np.testing.assert_array_equal(seen[0], heuristic_inputs(terrain, goal, MODEL))


@pytest.mark.parametrize("k", range(8))
def test_turned_labels_are_the_labels_of_the_turned_map(k):
    """The augmentation is exact: the turned cf equals cf computed on the turned map."""
    terrain = walled_map(rows=12, cols=12)
    labels = make_labels([terrain], 1, np.random.default_rng(1), MODEL)
    inputs, target = training_sample(labels, 0, k, MODEL)
    nogo = dihedral(terrain.nogo, k)
    turned = TerrainMap(dihedral(terrain.elevation, k), terrain.cell_size, nogo=nogo)
    goal = tuple(int(v) for v in np.argwhere(inputs[1] == 1.0)[0])
    expected = correction_factor(turned, goal, cost_to_go(turned, goal, MODEL), MODEL)
    np.testing.assert_allclose(target, expected, rtol=1e-6, equal_nan=True)
    assert np.nanmax(target) <= 1.0 + 1e-6 and np.nanmin(target) > 0


def test_with_cf_one_the_planner_is_astar(tmp_path):
    path, _ = stub_weights(tmp_path, cf_one=True)
    planner = get_planner(NAME, {"weights": str(path)})
    astar = get_planner("astar")
    terrain = walled_map()
    for start, goal in [((3, 2), (20, 25)), ((22, 28), (0, 0))]:
        ours = planner.run(terrain, start, goal, PlanOptions())
        exact = astar.run(terrain, start, goal, PlanOptions())
        validate_path(terrain, ours.path, start, goal, MODEL)
        assert path_metrics(terrain, ours.path).cost == pytest.approx(path_metrics(terrain, exact.path).cost)
        assert ours.expanded == exact.expanded and ours.path == exact.path
        assert 0 < ours.network_s < ours.time_s and exact.network_s is None


def test_a_random_network_still_finds_a_valid_path_on_a_tiny_map(tmp_path):
    path, _ = stub_weights(tmp_path, cf_one=False)
    terrain = walled_map()
    result = get_planner(NAME, {"weights": str(path), "weight": 1.5}).run(
        terrain, (3, 2), (20, 25), PlanOptions()
    )
    validate_path(terrain, result.path, (3, 2), (20, 25), MODEL)
    assert result.extras["weight"] == 1.5


def test_the_weights_round_trip_through_safetensors_with_their_sidecar(tmp_path):
    path, network = stub_weights(tmp_path, cf_one=False)
    loaded, sidecar = load_heuristic_network(path)
    assert sidecar == {"planner": NAME, "network_kwargs": {"width": 4, "depth": 2}}
    inputs = heuristic_inputs(walled_map(), (5, 5), MODEL)
    np.testing.assert_array_equal(predict_cf(loaded, inputs), predict_cf(network, inputs))
    planner = get_planner(NAME, {"weights": str(path)})
    assert planner.model_files() == [path, path.with_suffix(".json")]
    path.with_suffix(".json").write_text(json.dumps({"planner": "lopa"}))
    with pytest.raises(PlannerError, match="weights are for planner 'lopa'"):
        load_heuristic_network(path)
    with pytest.raises(PlannerError, match="weights file not found"):
        get_planner(NAME, {"weights": str(tmp_path / "none.safetensors")})


def test_the_planner_prices_moves_with_the_runs_cost_model(tmp_path):
    """Under another model its answer is that model's A* path (with cf == 1)."""
    from terrain.cost_models import get_cost_model

    model = get_cost_model("distance")
    path, _ = stub_weights(tmp_path, cf_one=True)
    terrain = walled_map()
    setup = MapSetup(model.edge_costs(terrain))
    problem = PlanningProblem(terrain, (3, 2), (20, 25), setup, PlanOptions(cost_model=model))
    ours = learned_astar.guided_search(load_heuristic_network(path)[0], problem)
    exact = get_planner("astar").run(terrain, (3, 2), (20, 25), PlanOptions(cost_model=model))
    assert ours.path == exact.path


@pytest.fixture
def tiny_sets(tmp_path):
    """A train set and a val set of two 16 x 16 maps each."""
    sets = {}
    for name, seeds in (("train", (700, 701)), ("val", (710, 711))):
        maps = [generate_map(s, GeneratorParams(rows=16, cols=16), name=f"{name}_{s}") for s in seeds]
        queries = [Query(m.name, "q0", (1, 1), (14, 13)) for m in maps]
        sets[name] = str(write_map_set(tmp_path / name, maps, queries))
    return sets


def test_a_tiny_training_run_writes_its_files_and_resumes(tmp_path, tiny_sets):
    out = tmp_path / "run"
    overrides = {"width": "4", "depth": "2", "goals_per_map": "2", "batch_size": "2", "eval_every_steps": "2",
                 "log_every": "1", "max_steps": "4"}  # fmt: skip
    config = HeuristicConfig().with_overrides(overrides)
    progress = HeuristicTrainer(config, [tiny_sets["train"]], [tiny_sets["val"]], out).run()
    assert progress.step == 4 and progress.best_step in (2, 4)
    for name in ("checkpoint.pt", "train.csv", "val.csv", "learned-astar.safetensors", "learned-astar.json",
                 "evals/step_2.safetensors", "evals/step_4.json"):  # fmt: skip
        assert (out / name).is_file(), name
    sidecar = json.loads((out / "learned-astar.json").read_text())
    assert sidecar["planner"] == NAME and sidecar["network_kwargs"] == {"width": 4, "depth": 2}
    assert set(sidecar["train_manifest_sha256"]) == {tiny_sets["train"]}
    assert sidecar["val"][tiny_sets["val"]]["success_rate"] == 1.0
    planner = get_planner(NAME, {"weights": str(out / "learned-astar.safetensors")})
    assert planner.sidecar["steps"] == progress.best_step
    longer = HeuristicConfig().with_overrides({**overrides, "max_steps": "6"})
    resumed = HeuristicTrainer(longer, [tiny_sets["train"]], [tiny_sets["val"]], out).run(resume=True)
    assert resumed.step == 6
    assert [int(line.split(",")[0]) for line in (out / "val.csv").read_text().splitlines()[1:]] == [2, 4, 6]
    other = HeuristicConfig().with_overrides({**overrides, "width": "5"})
    with pytest.raises(Exception, match="config differs"):
        HeuristicTrainer(other, [tiny_sets["train"]], [tiny_sets["val"]], out).run(resume=True)


def test_the_shipped_weights_are_documented_and_plan_valid_paths():
    """The shipped file is under 20 MB, its sidecar names the train sets as they are now, and the
    planner solves a query of every family with a valid path."""
    from lopa.planner.agents import WEIGHTS_DIR
    from terrain.mapsets import load_map_set

    planner = get_planner(NAME)
    assert planner.weights == WEIGHTS_DIR / f"{NAME}.safetensors"
    assert planner.weights.stat().st_size < 20e6
    sidecar = planner.sidecar
    for name, digest in sidecar["train_manifest_sha256"].items():
        assert load_map_set(name).manifest_sha256() == digest
    assert set(sidecar["val"]) == {"val", "rugged-val", "canyon-val"}
    assert {"wall_time_s", "time_budget_s", "torch_version", "command", "seed", "git_commit"} <= set(sidecar)
    for family in ("test", "canyon-test", "real-test"):
        map_set = load_map_set(family)
        query = map_set.queries[0]
        terrain = map_set.load(query.map)
        result = planner.run(terrain, query.start, query.goal, PlanOptions())
        validate_path(terrain, result.path, query.start, query.goal, MODEL)
