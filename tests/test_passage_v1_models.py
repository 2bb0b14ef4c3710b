"""PASSAGE v1.0's relief-normalised objectives (``passage-v1-slope-uphill``, ``passage-v1-elevation``):
their formulas, their compiled kernel equal to the vectorised pricing to the last bit, the exact
optimum equal to scipy's Dijkstra, A* through the bench finding it, and a flat map refused."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from conftest import read_csv
from test_kernels import _kernel_table, random_moves
from test_oracle import scipy_cost_to_go

from bench.run import BenchConfig, run_benchmark
from terrain.cost import CostModelError, octile_and_climb, path_metrics
from terrain.cost_models import get_cost_model
from terrain.graph import query_optimum
from terrain.kernels import lower_bound_map, map_pricing, move_terms
from terrain.maps import TerrainMap
from terrain.mapsets import load_map_set

RELIEF_MODELS = [
    ("passage-v1-slope-uphill", {}),
    ("passage-v1-elevation", {}),
    ("passage-v1-slope-uphill", {"weight": "3", "max_slope_deg": "12.5"}),
    ("passage-v1-elevation", {"weight": "0.5", "max_slope_deg": "45"}),
]


@numba.njit
def _kernel_terms(kind, coef, d_xy, dh, z_to):
    out = np.empty((4, d_xy.size))
    for i in range(d_xy.size):
        e, s, c, ok = move_terms(kind, coef, d_xy[i], dh[i], z_to[i])
        out[0, i], out[1, i], out[2, i], out[3, i] = e, s, c, ok
    return out


def rough_map(seed: int = 7, nogo: bool = True) -> TerrainMap:
    rng = np.random.default_rng(seed)
    z = np.cumsum(rng.normal(0.0, 25.0, (23, 31)), axis=1)
    return TerrainMap(z, 40.0, nogo=rng.random(z.shape) < 0.1 if nogo else None, name="rough")


def test_the_presets_carry_passages_weights_and_formulas():
    slope, elevation = get_cost_model("passage-v1-slope-uphill"), get_cost_model("passage-v1-elevation")
    assert (slope.weight, elevation.weight) == (8886.2, 62.4)
    terrain = TerrainMap(np.array([[10.0, 30.0, 110.0]] * 2), 100.0)  # h_min 10, h_max 110
    d = math.hypot(100.0, 20.0)
    _, distance, cost, _ = slope.move_terms(100.0, 20.0, terrain=terrain, z_to=30.0)
    assert distance == d and cost == pytest.approx(d * (1 + 8886.2 * 20.0 / 100.0), rel=1e-15)
    _, _, down, _ = slope.move_terms(100.0, -20.0, terrain=terrain, z_to=10.0)
    assert down == d  # no climb, no surcharge
    energy, _, cost, _ = elevation.move_terms(100.0, 20.0, terrain=terrain, z_to=30.0)
    assert cost == pytest.approx(d * (1 + 62.4 * 20.0 / 100.0), rel=1e-15) and energy == cost - d
    metrics = path_metrics(terrain, [(0, 0), (0, 1)], elevation)
    assert (metrics.distance_m, metrics.cost) == (distance, cost)


@pytest.mark.parametrize(("name", "params"), RELIEF_MODELS)
def test_the_kernel_equals_the_vectorised_pricing_on_random_moves(name, params):
    model = get_cost_model(name, params)
    terrain = rough_map()
    kernel = model.map_kernel(terrain)
    assert kernel is not None and model.kernel() is not None
    d_xy, dh = random_moves(model, 20_000, seed=len(name) + len(params))
    z_to = np.random.default_rng(3).uniform(terrain.lowest, terrain.lowest + terrain.relief, d_xy.size)
    z_to[:3] = terrain.lowest, terrain.lowest + terrain.relief, terrain.elevation.max()
    energy, distance, cost, passable = model.move_terms(d_xy, dh, terrain=terrain, z_to=z_to)
    got = _kernel_terms(kernel.kind, np.array(kernel.coef), d_xy, dh, z_to)
    assert np.array_equal(got[0], energy)
    assert np.array_equal(got[1], distance)
    assert np.array_equal(got[2], cost)
    assert np.array_equal(got[3].astype(bool), passable)
    assert 0 < passable.sum() < len(passable)  # both sides of the slope limit were tried


@pytest.mark.parametrize(("name", "params"), RELIEF_MODELS)
def test_kernel_bound_and_map_pricing_equal_the_whole_map_arrays(name, params):
    model = get_cost_model(name, params)
    terrain = rough_map()
    assert model.map_kernel(terrain) is not None  # the bound below is the kernel's
    for goal in [(0, 0), (11, 17), (22, 30)]:
        want = model.lower_bound(terrain, goal)
        assert np.array_equal(lower_bound_map(terrain, goal, model), want)
        distance_bound = get_cost_model("distance").lower_bound(terrain, goal)
        climbs = terrain.elevation[goal] > terrain.elevation
        if name == "passage-v1-slope-uphill":  # a net climb is priced too
            assert np.all(want[climbs] > distance_bound[climbs]) and climbs.any()
        else:
            assert np.array_equal(want, np.hypot(*octile_and_climb(terrain, goal)))
    pricing = map_pricing(terrain, model)
    assert pricing.lazy
    edges = model.edge_costs(terrain)
    assert np.array_equal(_kernel_table(pricing.args, *terrain.shape), edges.cost)
    assert np.all(edges.cost[edges.passable] >= edges.distance[edges.passable])  # why the bound holds


@pytest.mark.parametrize("name", ["passage-v1-slope-uphill", "passage-v1-elevation"])
@pytest.mark.parametrize("set_name", ["test", "rugged-test"])
def test_the_query_optimum_is_scipys_to_the_last_bit(set_name, name):
    map_set = load_map_set(set_name)
    model = get_cost_model(name)
    checked = 0
    for map_name in map_set.map_names()[:2]:
        terrain = map_set.load(map_name)
        for q in [q for q in map_set.queries if q.map == map_name]:
            want = scipy_cost_to_go(terrain, q.goal, model)[q.start]
            assert query_optimum(terrain, q.start, q.goal, model) == (want if np.isfinite(want) else None)
            checked += bool(np.isfinite(want))
    assert checked > 0


@pytest.mark.parametrize("name", ["passage-v1-slope-uphill", "passage-v1-elevation"])
def test_astar_through_the_bench_finds_the_optimum(tiny, tmp_path, name):
    config = BenchConfig(maps=str(tiny), planners=("astar", "dijkstra"), out=tmp_path / "out",
                         cost_model=get_cost_model(name), figures=False, progress=False)  # fmt: skip
    runs = read_csv(run_benchmark(config) / "runs.csv")
    assert runs and all(row["success"] == "True" for row in runs), runs
    for row in runs:
        assert float(row["cost"]) == pytest.approx(float(row["optimum"]), rel=1e-12)
        assert float(row["cost"]) > float(row["distance_m"])  # the relief term was priced


@pytest.mark.parametrize("name", ["passage-v1-slope-uphill", "passage-v1-elevation"])
def test_a_flat_map_is_a_one_line_error_naming_the_model(name):
    flat = TerrainMap(np.full((6, 7), 12.0), 10.0, name="flat")
    model = get_cost_model(name)
    for price in (
        lambda: model.edge_costs(flat),
        lambda: map_pricing(flat, model),
        lambda: query_optimum(flat, (0, 0), (5, 6), model),
        lambda: path_metrics(flat, [(0, 0), (0, 1)], model),
        lambda: model.lower_bound(flat, (5, 6)),
    ):
        with pytest.raises(CostModelError) as err:
            price()
        message = str(err.value)
        assert "\n" not in message and name in message and "map 'flat' is flat" in message
