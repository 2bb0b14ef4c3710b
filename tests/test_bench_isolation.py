"""The worker pool on its own: reuse, a worker that dies while idle, and stopping every worker."""

from __future__ import annotations

import os
import signal
import time
from typing import Any

import numpy as np
import pytest
from conftest import query_job, random_map

from bench.harness.isolation import WorkerPool, grace_s, run_isolated
from bench.harness.runner import PlannerSpec, QueryJob, build_planner
from planners.registry import register_planner
from planners.straight import StraightLinePlanner
from terrain.maps import TerrainMap

BUILD_S = 1.5
"""How long the slow planner takes to build: longer than a 0.3 s row's limit and its grace."""


@register_planner("test_slow_build")
class SlowBuildPlanner(StraightLinePlanner):
    """The straight line, but building it takes :data:`BUILD_S` (as loading weights can)."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        time.sleep(BUILD_S)


def job(query: str, planners: tuple[str, ...] = ("astar", "dijkstra"), time_limit: float = 30.0) -> QueryJob:
    return query_job(random_map(1, 10.0, 12), query, (0, 0), (11, 11), planners, time_limit)


def test_workers_are_reused_and_a_dead_idle_worker_is_replaced():
    with WorkerPool(1) as pool:
        first = list(pool.run([job("q1"), job("q2")]))
        (worker,) = pool._workers
        pid = worker.process.pid
        assert [r.row.query for r in first] == ["q1", "q1", "q2", "q2"]  # one worker, in order
        assert all(r.row.success for r in first)
        os.kill(pid, signal.SIGKILL)  # dies while idle
        worker.process.join()
        again = list(pool.run([job("q3")]))
        assert [r.row.success for r in again] == [True, True]
        assert pool._workers[0].process.pid != pid
    assert pool._workers == []


def test_the_grace_grows_with_the_limit_and_is_bounded():
    assert grace_s(0.5) < grace_s(5.0) <= grace_s(60.0) == 2.0


def test_a_dask_task_builds_its_planners_before_the_first_rows_time_limit_starts():
    (result,) = run_isolated(job("q1", ("test_slow_build",), time_limit=0.3))
    assert result.row.success, result.row.error  # built in this process, inherited by the worker
    started = time.perf_counter()
    build_planner(PlannerSpec("test_slow_build"))
    assert time.perf_counter() - started < BUILD_S / 2  # and kept for the task's later jobs


def test_a_changed_weights_variable_builds_the_planner_again(monkeypatch):
    monkeypatch.setenv("TEST_SLOW_BUILD_WEIGHTS", "a")
    first = build_planner(PlannerSpec("test_slow_build"))
    assert build_planner(PlannerSpec("test_slow_build")) is first
    monkeypatch.setenv("TEST_SLOW_BUILD_WEIGHTS", "b")
    assert build_planner(PlannerSpec("test_slow_build")) is not first


def test_a_worker_gets_a_map_once_and_its_later_jobs_on_it_come_without():
    from bench.harness.isolation import map_key, received, transported

    rng = np.random.default_rng(3)
    first = TerrainMap(rng.uniform(0.0, 5.0, size=(12, 12)), 100.0, name="m")
    other = TerrainMap(rng.uniform(0.0, 5.0, size=(12, 12)), 100.0, name="n")
    jobs = [query_job(first, f"q{i}", (0, i), (11, 11 - i), ("astar",)) for i in range(3)]
    jobs.append(query_job(other, "q0", (0, 0), (11, 11), ("astar",)))
    light = transported(jobs[1], map_key(jobs[0]))
    assert light.terrain is None and transported(jobs[3], map_key(jobs[0])).terrain is not None
    whole, held = received(jobs[0], None)
    again, still = received(light, held)
    assert whole is jobs[0] and again.terrain is first and still == held
    with pytest.raises(RuntimeError, match="came without its map"):
        received(transported(jobs[3], map_key(jobs[3])), held)
    with WorkerPool(1) as pool:  # the same rows whether a job carried its map or not
        pooled = sorted((r.row.map, r.row.query, r.row.cost) for r in pool.run(jobs))
    alone = []
    for job in jobs:
        with WorkerPool(1) as pool:
            alone += [(r.row.map, r.row.query, r.row.cost) for r in pool.run([job])]
    assert pooled == sorted(alone) and all(cost is not None for *_, cost in pooled)
