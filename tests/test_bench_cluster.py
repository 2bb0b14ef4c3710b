"""``--scheduler`` on real dask clusters (the ``cluster`` extra, installed by ``make test``): a default
``LocalCluster`` and ``dask scheduler`` + ``dask worker`` processes, each started inside its test."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import tiny_set
from test_bench_inputs import REPO, rows

from bench.run import BenchConfig, run_benchmark

distributed = pytest.importorskip("distributed")

PLANNERS = ("dijkstra", "astar")
HUNG_PLUGIN = (
    "import time\nfrom planners.base import Planner\nfrom planners.registry import register_planner\n"
    "@register_planner('test_hangs')\nclass Hangs(Planner):\n"
    "    def solve(self, problem):\n        time.sleep(3600)\n"
)


@pytest.fixture
def tiny(tmp_path, monkeypatch) -> Path:
    """The tiny set, and the plug-in ``hung`` importable here and in every worker started from here."""
    (tmp_path / "hung.py").write_text(HUNG_PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    return tiny_set(tmp_path / "sets")


def config(tiny: Path, out: Path, planners: tuple[str, ...], scheduler: str | None = None) -> BenchConfig:
    return BenchConfig(maps=str(tiny), planners=planners, out=out, time_limit=1.0, workers=2,
                       scheduler=scheduler, plugins=("hung",), figures=False, progress=False)  # fmt: skip


def paths_of(out: Path, planners: tuple[str, ...]) -> list[str]:
    """``paths.jsonl``'s lines of ``planners``, as bytes on disk."""
    lines = (out / "paths.jsonl").read_text().splitlines()
    return [line for line in lines if any(f'"planner":"{p}"' in line for p in planners)]


def check_cluster_run(tiny: Path, tmp_path: Path, scheduler: str) -> None:
    serial = run_benchmark(config(tiny, tmp_path / "serial", PLANNERS))
    clustered = run_benchmark(config(tiny, tmp_path / "cluster", (*PLANNERS, "test_hangs"), scheduler))
    assert paths_of(clustered, PLANNERS) == paths_of(serial, PLANNERS)
    hung = [row for row in rows(clustered) if row["planner"] == "test_hangs"]
    assert len(hung) == 4 and all(row["error"].startswith("time limit: stopped after") for row in hung)


def test_a_default_local_cluster_gives_the_serial_paths_and_stops_a_hung_planner(tiny, tmp_path):
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        check_cluster_run(tiny, tmp_path, cluster.scheduler_address)


def test_scheduler_and_worker_processes_from_the_command_line(tiny, tmp_path):
    file = tmp_path / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(REPO)])}
    started = []
    try:
        for command in (
            ["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(file)],
            ["distributed.cli.dask_worker", "--scheduler-file", str(file), "--nworkers", "1",
             "--nthreads", "2", "--no-dashboard", "--host", "127.0.0.1"],
        ):  # fmt: skip
            started.append(subprocess.Popen([sys.executable, "-m", *command], cwd=tmp_path, env=env,
                                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                            start_new_session=True))  # fmt: skip
            deadline = time.monotonic() + 30
            while not file.exists() and time.monotonic() < deadline:
                time.sleep(0.1)
            assert file.exists(), "the scheduler wrote no scheduler file in 30 s"
        with distributed.Client(scheduler_file=str(file), timeout="30s") as client:
            client.wait_for_workers(1, timeout=30)
            address = client.scheduler.address
        check_cluster_run(tiny, tmp_path, address)
    finally:
        for process in reversed(started):
            os.killpg(process.pid, signal.SIGTERM)
        for process in started:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
