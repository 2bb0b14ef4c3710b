"""The compiled per-move kernels (terrain.kernels) give the vectorised pricing's numbers to the last bit.

Equal bits are what keep lazy search's paths and closed cells those of whole-map pricing, so every
comparison here is exact (``np.array_equal``), on random moves, on moves at the slope limit's edge
(one ulp either side of it) and on whole maps with no-go cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import pytest

from terrain.cost import PaperCost, cost_lower_bound
from terrain.cost_models import available_cost_models, get_cost_model
from terrain.kernels import lower_bound_map, map_pricing, move_terms, step_cost
from terrain.maps import TerrainMap
from terrain.moves import MOVE_LENGTH_CELLS

PAPER_VARIANTS = [
    {},
    {"mu": "0.3"},
    {"mass": "2500", "g": "3.71", "w_energy": "0.25"},
    {"w_distance": "0", "max_slope_deg": "12.5"},
    {"mu": "0", "w_energy": "7", "w_distance": "0.5", "max_slope_deg": "45"},
]
MAP_FREE = ("paper", "distance", "energy", "passage-energy", "passage-v1-energy")
BUILT_IN = (*MAP_FREE, "passage-v1-slope-uphill", "passage-v1-elevation")
"""Every preset; the last two read the map (``tests/test_passage_v1_models.py`` checks their kernels)."""
MODELS = [(name, {}) for name in MAP_FREE] + [("paper", p) for p in PAPER_VARIANTS[1:]]


@numba.njit
def _kernel_terms(kind, coef, d_xy, dh):
    out = np.empty((4, d_xy.size))
    for i in range(d_xy.size):
        e, s, c, ok = move_terms(kind, coef, d_xy[i], dh[i], 0.0)
        out[0, i], out[1, i], out[2, i], out[3, i] = e, s, c, ok
    return out


@numba.njit
def _kernel_table(pricing, rows, cols):
    out = np.empty((8, rows, cols))
    for a in range(8):
        for r in range(rows):
            for c in range(cols):
                out[a, r, c] = step_cost(pricing, a, r, c)
    return out


def random_moves(model, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random straight and diagonal moves of several cell sizes, a tenth at the slope limit's edge."""
    rng = np.random.default_rng(seed)
    d_xy = rng.choice([1.0, 30.0, 100.0, 7.5], n) * rng.choice(MOVE_LENGTH_CELLS, n)
    dh = rng.normal(0.0, 40.0, n) * rng.choice([0.01, 0.3, 1.0, 3.0], n)
    edge = np.flatnonzero(rng.random(n) < 0.1)
    limit = np.tan(model.max_slope_rad) * d_xy[edge] * rng.choice([-1.0, 1.0], len(edge))
    dh[edge] = limit
    dh[edge[::3]] = np.nextafter(limit[::3], np.inf)
    dh[edge[1::3]] = np.nextafter(limit[1::3], -np.inf)
    dh[:5] = 0.0
    return d_xy, dh


@pytest.mark.parametrize(("name", "params"), MODELS)
def test_every_builtin_model_has_a_kernel_equal_to_its_vectorised_pricing(name, params):
    model = get_cost_model(name, params)
    kernel = model.kernel()
    assert kernel is not None
    d_xy, dh = random_moves(model, 20_000, seed=len(name) + len(params))
    energy, distance, cost, passable = model.move_terms(d_xy, dh)
    got = _kernel_terms(kernel.kind, np.array(kernel.coef), d_xy, dh)
    assert np.array_equal(got[0], energy)
    assert np.array_equal(got[1], distance)
    assert np.array_equal(got[2], cost)
    assert np.array_equal(got[3].astype(bool), passable)
    assert 0 < passable.sum() < len(passable)  # both sides of the limit were tried


@pytest.mark.parametrize(("name", "params"), MODELS)
def test_kernel_lower_bound_and_map_pricing_equal_the_whole_map_arrays(name, params):
    model = get_cost_model(name, params)
    rng = np.random.default_rng(7)
    z = np.cumsum(rng.normal(0.0, 25.0, (23, 31)), axis=1)
    nogo = rng.random(z.shape) < 0.1
    terrain = TerrainMap(z, 40.0, nogo=nogo)
    for goal in [(0, 0), (11, 17), (22, 30)]:
        assert np.array_equal(lower_bound_map(terrain, goal, model), model.lower_bound(terrain, goal))
    pricing = map_pricing(terrain, model)
    assert pricing.lazy
    assert np.array_equal(_kernel_table(pricing.args, *z.shape), model.edge_costs(terrain).cost)


@dataclass(frozen=True, kw_only=True)
class Halved(PaperCost):
    """A plug-in without a kernel: the paper model's bound halved (still consistent)."""

    name: str = "halved"

    def lower_bound(self, terrain, goal):
        return 0.5 * super().lower_bound(terrain, goal)


@pytest.mark.parametrize("name", BUILT_IN)
def test_the_kernels_whole_map_bound_is_the_models(name):
    """Every preset's (the map-reading ones with the whole map's constants) and a plug-in's (no
    kernel: its vectorised bound)."""
    z = np.cumsum(np.random.default_rng(3).normal(0.0, 25.0, (17, 26)), axis=0)
    terrain = TerrainMap(z, 30.0)
    model = get_cost_model(name)
    plug_in = Halved()
    assert model.map_kernel(terrain) is not None and plug_in.map_kernel(terrain) is None
    for goal in [(0, 25), (9, 4)]:
        assert np.array_equal(lower_bound_map(terrain, goal, model), cost_lower_bound(terrain, goal, model))
        assert np.array_equal(
            lower_bound_map(terrain, goal, plug_in), cost_lower_bound(terrain, goal, plug_in)
        )


def test_a_plugin_model_without_a_kernel_is_priced_from_the_whole_map_table():
    @dataclass(frozen=True, kw_only=True)
    class Doubled(PaperCost):
        name: str = "doubled"

        def price(self, d_xy, dh, distance):
            energy, cost = super().price(d_xy, dh, distance)
            return energy, 2.0 * cost

    model = Doubled()
    assert model.kernel() is None  # it derives from the paper model but prices otherwise
    terrain = TerrainMap(np.random.default_rng(1).normal(0, 20, (9, 8)), 30.0)
    pricing = map_pricing(terrain, model)
    assert not pricing.lazy
    want = model.edge_costs(terrain).cost
    assert np.array_equal(_kernel_table(pricing.args, 9, 8), want)
    assert np.array_equal(
        want[np.isfinite(want)], 2.0 * PaperCost().edge_costs(terrain).cost[np.isfinite(want)]
    )


def test_describe_cost_says_which_models_have_a_kernel():
    from terrain.cost_models import describe_cost_models

    lines = describe_cost_models().splitlines()
    for name in available_cost_models():  # the built-ins, and any plug-in a test registered
        said = lines[lines.index(next(line for line in lines if line.startswith(f"{name}: "))) + 1]
        has = get_cost_model(name).kernel() is not None
        assert said.strip().startswith(f"compiled kernel: {'yes' if has else 'no'}")
        assert has or name not in BUILT_IN
    text = "\n".join(lines)
    assert "passage-v1-energy" in text and "weight=1125.3" in text
    assert get_cost_model("passage-v1-energy").weight == 1125.3
    assert math.isclose(get_cost_model("passage-v1-energy").max_slope_deg, 30.0)


def test_the_map_relief_that_checks_kernel_prices_is_computed_once_per_map(monkeypatch):
    terrain = TerrainMap(np.random.default_rng(2).uniform(0.0, 50.0, size=(20, 20)), 100.0)
    calls = []
    real_ptp = np.ptp
    monkeypatch.setattr(np, "ptp", lambda a, *args, **kw: calls.append(1) or real_ptp(a, *args, **kw))
    for _ in range(3):
        map_pricing(terrain, PaperCost())
    assert len(calls) == 1 and terrain.relief == float(real_ptp(terrain.elevation))
