"""The worker's peak memory in every row, its core, and rows written before the memory column
(docs/contract.md section 5.1 and its timing protocol)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from conftest import query_job, read_csv

import planners  # noqa: F401 (registers the built-in planners)
from bench.harness.isolation import WorkerPool
from bench.harness.memory import allowed_cores, peak_rss_mb, pin_to_core, pinning_in_force
from bench.harness.records import RUN_COLUMNS, RunStore, columns_without
from bench.run import BenchConfig, run_benchmark
from planners.base import Planner
from planners.registry import get_planner, register_planner
from terrain.maps import TerrainMap
from terrain.plumbing.files import csv_text

BIG_MB = 300


@register_planner("test_big_memory")
class BigMemoryPlanner(Planner):
    """Dijkstra's path, after touching ``BIG_MB`` MB (its worker's peak must show them)."""

    def solve(self, problem):
        np.ones(BIG_MB * 2**20 // 8).sum()
        return get_planner("dijkstra").solve(problem)


@register_planner("test_affinity")
class AffinityPlanner(Planner):
    """Fails with the cores its process may run on as its error."""

    def solve(self, problem):
        from planners.base import PlanResult

        return PlanResult(path=None, error=f"cores {sorted(os.sched_getaffinity(0))}")


def test_peak_rss_grows_with_what_the_process_touches():
    """A peak never falls, and a process inherits its parent's (a long-lived test worker may have
    peaked high already), so the block touched is larger than the peak so far: resident beside what
    the process holds now, it must raise the peak by at least its size beyond that peak."""
    before = peak_rss_mb()
    block = np.ones(int((before + 100) * 2**20) // 8)
    assert block.sum() > 0 and peak_rss_mb() - before >= 95
    del block


def flat_map() -> TerrainMap:
    return TerrainMap(np.random.default_rng(1).uniform(0.0, 5.0, size=(12, 12)), 100.0, name="m")


def test_every_worker_row_has_its_peak_and_a_planner_that_allocates_raises_it():
    job = query_job(flat_map(), "q", (0, 0), (11, 11), ("astar", "test_big_memory", "astar"))
    job = job.__class__(**{**job.__dict__, "tasks": (("astar", 0), ("test_big_memory", 0), ("astar", 1))})
    with WorkerPool(1) as pool:
        rows = {(r.row.planner, r.row.repeat): r.row for r in pool.run([job])}
    small, big, after = rows["astar", 0], rows["test_big_memory", 0], rows["astar", 1]
    assert all(row.success for row in rows.values())
    assert small.peak_rss_mb > 10 and big.peak_rss_mb - small.peak_rss_mb >= BIG_MB * 0.9
    assert after.peak_rss_mb >= big.peak_rss_mb  # the worker's peak up to and including the row


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="no sched_setaffinity here")
def test_pool_workers_are_pinned_to_one_core_each():
    cores = allowed_cores()
    job = query_job(flat_map(), "q", (0, 0), (11, 11), ("test_affinity",))
    with WorkerPool(1) as pool:
        (pinned,) = list(pool.run([job]))
    assert pinned.row.error == f"cores [{cores[0]}]"
    with WorkerPool(1, pin=False) as pool:  # a dask task's pool
        (free,) = list(pool.run([job]))
    assert free.row.error == f"cores {cores}"


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="no sched_setaffinity here")
def test_a_pool_of_more_workers_than_cores_pins_none():
    """Pinned, two of its workers would share a core and each time the other's load."""
    cores = allowed_cores()
    jobs = [query_job(flat_map(), f"q{i}", (0, 0), (11, 11), ("test_affinity",)) for i in range(2)]
    with WorkerPool(len(cores) + 1) as pool:
        rows = list(pool.run(jobs))
    assert [r.row.error for r in rows] == [f"cores {cores}"] * 2
    assert not pinning_in_force(len(cores) + 1) and pinning_in_force(len(cores))


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="no sched_setaffinity here")
def test_pin_to_core_takes_the_index_modulo_the_cores():
    pid = os.fork()
    if pid == 0:  # the child pins itself; the test process stays as it is
        code = 0 if pin_to_core(5, [0]) == 0 and os.sched_getaffinity(0) == {0} else 1
        os._exit(code)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0


def test_bench_run_records_the_memory_and_the_pinning(tiny, tmp_path):
    out = tmp_path / "out"
    run_benchmark(BenchConfig(maps=str(tiny), planners=("astar",), out=out, figures=False, progress=False))
    rows = read_csv(out / "runs.csv")
    assert tuple(rows[0]) == RUN_COLUMNS and all(float(r["peak_rss_mb"]) > 10 for r in rows)
    timing = json.loads((out / "meta.json").read_text())["timing"]
    assert "sched_setaffinity" in timing["core_pinning"] and timing["allowed_cores"] == allowed_cores()
    assert "ru_maxrss" in timing["peak_rss_mb"]
    assert timing["pinned"] is pinning_in_force(1)  # one worker: pinned wherever the platform can


def test_rows_written_before_the_memory_column_resume_and_load(tiny, tmp_path):
    out = tmp_path / "out"
    config = BenchConfig(maps=str(tiny), planners=("astar",), out=out, figures=False, progress=False)
    run_benchmark(config)
    store = RunStore(out)
    for row in store.rows.values():  # as a harness before the column wrote them
        row.peak_rss_mb = None
    store.rewrite()
    runs = (out / "runs.csv").read_text().splitlines()
    old = [line.rsplit(",", 2)[0] + "," + line.rsplit(",", 1)[1] for line in runs]  # drop the empty cell
    (out / "runs.csv").write_text(csv_text(columns_without("peak_rss_mb"), []) + "\n".join(old[1:]) + "\n")
    assert "peak_rss_mb" not in (out / "runs.csv").read_text()
    resumed = RunStore(out, read_only=True)  # checksums hold without the column
    assert len(resumed) == 4 and all(row.peak_rss_mb is None for row in resumed.rows.values())
    run_benchmark(config)  # the resume keeps the old rows and writes the new header
    assert json.loads((out / "meta.json").read_text())["rows_resumed"] == 4
    rows = read_csv(out / "runs.csv")
    assert tuple(rows[0]) == RUN_COLUMNS and all(r["peak_rss_mb"] == "" for r in rows)
