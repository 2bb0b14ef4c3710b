"""The worker pool on its own: reuse, a worker that dies while idle, and stopping every worker."""

from __future__ import annotations

import os
import signal

import numpy as np

from bench.harness.isolation import WorkerPool, grace_s
from bench.harness.runner import PlannerSpec, QueryJob
from terrain.cost import PaperCost
from terrain.maps import TerrainMap


def job(query: str) -> QueryJob:
    terrain = TerrainMap(np.random.default_rng(1).uniform(0.0, 10.0, size=(12, 12)), 100.0, name="m")
    return QueryJob(
        set_name="s", terrain=terrain, map_name="m", query=query, start=(0, 0), goal=(11, 11),
        tasks=(("astar", 0), ("dijkstra", 0)), planners=(PlannerSpec("astar"), PlannerSpec("dijkstra")),
        seed=0, time_limit=30.0, cost_model=PaperCost(),
    )  # fmt: skip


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
