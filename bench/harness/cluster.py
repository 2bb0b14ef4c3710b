"""``--scheduler``: the run's query jobs on a dask cluster, each under the time limit.

:func:`connect` reaches the scheduler before any work (a few seconds at most, so a wrong address
is one line, not a long wait and a half-begun output folder); :func:`run_on_cluster` sends each
job to a dask worker, which runs it in a one-worker :class:`bench.harness.isolation.WorkerPool`
(so ``--time-limit`` holds there too, on a default ``LocalCluster`` or on ``dask worker``
processes started by hand).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

from bench.harness.runner import BenchConfigError, QueryJob, RowResult

CONNECT_TIMEOUT_S = 5
"""How long :func:`connect` waits for the scheduler."""


def connect(address: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``; BenchConfigError when there is none."""
    try:
        from distributed import Client
    except ImportError as exc:
        raise BenchConfigError(
            "--scheduler needs dask.distributed (pip install 'lopa-bench[cluster]')"
        ) from exc
    try:
        return Client(address, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise BenchConfigError(
            f"--scheduler {address}: cannot reach a dask scheduler there within {CONNECT_TIMEOUT_S} s "
            f"({type(exc).__name__}: {' '.join(str(exc).split()) or 'no answer'})"
        ) from exc


def run_on_cluster(client: Any, jobs: Sequence[QueryJob], workers: int) -> Iterator[RowResult]:
    """Every row of ``jobs`` on ``client``'s cluster, at most ``workers`` jobs at a time, yielded
    job by job as each finishes; leaving early (Ctrl-C) cancels what is still queued or running."""
    from distributed import as_completed

    from bench.harness.isolation import run_isolated

    queue = list(reversed(jobs))
    running = as_completed()
    submitted = []

    def submit() -> None:
        future = client.submit(run_isolated, queue.pop(), pure=False)
        submitted.append(future)
        running.add(future)

    try:
        for _ in range(min(workers, len(queue))):
            submit()
        for future in running:
            if queue:
                submit()
            yield from future.result()
    finally:
        client.cancel(submitted)
