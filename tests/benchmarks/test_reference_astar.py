"""Bench's ``astar`` against a 60-line reference A* that prices lazily (:mod:`reference_astar`).

Issue 36's done-means: A*'s ``time_s + setup_s`` within 2x of a 60-line numba A* that prices moves
only when it relaxes them, measured in the same run. ``test_reference_finds_astars_cost`` (not
timed, in the default run) checks that the two find the same Cost on small maps. The benchmark
(deselected by default, and ``slow``; run it with
``.venv/bin/python -m pytest tests/benchmarks/test_reference_astar.py -m benchmark --benchmark-enable``)
times both in one process on the same three long queries of a 4000 x 4000 map: the scaling study's
``large_4000`` (``runs/scaling_maps/large_4000/``) when it has been generated, else a mirror-tiling
of ``large-test``'s ``large_2000``. ``extra_info`` has each one's Cost, closed cells and, for
``astar``, ``time_s`` and ``setup_s``, and the process's peak resident memory so far.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from reference_astar import reference_astar

import planners  # noqa: F401 (importing registers the built-in planners)
from bench.harness.memory import peak_rss_mb
from planners.base import PlanOptions
from planners.registry import get_planner
from terrain.cost import PaperCost, path_metrics
from terrain.generator import generate_map
from terrain.graph import query_optimum
from terrain.maps import TerrainMap
from terrain.mapsets import load_map_set
from terrain.plumbing.errors import LopaBenchError

SCALING_4000 = Path(__file__).resolve().parents[2] / "runs" / "scaling_maps" / "large_4000"


def bench_astar(terrain: TerrainMap, start, goal):
    return get_planner("astar").run(
        terrain, start, goal, PlanOptions(time_limit=600.0, cost_model=PaperCost())
    )


def reference(terrain: TerrainMap, start, goal) -> tuple[float, int]:
    return reference_astar(terrain.elevation, terrain.cell_size, *start, *goal)


def small_maps() -> list[TerrainMap]:
    """A paper-style map, and rough ground whose steepest moves pass the slope limit."""
    rough = np.random.default_rng(4).uniform(0.0, 120.0, size=(40, 40))
    return [generate_map(3, name="paper3"), TerrainMap(rough, 100.0, name="rough")]


@pytest.mark.parametrize("terrain", small_maps(), ids=lambda t: t.name)
def test_reference_finds_astars_cost(terrain):
    rows, cols = terrain.shape
    for start, goal in (((0, 0), (rows - 1, cols - 1)), ((rows - 1, 2), (3, cols - 5)), ((5, 30), (30, 6))):
        cost, _ = reference(terrain, start, goal)
        result = bench_astar(terrain, start, goal)
        assert cost == pytest.approx(path_metrics(terrain, result.path).cost, rel=1e-12)
        assert cost == pytest.approx(query_optimum(terrain, start, goal), rel=1e-12)
    if terrain.name == "rough":  # the slope limit binds there, so both must skip the same moves
        assert (np.abs(np.diff(terrain.elevation, axis=0)) > 100.0 * np.tan(np.radians(30.0))).any()


def four_thousand() -> tuple[TerrainMap, list[tuple[tuple[int, int], tuple[int, int]]]]:
    """The 4000 x 4000 map and three long queries on it (module docstring)."""
    if (SCALING_4000 / "manifest.csv").is_file():
        map_set = load_map_set(SCALING_4000)
        terrain = map_set.load("large_4000")
        return terrain, [(q.start, q.goal) for q in map_set.queries[:3]]
    try:
        z = load_map_set("large-test").load("large_2000")
    except LopaBenchError as exc:
        pytest.skip(f"map set 'large-test' unavailable: {exc}")
    e = z.elevation
    terrain = TerrainMap(
        np.block([[e, e[:, ::-1]], [e[::-1, :], e[::-1, ::-1]]]), z.cell_size, name="tiled_4000"
    )
    m = 4000 // 40
    return terrain, [
        ((m, m), (4000 - m, 4000 - 2 * m)),
        ((4000 - m, m), (m, 4000 - m)),
        ((m, 2000), (4000 - m, 2100)),
    ]


@pytest.fixture(scope="module")
def queries_4000():
    terrain, queries = four_thousand()
    small = TerrainMap(terrain.elevation[:50, :50].copy(), terrain.cell_size)
    bench_astar(small, (0, 0), (49, 49))  # warm-up: numba's first calls, for both
    reference(small, (0, 0), (49, 49))
    return terrain, queries


@pytest.mark.slow
@pytest.mark.benchmark
@pytest.mark.parametrize("index", [0, 1, 2])
@pytest.mark.parametrize("way", ["astar", "reference"])
def test_astar_against_the_reference_at_4000(benchmark, queries_4000, way, index):
    terrain, queries = queries_4000
    start, goal = queries[index]
    benchmark.group = f"4000x4000 query {index}"
    if way == "astar":
        result = benchmark.pedantic(bench_astar, args=(terrain, start, goal), rounds=1, iterations=1)
        cost, expanded = path_metrics(terrain, result.path).cost, result.expanded
        benchmark.extra_info.update({"time_s": result.time_s, "setup_s": result.setup_s})
    else:
        cost, expanded = benchmark.pedantic(reference, args=(terrain, start, goal), rounds=1, iterations=1)
    benchmark.extra_info.update(
        {"way": way, "cost": cost, "expanded": expanded, "peak_rss_mb": peak_rss_mb()}
    )
    assert cost == pytest.approx(query_optimum(terrain, start, goal), rel=1e-9)
