"""Planner timings on the shipped test set's four case queries (pytest-benchmark).

Deselected by default (pyproject's addopts); run with::

    .venv/bin/pytest tests/benchmarks -m benchmark --benchmark-enable --benchmark-json results/benchmarks.json

Each benchmark also checks that the planner's path is valid, so a fast wrong planner cannot
post a time. A planner that is not registered (yet) is skipped, not failed.
"""

from __future__ import annotations

import contextlib

import pytest

from bench.runner import import_plugins, row_seed
from planners.base import PlannerError, PlanOptions
from planners.registry import get_planner
from terrain.cost import validate_path
from terrain.errors import LopaBenchError

CLASSICAL = ("dijkstra", "astar", "wastar", "h3dm", "rrt", "rrtstar")
CASES = ("case1", "case2", "case3", "case4")
PLANNER_MODULES = tuple(f"planners.{name}" for name in ("dijkstra", "astar", "h3dm", "rrt", "rrtstar"))


@pytest.fixture(scope="module")
def test_set():
    from terrain.mapsets import load_map_set

    try:
        return load_map_set("test")
    except LopaBenchError as exc:
        pytest.skip(f"shipped test set unavailable: {exc}")


def _planner(name: str):
    for module in PLANNER_MODULES:
        with contextlib.suppress(LopaBenchError):  # a missing built-in module: its planner is skipped below
            import_plugins((module,))
    try:
        return get_planner(name)
    except PlannerError as exc:
        pytest.skip(f"planner {name!r} not available: {exc}")


@pytest.mark.benchmark
@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("name", CLASSICAL)
def test_planner_speed(benchmark, test_set, name, case):
    planner = _planner(name)
    (query,) = test_set.queries_for(case)[:1] or pytest.skip(f"no {case} in the test set")
    terrain = test_set.load(query.map)
    options = PlanOptions(seed=row_seed(0, query.map, query.query, name), time_limit=60.0)
    benchmark.group = case
    benchmark.extra_info.update({"planner": name, "map": query.map, "query": case})
    result = benchmark.pedantic(
        planner.run, args=(terrain, query.start, query.goal, options), rounds=3, iterations=1, warmup_rounds=0
    )
    assert result.path is not None, result.error
    validate_path(terrain, result.path, query.start, query.goal)
    benchmark.extra_info["expanded"] = result.expanded
