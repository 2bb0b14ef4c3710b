"""``learned-astar``: its network is fully convolutional, training and planning read the same inputs,
a map larger than a tile gets the whole-map pass's cf from tiles with a halo, the search prices
moves lazily under a model with a kernel (the whole-map table's answers) and from the table under
one without, the planner is ``astar`` when the network says ``cf == 1``, its weights round-trip
through safetensors with their sidecar, and a tiny training run writes its files and resumes."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

import lopa  # noqa: F401  (registers learned-astar)
from lopa.model import heuristic_net
from lopa.model.heuristic_net import (
    HEIGHT_SCALE_CELLS,
    N_INPUTS,
    OFFSET_SCALE,
    HeuristicUNet,
    heuristic_inputs,
    predict_cf,
    query_cf,
)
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
from terrain.cost import PaperCost, cost_lower_bound, path_metrics, validate_path
from terrain.cost_models import get_cost_model
from terrain.generator import GeneratorParams, generate_map
from terrain.graph import cost_to_go
from terrain.local_moves import LocalMoves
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

    monkeypatch.setattr(heuristic_net, "predict_cf", spy)
    path, _ = stub_weights(tmp_path, cf_one=False)
    get_planner(NAME, {"weights": str(path)}).run(terrain, (3, 2), goal, PlanOptions())
    np.testing.assert_array_equal(seen[0], heuristic_inputs(terrain, goal, MODEL))


def test_the_inputs_are_their_definitions():
    """Every channel as the module docstring defines it, the passability cell by cell
    (:class:`LocalMoves`, ``edge_costs``'s rules priced one cell at a time): training's inputs are
    those it had before tiles came."""
    terrain, goal = walled_map(), (20, 25)
    inputs = heuristic_inputs(terrain, goal, MODEL)
    rows, cols = terrain.shape
    z = terrain.elevation
    np.testing.assert_array_equal(
        inputs[0], ((z - z[goal]) / (HEIGHT_SCALE_CELLS * 100.0)).astype(np.float32)
    )
    assert inputs[1].sum() == 1.0 and inputs[1][goal] == 1.0
    np.testing.assert_array_equal(inputs[2], terrain.nogo)
    lower = cost_lower_bound(terrain, goal, MODEL)
    np.testing.assert_array_equal(inputs[3], np.log1p(lower / MODEL.flat_move_cost(100.0)).astype(np.float32))
    local = LocalMoves(terrain, MODEL)
    for r in range(rows):
        for c in range(cols):
            np.testing.assert_array_equal(inputs[4:12, r, c], local[:, r, c])
    offsets = np.tanh((goal[0] - np.arange(rows))[:, None] / OFFSET_SCALE) + np.zeros(cols)
    np.testing.assert_array_equal(inputs[12], offsets.astype(np.float32))
    np.testing.assert_array_equal(
        inputs[13],
        np.tanh((goal[1] - np.arange(cols)) / OFFSET_SCALE)[None].repeat(rows, 0).astype(np.float32),
    )


@pytest.mark.parametrize("model", [MODEL, get_cost_model("passage-v1-elevation")], ids=lambda m: m.name)
@pytest.mark.parametrize("window", [(0, 9, 0, 7), (5, 24, 11, 30), (3, 17, 14, 16), (20, 21, 25, 26)])
def test_a_windows_inputs_are_the_whole_maps_inputs_there(model, window):
    """A tile's inputs, its moves priced on its own window (no whole-map pricing), are the whole
    map's: at the map's edge, across the no-go wall, with the goal inside the window or not."""
    terrain, goal = walled_map(), (20, 25)
    r0, r1, c0, c1 = window
    rows_at, cols_at = slice(r0, r1), slice(c0, c1)
    lower = cost_lower_bound(terrain, goal, model)
    whole = heuristic_inputs(terrain, goal, model, lower=lower)
    tile = heuristic_inputs(terrain, goal, model, lower=lower, window=(rows_at, cols_at))
    np.testing.assert_array_equal(tile, whole[:, rows_at, cols_at])
    passable = model.edge_costs(terrain).passable
    np.testing.assert_array_equal(
        heuristic_inputs(terrain, goal, model, passable, lower, (rows_at, cols_at)), tile
    )


@pytest.mark.parametrize("depth", [2, 3])
def test_the_receptive_radius_bounds_how_far_one_cell_reaches(depth):
    """One input cell, perturbed, changes the output no farther than ``receptive_radius`` (and
    nearly that far: the bound is tight); the halo covers it on the max-pools' grid."""
    torch.manual_seed(0)
    network = HeuristicUNet(width=4, depth=depth)
    side = 256
    inputs = np.random.default_rng(0).normal(size=(N_INPUTS, side, side)).astype(np.float32)
    base = predict_cf(network, inputs)
    reach = 0
    for offset in range(network.multiple):
        cell = side // 2 + offset
        moved = inputs.copy()
        moved[:, cell, cell] += 5.0
        rr, cc = np.nonzero(predict_cf(network, moved) != base)
        reach = max(reach, np.abs(rr - cell).max(), np.abs(cc - cell).max())
    assert network.receptive_radius - network.multiple < reach <= network.receptive_radius
    assert network.halo >= network.receptive_radius and network.halo % network.multiple == 0


def sharp_network(depth: int = 3) -> HeuristicUNet:
    """A random U-Net whose weights are doubled, so a cell's output depends visibly on far cells (a
    freshly initialised one damps them below the tolerance)."""
    torch.manual_seed(0)
    network = HeuristicUNet(width=4, depth=depth, initial_cf=0.5)
    with torch.no_grad():
        for module in network.modules():
            if isinstance(module, torch.nn.Conv2d):
                module.weight.mul_(2.0)
    return network


@pytest.mark.parametrize("depth", [2, 3])
def test_tiled_cf_is_the_whole_map_cf(monkeypatch, depth):
    """A 300 x 270 map on 64-cell tiles: the whole-map pass's cf to float rounding, whether the
    tiles price their own moves or read the whole map's; without the halo it is not."""
    network = sharp_network(depth)
    terrain = walled_map(4, rows=300, cols=270)
    goal = (210, 37)
    lower = cost_lower_bound(terrain, goal, MODEL)
    whole = predict_cf(network, heuristic_inputs(terrain, goal, MODEL, lower=lower))
    np.testing.assert_allclose(
        query_cf(network, terrain, goal, MODEL, lower, tile=64), whole, rtol=0, atol=1e-5
    )
    passable = MODEL.edge_costs(terrain).passable
    tiled = query_cf(network, terrain, goal, MODEL, lower, passable, tile=64)
    np.testing.assert_allclose(tiled, whole, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(query_cf(network, terrain, goal, MODEL, lower), whole)  # fits one tile
    monkeypatch.setattr(HeuristicUNet, "halo", property(lambda self: self.multiple))
    assert np.abs(query_cf(network, terrain, goal, MODEL, lower, tile=64) - whole).max() > 1e-4
    with pytest.raises(ValueError, match="tile must be a positive multiple"):
        query_cf(network, terrain, goal, MODEL, lower, tile=66)


def test_a_network_deeper_than_the_default_tile_still_answers():
    """Depth 10 (maps padded to 1024, more than TILE_SIDE; a sidecar may ask for it): the default
    tile is rounded up to the network's multiple, so a 520-row map is one pass, not a ValueError."""
    torch.manual_seed(0)
    network = HeuristicUNet(width=1, depth=10)
    terrain = walled_map(rows=520, cols=20)
    goal = (500, 5)
    lower = cost_lower_bound(terrain, goal, MODEL)
    whole = predict_cf(network, heuristic_inputs(terrain, goal, MODEL, lower=lower))
    np.testing.assert_array_equal(query_cf(network, terrain, goal, MODEL, lower), whole)


@pytest.mark.parametrize("shape", [(2, 70), (70, 2), (3, 70), (70, 37)])
def test_two_row_two_column_and_narrow_maps_tile_as_the_whole_map(shape):
    """Tiles of 16 (halo 32 at depth 2, wider than the map's short side; maps are 2 x 2 at least):
    the whole-map pass's cf."""
    network = sharp_network(depth=2)
    terrain = TerrainMap(np.cumsum(np.random.default_rng(1).normal(0.0, 20.0, shape), axis=0), 100.0)
    goal = (shape[0] - 1, shape[1] // 2)
    lower = cost_lower_bound(terrain, goal, MODEL)
    whole = predict_cf(network, heuristic_inputs(terrain, goal, MODEL, lower=lower))
    tiled = query_cf(network, terrain, goal, MODEL, lower, tile=16)
    np.testing.assert_allclose(tiled, whole, rtol=0, atol=1e-5)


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


def test_lazy_pricing_gives_the_whole_map_pricings_answer(tmp_path):
    """Under a model with a kernel the set-up prices nothing and each query's search and inputs
    price moves from the map; the path, Cost and expansions are those of the whole-map table."""
    path, network = stub_weights(tmp_path, cf_one=False, depth=3)
    planner = get_planner(NAME, {"weights": str(path)})
    assert not planner.prices_map(MODEL)
    terrain = walled_map()
    setup = planner.setup(terrain, MODEL)
    assert setup.edges is None
    for start, goal in [((3, 2), (20, 25)), ((22, 28), (0, 0))]:
        lazy = planner.run(terrain, start, goal, PlanOptions(), setup)
        table = MapSetup(MODEL.edge_costs(terrain))
        whole = learned_astar.guided_search(
            network, PlanningProblem(terrain, start, goal, table, PlanOptions())
        )
        validate_path(terrain, lazy.path, start, goal, MODEL)
        assert lazy.path == whole.path and lazy.expanded == whole.expanded
        assert lazy.extras["cost"] == whole.extras["cost"]


def test_on_tiles_the_planner_finds_a_valid_path(tmp_path, monkeypatch):
    """A 100 x 90 map on 32-cell tiles: the planner reads the network tile by tile, each window
    (tile and halo) smaller than the map, and its path is valid (whether it is the whole-map
    pass's path depends on ties broken by float rounding, so that is not asserted)."""
    path, _ = stub_weights(tmp_path, cf_one=False, depth=2)
    monkeypatch.setattr(heuristic_net, "TILE_SIDE", 32)
    seen = []
    real = heuristic_net.predict_cf
    monkeypatch.setattr(heuristic_net, "predict_cf", lambda net, x: seen.append(x.shape) or real(net, x))
    terrain = walled_map(rows=100, cols=90)
    result = get_planner(NAME, {"weights": str(path)}).run(terrain, (3, 2), (95, 80), PlanOptions())
    validate_path(terrain, result.path, (3, 2), (95, 80), MODEL)
    assert len(seen) == 4 * 3 and all(shape[1:] != terrain.shape for shape in seen)


def test_under_a_model_without_a_kernel_it_prices_the_whole_map(tmp_path, monkeypatch):
    """A plug-in model (no compiled kernel): the set-up prices the map, the network reads its
    passability from that table, and with cf == 1 the answer is that model's A* path."""

    class PlugIn(PaperCost):
        def price(self, d_xy, dh, distance):
            return super().price(d_xy, dh, distance)

    model = PlugIn(name="plug-in", w_energy=0.5)
    assert model.kernel() is None
    path, _ = stub_weights(tmp_path, cf_one=True)
    planner = get_planner(NAME, {"weights": str(path)})
    assert planner.prices_map(model)
    seen = []
    real = heuristic_net.query_cf
    monkeypatch.setattr(learned_astar, "query_cf", lambda *a: seen.append(a[5]) or real(*a))
    terrain = walled_map()
    ours = planner.run(terrain, (3, 2), (20, 25), PlanOptions(cost_model=model))
    exact = get_planner("astar").run(terrain, (3, 2), (20, 25), PlanOptions(cost_model=model))
    assert ours.path == exact.path and ours.expanded == exact.expanded
    np.testing.assert_array_equal(seen[0], model.edge_costs(terrain).passable)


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
