"""Lazy A* (moves priced when relaxed) against eager A* (the whole map priced first), and the oracle.

A benchmark, deselected by default (pyproject's addopts); run it with ``make benchmark`` or::

    .venv/bin/pytest tests/benchmarks/test_lazy_vs_eager.py -m benchmark --benchmark-enable

The maps: ``large-test``'s 1000 x 1000 map and a 4000 x 4000 mirror-tiling of its 2000 x 2000 one
(marked ``slow`` as well: its eager A* prices 16 million cells, about 5 GB). One long query each.
``eager`` is A* under the paper model without its kernel (:class:`TablePaper`, as a plug-in model is
priced): every move of the map priced (its set-up), then the search; it is timed set-up and query
together, as a map set up for one query. ``lazy`` is A* under the paper model. Both must close the
same cells to the same Cost; the oracle (:func:`terrain.graph.query_optimum`, a compiled Dijkstra
from the goal stopping at the start) must give that Cost too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

import planners  # noqa: F401 (importing registers the built-in planners)
from planners.base import PlanOptions
from planners.registry import get_planner
from terrain.cost import PaperCost, path_metrics
from terrain.graph import query_optimum
from terrain.maps import TerrainMap
from terrain.mapsets import load_map_set
from terrain.plumbing.errors import LopaBenchError

SIDES = [1000, pytest.param(4000, marks=pytest.mark.slow)]


@dataclass(frozen=True, kw_only=True)
class TablePaper(PaperCost):
    """The paper model without its kernel: the whole map priced before the search (the eager way)."""

    name: str = "table-paper"

    def kernel(self) -> None:
        return None


@pytest.fixture(scope="module", params=SIDES, ids=lambda side: f"{side}x{side}")
def query(request) -> tuple[TerrainMap, tuple[int, int], tuple[int, int]]:
    """A map of the side and one long query on it (corner to corner, 1/40 of the side in)."""
    try:
        map_set = load_map_set("large-test")
    except LopaBenchError as exc:
        pytest.skip(f"map set 'large-test' unavailable: {exc}")
    side = request.param
    if side == 1000:
        terrain = map_set.load("large_1000")
    else:
        z = map_set.load("large_2000")
        tile = np.block(
            [[z.elevation, z.elevation[:, ::-1]], [z.elevation[::-1, :], z.elevation[::-1, ::-1]]]
        )
        terrain = TerrainMap(tile[:side, :side].copy(), z.cell_size, name=f"tiled_{side}")
    margin = side // 40
    return terrain, (margin, margin), (side - margin, side - 2 * margin)


@pytest.mark.benchmark
@pytest.mark.parametrize("way", ["lazy", "eager"])
def test_astar(benchmark, query, way):
    terrain, start, goal = query
    model = PaperCost() if way == "lazy" else TablePaper()
    planner, options = get_planner("astar"), PlanOptions(time_limit=600.0, cost_model=model)
    small = TerrainMap(terrain.elevation[:50, :50].copy(), terrain.cell_size)
    planner.run(small, (0, 0), (49, 49), options)  # warm-up: numba's first call
    benchmark.group = f"astar {terrain.rows}x{terrain.cols}"
    result = benchmark.pedantic(planner.run, args=(terrain, start, goal, options), rounds=1, iterations=1)
    cost = path_metrics(terrain, result.path).cost
    benchmark.extra_info.update({"way": way, "cost": cost, "expanded": result.expanded})
    benchmark.extra_info["setup_s"], benchmark.extra_info["time_s"] = result.setup_s, result.time_s
    assert cost == pytest.approx(query_optimum(terrain, start, goal), rel=1e-9)


@pytest.mark.benchmark
def test_oracle(benchmark, query):
    terrain, start, goal = query
    query_optimum(TerrainMap(terrain.elevation[:50, :50].copy(), terrain.cell_size), (0, 0), (49, 49))
    benchmark.group = f"oracle {terrain.rows}x{terrain.cols}"
    optimum = benchmark.pedantic(query_optimum, args=(terrain, start, goal), rounds=1, iterations=1)
    astar = get_planner("astar").run(terrain, start, goal, PlanOptions(time_limit=600.0))
    benchmark.extra_info["optimum"] = optimum
    assert optimum == pytest.approx(path_metrics(terrain, astar.path).cost, rel=1e-9)
