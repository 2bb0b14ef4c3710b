"""Run query jobs in worker processes the harness can stop: ``--time-limit`` holds for every planner.

A planner runs inside a worker process, never in the harness's own: a planner past its
time limit, or one that never returns, is killed with its worker and gets a failure row
``time limit: ...``; the job's remaining rows go on in a fresh worker. A worker that dies
(a planner's segfault, ``os._exit``) gives a failure row for the row it was on.

Workers are reused from query to query (a 3 ms A* call must not pay for a process), and are
forked from the harness where the platform can fork, so they inherit the planners the harness
already built (LOPA's weights load once) and any planner registered at run time. A worker
ignores Ctrl-C (the harness handles it and stops them all), and on Linux it is killed by the
kernel the moment the harness dies, even by ``kill -9`` (``PR_SET_PDEATHSIG``); elsewhere it
checks its parent twice a second.

The harness kills a row at ``time_limit + grace_s(time_limit)``: the built-in planners
honour the budget themselves and return at the limit; the grace lets their answer arrive.
A row whose planner returned after the limit is a failure too (:func:`bench.harness.runner.score_result`).
"""

from __future__ import annotations

import collections
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, replace

from bench.harness.runner import QueryJob, RowResult, query_events, time_limit_error

_PR_SET_PDEATHSIG = 1


def grace_s(time_limit: float) -> float:
    """How long past the limit a row may take before its worker is killed."""
    return min(2.0, 0.5 + 0.1 * time_limit)


def _context() -> multiprocessing.context.BaseContext:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


def _die_with_parent(parent: int) -> None:
    """Make sure this worker does not outlive the harness process ``parent``."""
    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent:  # the parent died before prctl took effect
            os._exit(1)
        return

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _worker_main(conn: multiprocessing.connection.Connection, parent: int) -> None:
    """A worker's life: take a job, report its steps, repeat until told to stop (``None``)."""
    _die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if "torch" in sys.modules:  # one thread per worker: the workers are the parallelism
        sys.modules["torch"].set_num_threads(1)
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        try:
            for event in query_events(job):
                conn.send(event)
        except Exception as exc:  # the query itself failed (its map, its optimum): say so, keep serving
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
        conn.send(("done",))


@dataclass
class _Worker:
    """One worker process and the job it is on."""

    process: multiprocessing.process.BaseProcess
    conn: multiprocessing.connection.Connection
    job: QueryJob | None = None
    optimum: float | None = None
    optimum_known: bool = False
    done: set[int] = field(default_factory=set)
    current: int | None = None
    started: float = 0.0

    def deadline(self) -> float | None:
        if self.job is None or self.current is None:
            return None
        return self.started + self.job.time_limit + grace_s(self.job.time_limit)

    def remaining(self) -> QueryJob | None:
        """The job's rows not yet reported (less ``current``), as a job for a fresh worker."""
        assert self.job is not None
        skip = self.done | ({self.current} if self.current is not None else set())
        tasks = tuple(task for i, task in enumerate(self.job.tasks) if i not in skip)
        if not tasks:
            return None
        return replace(self.job, tasks=tasks, optimum=self.optimum, optimum_known=self.optimum_known)


class WorkerPool:
    """``workers`` worker processes that compute :class:`QueryJob` rows under their time limits.

    Use as a context manager: leaving it (normally, by an error or by Ctrl-C) stops every worker.
    """

    def __init__(self, workers: int) -> None:
        self.size = workers
        self._context = _context()
        self._workers: list[_Worker] = []

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _start(self) -> _Worker:
        for stream in (sys.stdout, sys.stderr):  # a forked child must not print our buffered text again
            stream.flush()
        parent_end, child_end = self._context.Pipe()
        process = self._context.Process(target=_worker_main, args=(child_end, os.getpid()), daemon=True)
        process.start()
        child_end.close()
        worker = _Worker(process, parent_end)
        self._workers.append(worker)
        return worker

    def _kill(self, worker: _Worker) -> None:
        if worker.process.is_alive():
            os.kill(worker.process.pid, signal.SIGKILL)
        worker.process.join()
        worker.conn.close()
        self._workers.remove(worker)

    def close(self) -> None:
        """Stop every worker at once (a running planner is not waited for)."""
        for worker in list(self._workers):
            self._kill(worker)

    def run(self, jobs: Iterable[QueryJob]) -> Iterator[RowResult]:
        """Compute every row of ``jobs``, yielding each as soon as it is done (completion order)."""
        queue = collections.deque(jobs)
        while queue or any(w.job is not None for w in self._workers):
            self._assign(queue)
            busy = [w for w in self._workers if w.job is not None]
            deadlines = [d for d in (w.deadline() for w in busy) if d is not None]
            timeout = max(0.0, min(deadlines) - time.monotonic()) if deadlines else None
            multiprocessing.connection.wait(
                [w.conn for w in busy] + [w.process.sentinel for w in busy], timeout
            )
            for worker in busy:
                yield from self._collect(worker, queue)

    def _assign(self, queue: collections.deque[QueryJob]) -> None:
        for worker in [w for w in self._workers if w.job is None and not w.process.is_alive()]:
            self._kill(worker)  # an idle worker that died (the OOM killer, a stray signal)
        idle = [w for w in self._workers if w.job is None]
        while queue and (idle or len(self._workers) < self.size):
            worker = idle.pop() if idle else self._start()
            job = queue.popleft()
            worker.job, worker.done, worker.current = job, set(), None
            worker.optimum, worker.optimum_known = job.optimum, job.optimum_known
            worker.conn.send(job)

    def _collect(self, worker: _Worker, queue: collections.deque[QueryJob]) -> Iterator[RowResult]:
        """Handle what ``worker`` said; stop it if it overran or died, requeueing the job's rest."""
        try:
            while worker.job is not None and worker.conn.poll():
                yield from self._handle(worker, worker.conn.recv())
        except (EOFError, OSError):  # it died: its sentinel says so below
            pass
        if worker.job is None:
            return
        deadline = worker.deadline()
        if worker.process.is_alive() and (deadline is None or time.monotonic() < deadline):
            return
        job, index = worker.job, worker.current
        elapsed = time.monotonic() - worker.started
        exitcode = worker.process.exitcode
        rest = worker.remaining()
        self._kill(worker)
        if index is None:  # died between rows: the rest goes on elsewhere, unless the optimum killed it
            if rest is not None and worker.optimum_known:
                queue.appendleft(rest)
            elif rest is not None:
                yield from self._fail_rest(
                    rest, f"worker died computing the query's optimum (exit code {exitcode})"
                )
            return
        planner, repeat = job.tasks[index]
        if exitcode is None:
            reason = time_limit_error(elapsed, job.time_limit, "stopped")
        else:
            reason = f"planner crashed its worker process (exit code {exitcode})"
        yield RowResult(job.failure(planner, repeat, worker.optimum, reason, time_s=elapsed), job.set_name)
        if rest is not None:
            queue.appendleft(rest)

    def _handle(self, worker: _Worker, event: tuple) -> Iterator[RowResult]:
        kind = event[0]
        if kind == "optimum":
            worker.optimum, worker.optimum_known = event[1], True
        elif kind == "start":
            worker.current, worker.started = event[1], time.monotonic()
        elif kind == "row":
            worker.done.add(event[1])
            worker.current = None
            yield event[2]
        elif kind == "error":
            rest = worker.remaining()
            if rest is not None:
                yield from self._fail_rest(rest, f"the query could not be computed: {event[1]}")
            worker.done.update(range(len(worker.job.tasks)))
        elif kind == "done":
            worker.job = None

    @staticmethod
    def _fail_rest(job: QueryJob, reason: str) -> Iterator[RowResult]:
        for planner, repeat in job.tasks:
            yield RowResult(job.failure(planner, repeat, None, reason), job.set_name)


def run_isolated(job: QueryJob) -> list[RowResult]:
    """Every row of one job in a one-worker pool (how a dask task enforces the time limit)."""
    with WorkerPool(1) as pool:
        return list(pool.run([job]))
