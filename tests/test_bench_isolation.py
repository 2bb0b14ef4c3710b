"""The worker pool on its own: reuse, a worker that dies while idle, and stopping every worker."""

from __future__ import annotations

import os
import signal
import time
from typing import Any

from conftest import query_job, random_map

from bench.harness.isolation import WorkerPool, grace_s, run_isolated
from bench.harness.runner import PlannerSpec, QueryJob, build_planner
from planners.registry import register_planner
from planners.straight import StraightLinePlanner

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
