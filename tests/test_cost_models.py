"""Cost models as an axis: every preset keeps A* exact, an inconsistent bound is caught, the
registry and the command line build and record the chosen model, the environment prices with it."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np
import pytest
from conftest import one_query_set, read_csv

from bench.run import BenchConfig, main, run_benchmark
from planners.base import Planner, PlanOptions
from planners.registry import get_planner, register_planner
from terrain.cost import CostModel, CostModelError, PaperCost, path_metrics, validate_path
from terrain.cost_models import (
    PassageEnergyCost,
    available_cost_models,
    describe_cost_models,
    get_cost_model,
    model_label,
    parse_cost_params,
    register_cost_model,
    resolve_cost_model,
)
from terrain.env import TerrainEnv
from terrain.generator import GeneratorParams, generate_map
from terrain.graph import cost_to_go
from terrain.maps import TerrainMap
from terrain.mapsets import Query
from terrain.moves import MOVES

RANDOM_MAPS = [generate_map(seed, GeneratorParams(rows=24, cols=24), name=f"r{seed}") for seed in (1, 2, 3)]
MODELS = [get_cost_model(name) for name in ("paper", "distance", "energy", "passage-energy")] + [
    get_cost_model("paper", {"mu": 0.3}),
    get_cost_model("paper", {"mass": 3000.0, "max_slope_deg": 20.0}),
    get_cost_model("passage-energy", {"weight": 9.81}),
    get_cost_model("passage-v1-slope-uphill"),
    get_cost_model("passage-v1-elevation"),
]


@dataclass(frozen=True, kw_only=True)
class OverconfidentCost(PaperCost):
    """The paper model with its lower bound tripled: neither admissible nor consistent."""

    name: str = "overconfident"

    def lower_bound(self, terrain: TerrainMap, goal: tuple[int, int]) -> np.ndarray:
        return 3.0 * super().lower_bound(terrain, goal)


def astar_misses(model: CostModel, queries_per_map: int = 6) -> list[tuple[str, float, float]]:
    """Queries on :data:`RANDOM_MAPS` where A*'s Cost differs from the exact optimum (Dijkstra)."""
    rng = np.random.default_rng(0)
    misses = []
    for terrain in RANDOM_MAPS:
        for _ in range(queries_per_map):
            goal = tuple(int(x) for x in rng.integers(0, 24, size=2))
            to_go = cost_to_go(terrain, goal, model)
            reachable = np.argwhere(np.isfinite(to_go) & (to_go > 0))
            start = tuple(int(x) for x in reachable[rng.integers(len(reachable))])
            result = get_planner("astar").run(terrain, start, goal, PlanOptions(cost_model=model))
            validate_path(terrain, result.path, start, goal, model)
            cost = path_metrics(terrain, result.path, model).cost
            if cost != pytest.approx(to_go[start], rel=1e-9):
                misses.append((terrain.name, cost, float(to_go[start])))
    return misses


def row_map(*heights: float) -> TerrainMap:
    """Two equal rows of ``heights`` on 100 m cells: a path along row 0 climbs exactly these."""
    return TerrainMap(np.array([heights, heights], dtype=float), 100.0)


def test_every_preset_is_registered():
    assert {"paper", "distance", "energy", "passage-energy"} <= set(available_cost_models())


@pytest.mark.parametrize("model", MODELS, ids=model_label)
def test_astar_equals_the_exact_optimum_under_every_model(model):
    assert astar_misses(model) == []


@pytest.mark.parametrize("model", MODELS, ids=model_label)
def test_every_lower_bound_is_consistent_move_by_move(model):
    terrain = RANDOM_MAPS[0]
    goal = (17, 5)
    h = model.lower_bound(terrain, goal)
    edges = model.edge_costs(terrain)
    rows, cols = terrain.shape
    assert h[goal] == 0.0
    for a, (dr, dc) in enumerate(MOVES):
        r, c = np.nonzero(edges.passable[a])
        assert np.all(h[r, c] <= edges.cost[a, r, c] + h[r + dr, c + dc] + 1e-9), (model_label(model), a)


@pytest.mark.parametrize("model", MODELS, ids=model_label)
def test_a_windows_prices_are_the_whole_maps_there(model):
    """``edge_costs`` of a window prices the moves out of its cells to anywhere on the map (its
    neighbours outside it included, map-dependent models with the whole map's constants)."""
    terrain = RANDOM_MAPS[1]
    nogo = np.zeros(terrain.shape, dtype=bool)
    nogo[4:20, 9] = True
    terrain = TerrainMap(terrain.elevation, terrain.cell_size, "walled", nogo=nogo)
    whole = model.edge_costs(terrain)
    for rows, cols in [
        (slice(0, 24), slice(0, 24)),
        (slice(3, 11), slice(8, 10)),
        (slice(20, 24), slice(0, 5)),
    ]:
        part = model.edge_costs(terrain, (rows, cols))
        np.testing.assert_array_equal(part.passable, whole.passable[:, rows, cols])
        np.testing.assert_array_equal(part.cost, whole.cost[:, rows, cols])
        keep = part.passable
        for name in ("energy", "distance"):
            np.testing.assert_array_equal(
                getattr(part, name)[keep], getattr(whole, name)[:, rows, cols][keep]
            )


def test_a_windows_bad_price_is_named_by_its_map_cell():
    @dataclass(frozen=True, kw_only=True)
    class Negative(PaperCost):
        name: str = "negative"

        def price(self, d_xy, dh, distance):
            energy, cost = super().price(d_xy, dh, distance)
            return energy, -cost

    with pytest.raises(CostModelError, match=r"out of cell \(5, 7\)"):
        Negative().edge_costs(RANDOM_MAPS[0], (slice(5, 9), slice(7, 12)))


def test_an_inconsistent_lower_bound_is_caught_by_the_astar_check():
    assert len(astar_misses(OverconfidentCost())) > 0


def test_the_default_model_is_the_paper_preset_and_keeps_its_prices():
    assert get_cost_model() == PaperCost() == resolve_cost_model(None) == resolve_cost_model("paper")
    terrain = row_map(0.0, 10.0)
    energy, distance, cost, passable = PaperCost().move_terms(100.0, 10.0)
    assert energy == pytest.approx(9.81 * (0.1 * 100 + 10)) and distance == pytest.approx(np.hypot(100, 10))
    assert cost == pytest.approx(energy + distance) and passable
    assert path_metrics(terrain, [(0, 0), (0, 1)]).cost == pytest.approx(cost)


def test_presets_change_only_their_weights():
    distance, energy = get_cost_model("distance"), get_cost_model("energy")
    assert (distance.w_energy, distance.w_distance, energy.w_energy, energy.w_distance) == (
        0.0,
        1.0,
        1.0,
        0.0,
    )
    terrain = row_map(0.0, 10.0, 0.0)
    path = [(0, 0), (0, 1), (0, 2)]
    assert path_metrics(terrain, path, distance).cost == pytest.approx(2 * np.hypot(100, 10))
    assert path_metrics(terrain, path, energy).cost == pytest.approx(9.81 * 20)  # the descent is free


def test_passage_energy_prices_distance_plus_weighted_climb():
    model = get_cost_model("passage-energy", {"weight": "2.5"})
    assert isinstance(model, PassageEnergyCost) and model.weight == 2.5
    terrain = row_map(0.0, 10.0, 4.0)
    metrics = path_metrics(terrain, [(0, 0), (0, 1), (0, 2)], model)
    assert metrics.cost == pytest.approx(np.hypot(100, 10) + np.hypot(100, 6) + 2.5 * 10)


def test_the_slope_limit_is_a_parameter_of_every_model():
    steep = row_map(0.0, 50.0)  # 26.6 degrees
    for name in ("paper", "passage-energy"):
        assert get_cost_model(name).edge_costs(steep).passable[MOVES.index((0, 1)), 0, 0]
        strict = get_cost_model(name, {"max_slope_deg": 20})
        assert not strict.edge_costs(steep).passable[MOVES.index((0, 1)), 0, 0]
        with pytest.raises(Exception, match="steeper than 20 degrees"):
            validate_path(steep, [(0, 0), (0, 1)], (0, 0), (0, 1), strict)


@pytest.mark.parametrize(
    ("name", "params", "says"),
    [
        ("nope", {}, "unknown cost model 'nope'; available: distance, energy"),
        ("paper", {"speed": 1}, "cost model 'paper' has no parameter 'speed'; its parameters: max_slope_deg"),
        ("paper", {"mu": "fast"}, "parameter mu = 'fast' is not float"),
        ("paper", {"mu": -0.1}, "cost model 'paper': mu must be >= 0, got -0.1"),
        ("energy", {"w_energy": 0}, "w_distance and w_energy must not both be 0"),
        ("passage-energy", {"max_slope_deg": 95}, "max_slope_deg must be in (0, 90], got 95.0"),
    ],
)
def test_bad_models_are_one_line_errors(name, params, says):
    with pytest.raises(CostModelError) as caught:
        get_cost_model(name, params)
    assert says in str(caught.value) and "\n" not in str(caught.value)


def test_cost_options_are_parsed_and_checked():
    assert parse_cost_params(["mu=0.3", " mass = 3000"]) == {"mu": "0.3", "mass": " 3000"}
    for bad, says in ((["mu"], "expected NAME=VALUE"), (["mu=1", "mu=2"], "mu is given twice")):
        with pytest.raises(CostModelError, match=says):
            parse_cost_params(bad)


def test_labels_name_what_differs_from_the_preset():
    assert model_label(get_cost_model("distance")) == "distance"
    assert model_label(get_cost_model("paper", {"mu": 0.3, "mass": 3000})) == "paper mass=3000 mu=0.3"


def test_a_registered_plugin_model_is_built_by_name_and_a_clash_is_refused():
    register_cost_model("overconfident")(OverconfidentCost)
    assert get_cost_model("overconfident", {"mu": 0.2}) == OverconfidentCost(mu=0.2)
    with pytest.raises(CostModelError, match="already registered"):
        register_cost_model("overconfident")(PassageEnergyCost)
    assert "overconfident:" in describe_cost_models()


def test_the_environment_prices_moves_and_shapes_with_its_model():
    terrain = TerrainMap(np.add.outer(np.arange(20.0), np.zeros(20)) * 5.0, 100.0, name="ramp")
    env = TerrainEnv([terrain], cost_model="distance")
    env.reset(seed=0, options={"start": (10, 10), "goal": (2, 10)})
    _, reward, _, _, info = env.step(MOVES.index((-1, 0)))
    assert info["cost"] == pytest.approx(np.hypot(100, 5))  # no energy term under "distance"
    assert env.reward_scale == pytest.approx(100.0)  # one flat move under "distance"
    h = env.cost_model.lower_bound(terrain, (2, 10))
    assert reward == pytest.approx(-(info["cost"] + h[9, 10] - h[10, 10]) / 100.0)


def tiny_set(root) -> str:
    return str(one_query_set(root / "tiny", 3, 15.0, 12, Query("a", "q1", (1, 1), (10, 9))))


def test_bench_run_records_the_model_and_refuses_a_resume_under_another(tmp_path, capsys):
    base = ["--maps", tiny_set(tmp_path), "--planners", "astar,straight", "--out", str(tmp_path / "out")]
    base += ["--no-figures", "--no-progress"]
    assert main([*base, "--cost-model", "distance", "--cost", "mu=0.3"]) == 0
    meta = json.loads((tmp_path / "out" / "meta.json").read_text())
    assert meta["options"]["cost_model"] == asdict(get_cost_model("distance", {"mu": 0.3}))
    inputs = [json.loads(line) for line in (tmp_path / "out" / "inputs.jsonl").read_text().splitlines()]
    assert {row["inputs"]["cost_model"]["name"] for row in inputs} == {"distance"}
    capsys.readouterr()
    assert main([*base, "--cost-model", "distance"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cost model's mu is 0.1 now, 0.3 then" in err
    assert main([*base, "--cost-model", "energy", "--cost", "mu=0.3"]) == 2
    assert "cost model's name is energy now, distance then" in capsys.readouterr().err


def test_bench_run_describes_the_cost_models(capsys):
    assert main(["--describe-cost"]) == 0
    out = capsys.readouterr().out
    assert "passage-energy:" in out and "weight" in out and "w_energy       default 0.0" in out


def test_bench_run_refuses_an_unknown_model_in_one_line(tmp_path, capsys):
    assert main(["--maps", tiny_set(tmp_path), "--planners", "astar", "--cost-model", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unknown cost model 'nope'") and err.count("\n") == 1


@register_planner("test_paper_path")
class PaperPathPlanner(Planner):
    """Dijkstra's path under the paper's own model, whatever the run's cost model says."""

    def solve(self, problem):
        return get_planner("dijkstra").run(problem.terrain, problem.start, problem.goal, PlanOptions())


def test_the_harness_validates_a_path_under_the_runs_cost_model(tiny, tmp_path):
    strict = get_cost_model("paper", {"max_slope_deg": 4.0})  # each paper path of q1 has a steeper move
    config = BenchConfig(maps=str(tiny), planners=("test_paper_path", "dijkstra"), queries="q1",
                         out=tmp_path / "out", cost_model=strict, figures=False, progress=False)  # fmt: skip
    runs = read_csv(run_benchmark(config) / "runs.csv")
    assert len(runs) == 4
    for row in runs:
        if row["planner"] == "dijkstra":  # the strict model's own optimum is a valid path
            assert row["success"] == "True", row["error"]
        else:
            assert row["success"] == "False"
            assert row["error"].startswith(f"invalid path: map '{row['map']}': step "), row["error"]
            assert row["error"].endswith("is steeper than 4 degrees"), row["error"]
