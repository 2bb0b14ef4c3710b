"""Run query jobs in worker processes the harness can stop: ``--time-limit`` holds for every planner.

A planner runs inside a worker process, never in the harness's own: a planner past its
time limit, or one that never returns, is killed with its worker and gets a failure row
``time limit: ...``; the job's remaining rows go on in a fresh worker. A worker that dies
(a planner's segfault, ``os._exit``) gives a failure row for the row it was on.

Workers are reused from query to query (a 3 ms A* call must not pay for a process), and are
forked from the harness, so they inherit the planners the harness already built (LOPA's weights
load once) and any planner registered at run time. A worker ignores Ctrl-C (the harness handles
it and stops them all), and on Linux it is killed by the kernel the moment the harness dies, even
by ``kill -9`` (``PR_SET_PDEATHSIG``); elsewhere it checks its parent twice a second.

Each worker leads its own process group (``setsid``), and stopping a worker ends the whole group:
processes a planner started (a fork, a library's helpers) die with it instead of living on with
the run's files open. A worker's stdout and stderr (Python's and C's) go into a pipe the harness
drains: the last :data:`OUTPUT_TAIL_BYTES` a row printed stay with the row (``RowResult.output``),
and nothing a planner prints reaches the harness's own output. A row's output begins where its
query does: at ``start`` the worker waits for the harness's :data:`GO`, sent once the harness has
read (and dropped) what came before; C's buffered ``stdio`` is flushed with Python's streams.
A pool can be started inside a daemonic process (a dask worker): the workers die with it all the
same, see :func:`_allow_children`.

The harness kills a row at ``time_limit + grace_s(time_limit)``: the built-in planners
honour the budget themselves and return at the limit; the grace lets their answer arrive.
A row whose planner returned after the limit is a failure too (:func:`bench.harness.runner.score_result`).
"""

from __future__ import annotations

import collections
import contextlib
import ctypes
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from bench.harness.memory import allowed_cores, pin_to_core
from bench.harness.runner import (
    BenchConfigError,
    QueryJob,
    RowResult,
    build_planner,
    import_plugins,
    query_events,
    time_limit_error,
)
from terrain.cost import CostModelError

if TYPE_CHECKING:
    from terrain.maps import TerrainMap

_PR_SET_PDEATHSIG = 1
OUTPUT_TAIL_BYTES = 4096
"""How much of what a row printed is kept with it (its end, where the error usually is)."""
GO = "go"
"""The supervisor's answer to a worker's ``start``: it has read what the worker printed before the
query, so what the worker prints from now on is the row's (the worker waits for it)."""


def grace_s(time_limit: float) -> float:
    """How long past the limit a row may take before its worker is killed."""
    return min(2.0, 0.5 + 0.1 * time_limit)


@contextlib.contextmanager
def _allow_children() -> Iterator[None]:
    """Let a daemonic process (a dask worker) start the pool's workers.

    multiprocessing refuses children of a daemonic process because nothing would stop them
    when it ends; here something does: every worker dies with its parent (:func:`_die_with_parent`).
    """
    config = multiprocessing.current_process()._config  # the only place multiprocessing keeps the flag
    daemon = config.pop("daemon", None)
    try:
        yield
    finally:
        if daemon is not None:
            config["daemon"] = daemon


def kill_group(pid: int) -> None:
    """SIGKILL the process group led by ``pid`` (a worker and whatever it started); gone already is fine."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pid, signal.SIGKILL)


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


def _worker_main(
    conn: multiprocessing.connection.Connection, parent: int, output: int, core: tuple[int, list[int]] | None
) -> None:
    """A worker's life: take a job, report its steps, repeat until told to stop (``None``).

    ``output`` is the write end of the pipe that becomes the worker's stdout and stderr; ``core``
    is the worker's slot in the pool and the harness's allowed cores, to pin it to one of them
    (:func:`bench.harness.memory.pin_to_core`), or None to leave it unpinned.
    """
    os.setsid()  # its own process group, so that stopping it stops what its planner started
    _die_with_parent(parent)
    if core is not None:
        pin_to_core(*core)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.dup2(output, 1)
    os.dup2(output, 2)
    os.close(output)
    sys.stdout = open(1, "w", encoding="utf-8", errors="replace", closefd=False)  # noqa: SIM115
    sys.stderr = open(2, "w", encoding="utf-8", errors="replace", closefd=False)  # noqa: SIM115
    if "torch" in sys.modules:  # one thread per worker: the workers are the parallelism
        sys.modules["torch"].set_num_threads(1)
    held: tuple[MapKey, TerrainMap] | None = None  # the map of the last job, which was sent with it
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        try:
            job, held = received(job, held)
            for event in query_events(job):
                _flush_output()  # what the row printed is in the pipe before the row is reported
                conn.send(event)
                if event[0] == "start":  # wait until the supervisor has read what came before the query
                    conn.recv()
        except CostModelError as exc:  # the model prices the map wrongly: no row of it can be right
            conn.send(("fatal", str(exc)))
        except Exception as exc:  # the query itself failed (its map, its optimum): say so, keep serving
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
        conn.send(("done",))


def _flush_output() -> None:
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):  # a planner may have closed or replaced them
            stream.flush()
    _LIBC.fflush(None)  # what a C extension printed with stdio, buffered in the process


_LIBC = ctypes.CDLL(None)
"""The C library of this process, whose ``fflush(NULL)`` flushes every ``stdio`` stream."""


MapKey = tuple[str, str]
"""``(set_name, map_name)``: which map a job is on (the harness's set-ups are keyed the same way)."""


def map_key(job: QueryJob) -> MapKey:
    return (job.set_name, job.map_name)


def transported(job: QueryJob, held: MapKey | None) -> QueryJob:
    """What goes down a worker's pipe for ``job``: the job without its map when the worker holds that
    map already (``held``, the map its last job came with). A map is pickled whole, 128 MB at
    4000 x 4000 cells, about 0.45 s each way: once per map and worker, not once per query."""
    return replace(job, terrain=None) if held == map_key(job) else job


def received(
    job: QueryJob, held: tuple[MapKey, TerrainMap] | None
) -> tuple[QueryJob, tuple[MapKey, TerrainMap]]:
    """The worker's side of :func:`transported`: the job with its map, and the map it now holds."""
    if job.terrain is not None:
        return job, (map_key(job), job.terrain)
    if held is None or held[0] != map_key(job):  # the pool's record of the worker's map is wrong
        raise RuntimeError(f"job on {map_key(job)} came without its map, and the worker holds another")
    return replace(job, terrain=held[1]), held


@dataclass
class _Worker:
    """One worker process and the job it is on."""

    process: multiprocessing.process.BaseProcess
    conn: multiprocessing.connection.Connection
    output: int
    """The read end of the worker's stdout/stderr pipe (non-blocking); -1 once it is closed."""
    slot: int = 0
    """The worker's place in the pool (0 .. workers - 1): which core it is pinned to."""
    job: QueryJob | None = None
    optimum: float | None = None
    optimum_known: bool = False
    done: set[int] = field(default_factory=set)
    oracle: bool = False
    """Whether the worker is computing the job's exact optimum (timed as a row is)."""
    current: int | None = None
    started: float = 0.0
    printed: bytearray = field(default_factory=bytearray)
    """The tail of what the current row printed."""
    held: MapKey | None = None
    """The map the worker holds (its last job came with it), which its next job need not carry."""

    def drain(self) -> None:
        """Read what the worker printed so far, keeping the last :data:`OUTPUT_TAIL_BYTES`."""
        while self.output >= 0:
            try:
                chunk = os.read(self.output, 1 << 16)
            except BlockingIOError:
                return
            if not chunk:  # every writer is gone
                os.close(self.output)
                self.output = -1
                return
            self.printed += chunk
            del self.printed[:-OUTPUT_TAIL_BYTES]

    def take_output(self) -> str:
        """What the current row printed (its tail), and start afresh."""
        self.drain()
        text = self.printed.decode("utf-8", errors="replace")
        self.printed.clear()
        return text

    def deadline(self) -> float | None:
        if self.job is None or (self.current is None and not self.oracle):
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

    With ``pin`` and no more workers than allowed cores, each worker is bound to one core
    (:func:`bench.harness.memory.pin_to_core`: the worker in slot ``i`` to the ``i``-th allowed core;
    a worker started after a kill takes the free slot); with more workers none is pinned. Use as a
    context manager: leaving it (normally, by an error or by Ctrl-C) stops every worker.
    """

    def __init__(self, workers: int, pin: bool = True) -> None:
        self.size = workers
        self._context = multiprocessing.get_context("fork")
        self._workers: list[_Worker] = []
        cores = allowed_cores() if pin else []
        # more workers than cores would put two on one core, each timing the other: pin none then
        self._cores = cores if 0 < workers <= len(cores) else None

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _start(self) -> _Worker:
        for stream in (sys.stdout, sys.stderr):  # a forked child must not print our buffered text again
            stream.flush()
        parent_end, child_end = self._context.Pipe()
        output_read, output_write = os.pipe()
        taken = {w.slot for w in self._workers}
        slot = min(set(range(len(self._workers) + 1)) - taken)
        core = None if self._cores is None else (slot, self._cores)
        process = self._context.Process(
            target=_worker_main, args=(child_end, os.getpid(), output_write, core), daemon=True
        )
        with _allow_children():
            process.start()
        child_end.close()
        os.close(output_write)
        os.set_blocking(output_read, False)
        worker = _Worker(process, parent_end, output_read, slot)
        self._workers.append(worker)
        return worker

    def _kill(self, worker: _Worker) -> None:
        """End the worker and its whole process group (what it started outlives a dead worker)."""
        kill_group(worker.process.pid)
        if worker.process.is_alive():  # before its setsid, the worker leads no group yet
            os.kill(worker.process.pid, signal.SIGKILL)
        worker.process.join()
        worker.conn.close()
        worker.drain()  # what it printed last stays readable after its death
        if worker.output >= 0:
            os.close(worker.output)
            worker.output = -1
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
            printing = [w.output for w in self._workers if w.output >= 0]
            multiprocessing.connection.wait(
                [w.conn for w in busy] + [w.process.sentinel for w in busy] + printing, timeout
            )
            for worker in self._workers:
                worker.drain()
            for worker in busy:
                yield from self._collect(worker, queue)

    def _assign(self, queue: collections.deque[QueryJob]) -> None:
        for worker in [w for w in self._workers if w.job is None and not w.process.is_alive()]:
            self._kill(worker)  # an idle worker that died (the OOM killer, a stray signal)
        idle = [w for w in self._workers if w.job is None]
        while queue and (idle or len(self._workers) < self.size):
            worker = idle.pop() if idle else self._start()
            job = queue.popleft()
            worker.job, worker.done, worker.current, worker.oracle = job, set(), None, False
            worker.optimum, worker.optimum_known = job.optimum, job.optimum_known
            worker.conn.send(transported(job, worker.held))
            worker.held = map_key(job)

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
            elif rest is not None and exitcode is None:  # stopped: the optimum ran past the time limit
                yield from self._fail_rest(
                    rest, time_limit_error(elapsed, job.time_limit, "exact optimum stopped")
                )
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
        row = job.failure(planner, repeat, worker.optimum, reason, time_s=elapsed)
        yield RowResult(row, job.set_name, output=worker.take_output())
        if rest is not None:
            queue.appendleft(rest)

    def _handle(self, worker: _Worker, event: tuple) -> Iterator[RowResult]:
        kind = event[0]
        if kind == "oracle":
            worker.oracle, worker.started = True, time.monotonic()
        elif kind == "optimum":
            worker.optimum, worker.optimum_known, worker.oracle = event[1], True, False
        elif kind == "fatal":
            raise BenchConfigError(event[1])
        elif kind in ("prepare", "start"):
            # what came before belongs to no row (a row killed in its set-up keeps what that printed)
            worker.current, worker.started = event[1], time.monotonic()
            worker.take_output()
            if kind == "start":  # the worker waits for GO: nothing the query prints was dropped above
                worker.conn.send(GO)
        elif kind == "row":
            worker.done.add(event[1])
            worker.current = None
            result = event[2]
            result.output = worker.take_output()
            yield result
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
    """Every row of one job in a one-worker pool (how a dask task enforces the time limit).

    The job's planners are built here first, in the dask worker's own process (once: it keeps
    them for its later tasks), so that the forked worker inherits them, as the harness's local
    workers inherit the harness's: loading weights is then not charged to the first row's time
    limit. A planner that fails to build here fails again in the worker, which reports it in its row.
    Its worker is not pinned to a core: several dask workers may share a machine.
    """
    with contextlib.suppress(Exception):  # a plug-in that fails here fails in the worker's rows too
        import_plugins(job.plugins)
    for spec in job.planners:
        with contextlib.suppress(Exception):  # reported by the row (see above)
            build_planner(spec)
    with WorkerPool(1, pin=False) as pool:  # dask's workers may share a machine: core 0 for all is wrong
        return list(pool.run([job]))
