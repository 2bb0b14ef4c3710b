"""Compute the benchmark's rows of one query: every pending planner on it, validated and scored.

The unit of work is one query (a :class:`QueryJob`): its optimum is an exact Dijkstra
(:func:`terrain.graph.query_optimum`), and then every pending (planner, repeat) runs on it.
:func:`query_events` does this step by step, saying when each row starts, so that
:mod:`bench.harness.isolation` (which runs it in a worker process) can stop a planner that
overruns ``--time-limit``. A planner's seed comes from ``--seed`` and the row's (map, query,
planner), never from worker order, so every way of running gives the same paths; repeats of one
planner on one query share that seed: they are timing repeats.

Every returned path goes through :func:`terrain.cost.validate_path` and is scored with
:func:`terrain.cost.path_metrics`; anything else a planner does (raise, return something that
is not a well-formed :class:`~planners.base.PlanResult`, return an invalid path, claim a path
to an unreachable goal, take longer than the time limit) becomes a failure row whose
``error`` says why.
"""

from __future__ import annotations

import hashlib
import importlib
import math
import numbers
import os
import sys
import time
import traceback
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bench.harness.memory import peak_rss_mb
from bench.harness.records import RunRow
from planners.base import MapSetup, Planner, PlanOptions, PlanResult
from terrain.cost import CostModel, EdgeCosts, cost_lower_bound, path_metrics, validate_path
from terrain.maps import TerrainMap
from terrain.moves import Cell
from terrain.plumbing.errors import InvalidPathError, LopaBenchError

if TYPE_CHECKING:
    from planners.base import Planner

FIGURE_EXTRAS: tuple[str, ...] = ("expanded_cells", "tree")
"""PlanResult extras the case figures draw (search area, RRT tree)."""

DEFAULT_PLUGINS: tuple[str, ...] = ("planners", "lopa")
"""Imported before any planner is looked up: the built-ins, and ``lopa``, which registers the
learned planners (lazily: their weights and torch load only when one is built)."""


class BenchConfigError(LopaBenchError):
    """The benchmark cannot start: bad option, unknown plugin, results of other inputs in --out."""


def import_plugins(modules: Sequence[str], skip_broken: bool = False) -> None:
    """Import the user's modules that register planners (``--plugin``), then the built-in ones.

    A module that fails to import is a one-line :class:`BenchConfigError`, or with ``skip_broken``
    is passed over (for a reader of a run made elsewhere, whose plug-ins need not import here).
    """
    for module in modules:
        if "/" in module or "\\" in module or module.endswith(".py"):
            if skip_broken:
                continue
            path = Path(module.replace("\\", "/"))
            raise BenchConfigError(
                f"--plugin {module!r} looks like a file path; --plugin takes a module name on PYTHONPATH: "
                f"PYTHONPATH={path.parent.as_posix()} and --plugin {path.stem}"
            )
        try:
            importlib.import_module(module)
        except Exception as exc:  # any failure of a user's module is a bad option, said in one line
            if skip_broken:
                continue
            raise BenchConfigError(
                f"cannot import plugin module {module!r}: {type(exc).__name__}: {exc}"
            ) from exc
    for module in DEFAULT_PLUGINS:
        importlib.import_module(module)


def row_seed(seed: int, map_name: str, query: str, planner: str) -> int:
    """The planner's seed for a row: a hash of ``--seed`` and the row's key, in ``[0, 2**31)``."""
    digest = hashlib.sha256(f"{seed}\x1f{map_name}\x1f{query}\x1f{planner}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF


@dataclass(frozen=True)
class PlannerSpec:
    """A planner as the run asks for it: its name and the ``--param`` values given for it (text)."""

    name: str
    params: tuple[tuple[str, str], ...] = ()


_BUILT: dict[tuple[PlannerSpec, tuple[tuple[str, str], ...]], Any] = {}
"""Planners built in this process, by spec and the ``$<AGENT>_WEIGHTS`` variables set when they
were built. The harness builds every planner once while it checks the options; worker processes
forked from it inherit them (weights already loaded)."""


def build_planner(spec: PlannerSpec) -> Planner:
    """The planner of ``spec``, built once per process and weights setting (PlannerError for a bad
    name or parameter). A learned planner without a ``weights`` parameter reads its file from
    ``$<AGENT>_WEIGHTS``, so a changed variable builds it anew rather than reusing the old weights."""
    from planners.registry import get_planner

    key = (spec, tuple(sorted((k, v) for k, v in os.environ.items() if k.endswith("_WEIGHTS"))))
    if key not in _BUILT:
        _BUILT[key] = get_planner(spec.name, dict(spec.params))
    return _BUILT[key]


@dataclass(frozen=True)
class QueryJob:
    """One query and the (planner, repeat) pairs still to compute on it; picklable for workers.

    ``optimum`` is filled in (``optimum_known``) when a job is resumed on a new worker after
    the previous one was stopped, so the optimum is not computed twice.
    """

    set_name: str
    terrain: TerrainMap
    map_name: str
    query: str
    start: Cell
    goal: Cell
    tasks: tuple[tuple[str, int], ...]
    planners: tuple[PlannerSpec, ...]
    seed: int
    time_limit: float
    cost_model: CostModel
    plugins: tuple[str, ...] = ()
    keep_figure_data: bool = False
    optimum: float | None = None
    optimum_known: bool = False

    def spec(self, planner: str) -> PlannerSpec:
        return next(spec for spec in self.planners if spec.name == planner)

    def row(self, planner: str, repeat: int, success: bool, **fields: Any) -> RunRow:
        """A row of this query for ``planner``'s ``repeat``; ``fields`` are its other columns."""
        return RunRow(
            map=self.map_name, query=self.query, planner=planner, repeat=repeat, success=success, **fields
        )

    def failure(self, planner: str, repeat: int, optimum: float | None, error: str, **extra: Any) -> RunRow:
        """A failure row of this query."""
        return self.row(planner, repeat, success=False, optimum=optimum, error=one_line(error), **extra)


@dataclass
class RowResult:
    """A computed row, and (for case figures, repeat 0) the planner's extras worth drawing, and the
    tail of what the planner printed (:mod:`bench.harness.isolation` captures it)."""

    row: RunRow
    set_name: str = ""
    figure_data: dict[str, np.ndarray] = field(default_factory=dict)
    output: str = ""


class MapSetups:
    """This process's set-ups of the map it is on: every planner set up once per map, reused.

    Under a model without a compiled kernel the moves are priced once per map
    (``CostModel.edge_costs``) and shared by every planner whose set-up prices the map
    (:meth:`~planners.base.Planner.prices_map`) and by the exact optimum; each such planner's
    ``setup_s`` is that pricing time plus its own :meth:`~planners.base.Planner.prepare`, measured
    the one time this process does it (each worker sets a map up for itself). Under a model with a
    kernel nothing is priced ahead: the search planners and the optimum price moves as they relax
    them. Only the current map is kept (a 2000 x 2000 map's priced moves take 0.8 GB): a query on
    another map starts afresh.
    """

    def __init__(self) -> None:
        self.key: tuple[str, str, CostModel] | None = None
        self.pricing: tuple[EdgeCosts, float] | None = None
        self.planners: dict[int, MapSetup] = {}
        """Set-ups by the planner object's ``id`` (kept alive by the build cache), so that a planner
        rebuilt for other weights is set up anew."""

    def _on(self, job: QueryJob) -> None:
        key = (job.set_name, job.map_name, job.cost_model)
        if key != self.key:
            self.key, self.pricing, self.planners = key, None, {}

    def optimum(self, job: QueryJob) -> float | None:
        """The job's exact optimum (:func:`terrain.graph.query_optimum`): priced lazily by the
        model's kernel, or from the map's shared priced moves under a model without one."""
        from terrain.graph import query_optimum

        edges = self.edges(job)[0] if job.cost_model.kernel() is None else None
        return query_optimum(job.terrain, job.start, job.goal, job.cost_model, edges)

    def edges(self, job: QueryJob) -> tuple[EdgeCosts, float]:
        """The job's map priced with its cost model, and the seconds the pricing took (once per map)."""
        self._on(job)
        if self.pricing is None:
            t0 = time.perf_counter()
            edges = job.cost_model.edge_costs(job.terrain)
            self.pricing = (edges, time.perf_counter() - t0)
        return self.pricing

    def setup(self, job: QueryJob, planner: Planner) -> MapSetup:
        """``planner``'s set-up of the job's map (done on its first query there)."""
        self._on(job)
        if id(planner) not in self.planners:
            edges, pricing_s = self.edges(job) if planner.prices_map(job.cost_model) else (None, 0.0)
            done = planner.setup(job.terrain, job.cost_model, edges)
            self.planners[id(planner)] = replace(done, seconds=done.seconds + pricing_s)
        return self.planners[id(planner)]


WORKER_THREADS = 1
"""Threads of torch and numba in a process that runs planners: one per worker, so a worker's
times do not depend on how many cores the others leave free."""

TIMING_PROTOCOL: dict[str, Any] = {
    "clocks": "time_s: the query alone; setup_s: the planner's per-map set-up (once per map and worker); "
    "network_s: the part of time_s a learned heuristic's network took (empty for the other planners)",
    "warm_up": "one unrecorded warm-up query per planner and worker, before its first recorded row",
    "median_times": "summaries give the median time over all queries and over the solved ones",
    "threads_per_worker": {"torch": WORKER_THREADS, "numba": WORKER_THREADS},
    "core_pinning": (
        "each local worker bound to one core (os.sched_setaffinity): worker i of the pool to the i-th "
        "of the harness's allowed cores; a worker started again after a kill takes the freed slot; "
        "none is pinned when there are more workers than allowed cores (timing.pinned says which), "
        "nor dask workers, nor on platforms without sched_setaffinity; harnesses run side by side each "
        "pin from their first allowed core (give each its own with taskset)"
    ),
    "peak_rss_mb": (
        "runs.csv's peak_rss_mb: the peak resident memory (getrusage ru_maxrss, MB) of the worker "
        "that computed the row, from the worker's start up to and including the row; a worker is "
        "forked from the harness (it counts the pages it shares with it) and serves query after "
        "query, so the figure never falls within a worker; empty on a row of a killed worker"
    ),
}
"""How the rows are timed, recorded in ``meta.json``."""


def pin_threads() -> None:
    """Give torch and numba :data:`WORKER_THREADS` threads in this process (those imported yet;
    the learned planners pin torch themselves when they load it)."""
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(WORKER_THREADS)
    if "numba" in sys.modules:
        sys.modules["numba"].set_num_threads(WORKER_THREADS)


_SETUPS = MapSetups()
"""The set-ups of this process (a worker's, or the harness's when it runs jobs itself)."""

_WARMED: set[int] = set()
"""Planners (by the built object's ``id``: a planner rebuilt for other weights warms up again)
that have run their unrecorded warm-up query in this process."""


def one_line(text: str) -> str:
    """``text`` on one line (a planner's message may have several)."""
    return " ".join(str(text).split()) or "no reason given"


TIME_LIMIT = "time limit:"
"""How the ``error`` of a row past ``--time-limit`` begins (a planner's own "time limit ..." does not)."""


def time_limit_error(elapsed: float, limit: float, what: str) -> str:
    """The ``error`` of a row past ``--time-limit``."""
    return f"{TIME_LIMIT} {what} after {elapsed:.3g} s (limit {limit:g} s)"


def malformed(result: Any) -> str | None:
    """Why ``result`` is not a well-formed PlanResult, or None if it is one."""

    if not isinstance(result, PlanResult):
        return f"planner returned {type(result).__name__}, not a PlanResult"
    expanded = result.expanded
    if expanded is not None and not (
        isinstance(expanded, numbers.Integral) and not isinstance(expanded, bool) and expanded >= 0
    ):
        return f"malformed PlanResult: expanded is {expanded!r}, not a whole number >= 0 or None"
    if not (isinstance(result.time_s, numbers.Real) and math.isfinite(result.time_s) and result.time_s >= 0):
        return f"malformed PlanResult: time_s is {result.time_s!r}, not a number of seconds >= 0"
    network = result.network_s
    if network is not None and not (
        isinstance(network, numbers.Real) and math.isfinite(network) and network >= 0
    ):
        return f"malformed PlanResult: network_s is {network!r}, not a number of seconds >= 0 or None"
    if not isinstance(result.error, str):
        return f"malformed PlanResult: error is {type(result.error).__name__}, not a str"
    if not isinstance(result.extras, Mapping):
        return f"malformed PlanResult: extras is {type(result.extras).__name__}, not a dict"
    return None


def score_result(
    job: QueryJob, planner: str, repeat: int, result: Any, optimum: float | None, elapsed: float = 0.0
) -> RowResult:
    """Turn what a planner returned into a row: validated and scored, or a failure with its reason.

    ``elapsed`` is the harness's own measure of the call; past ``job.time_limit`` the path is discarded.
    """
    problem = malformed(result)
    if problem:
        return RowResult(job.failure(planner, repeat, optimum, problem), job.set_name)
    timing = {
        "time_s": float(result.time_s),
        "setup_s": float(result.setup_s),
        "network_s": None if result.network_s is None else float(result.network_s),
        "expanded": None if result.expanded is None else int(result.expanded),
    }
    spent = max(elapsed, timing["time_s"])
    if spent > job.time_limit:  # the row's time is then the one its error names
        error = time_limit_error(spent, job.time_limit, "returned")
        timing["time_s"] = spent
        return RowResult(job.failure(planner, repeat, optimum, error, **timing), job.set_name)
    if result.path is None:
        return RowResult(
            job.failure(planner, repeat, optimum, result.error or "no path found", **timing), job.set_name
        )
    try:
        validate_path(job.terrain, result.path, job.start, job.goal, job.cost_model)
        path = [[int(r), int(c)] for r, c in np.asarray(result.path, dtype=np.int64)]
    except (InvalidPathError, TypeError, ValueError, IndexError) as exc:  # a non-path is invalid too
        return RowResult(
            job.failure(planner, repeat, optimum, f"invalid path: {exc}", **timing), job.set_name
        )
    if optimum is None:
        error = "planner claims a path to a goal that no valid path reaches (bug in the planner or validator)"
        return RowResult(job.failure(planner, repeat, optimum, error, **timing), job.set_name)
    metrics = path_metrics(job.terrain, path, job.cost_model)
    row = job.row(
        planner,
        repeat,
        success=True,
        optimum=optimum,
        ratio=cost_ratio(metrics.cost, optimum),
        path=path,
        **asdict(metrics),  # the contract's path metrics are runs.csv's columns of the same names
        **timing,
    )
    return RowResult(row, job.set_name, _figure_data(job, repeat, result.extras))


ZERO_COST = 1e-9
"""A cost at or below this is zero (an optimum of 0: the ``energy`` model charges nothing downhill)."""


def cost_ratio(cost: float, optimum: float) -> float:
    """``cost / optimum``; where the optimum is 0, 1 for a path that costs nothing too and ``inf``
    for one that does not (it is infinitely dearer), so that no successful row lacks a ratio."""
    if optimum > ZERO_COST:
        return cost / optimum
    return 1.0 if cost <= ZERO_COST else math.inf


def _figure_data(job: QueryJob, repeat: int, extras: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The extras a case figure draws; an extra that is not a numeric array is left out of the figure."""
    if not job.keep_figure_data or repeat != 0:
        return {}
    data = {}
    for name in FIGURE_EXTRAS:
        value = extras.get(name)
        if value is None:
            continue
        array = np.asarray(value)
        if array.dtype.kind in "iuf":
            data[name] = array
    return data


@dataclass
class PreparedTask:
    """A planner ready for its recorded query: built, set up on the map, warmed up; or why not."""

    planner: Planner | None
    setup: MapSetup | None
    options: PlanOptions
    error: str = ""


def _raised(exc: Exception) -> str:
    where = traceback.extract_tb(exc.__traceback__)[-1]
    return f"planner raised {type(exc).__name__}: {exc} (at {Path(where.filename).name}:{where.lineno})"


def prepare_task(job: QueryJob, planner: str) -> PreparedTask:
    """Build the planner (once per process), set it up on the map (once per map, :class:`MapSetups`)
    and, before its first row in a process, run one unrecorded warm-up query (the same query: numba
    loads its compiled code, torch makes its first call), so that no row pays a first call's costs.
    A failure here is kept as the row's error."""
    options = PlanOptions(
        seed=row_seed(job.seed, job.map_name, job.query, planner),
        time_limit=job.time_limit,
        cost_model=job.cost_model,
    )
    spec = job.spec(planner)
    try:
        built = build_planner(spec)
        setup = _SETUPS.setup(job, built)
        if id(built) not in _WARMED:
            _WARMED.add(id(built))
            built.run(job.terrain, job.start, job.goal, options, setup)
    except Exception as exc:  # a planner's bug is a failure row
        return PreparedTask(None, None, options, _raised(exc))
    return PreparedTask(built, setup, options)


def run_task(
    job: QueryJob, planner: str, repeat: int, optimum: float | None, prepared: PreparedTask
) -> RowResult:
    """One row: the prepared planner's recorded query, timed alone (``time_s``; its per-map set-up
    is ``setup_s``), then scored."""
    if prepared.planner is None:
        return RowResult(job.failure(planner, repeat, optimum, prepared.error, time_s=0.0), job.set_name)
    t0 = time.perf_counter()
    try:
        result = prepared.planner.run(job.terrain, job.start, job.goal, prepared.options, prepared.setup)
        elapsed = time.perf_counter() - t0
        return score_result(job, planner, repeat, result, optimum, elapsed)
    except Exception as exc:  # a planner's bug (or a result too odd to score) is a failure row
        elapsed = time.perf_counter() - t0
        return RowResult(job.failure(planner, repeat, optimum, _raised(exc), time_s=elapsed), job.set_name)


def query_events(job: QueryJob) -> Iterator[tuple]:
    """Compute a job step by step: ``("oracle",)`` (the exact optimum begins: it runs under the time
    limit too), ``("optimum", value)``, then per task ``("prepare", i)`` (building, set-up and warm-up
    begin), ``("start", i)`` (the recorded query begins) and ``("row", i, RowResult)``. The steps let
    a supervisor time each row and tell what it printed.

    The cost model is checked on the map first (every passable move's cost finite and >= 0, once per
    map where it is priced; its lower bound to the goal finite and of the map's shape): a model that
    fails raises :class:`terrain.cost.CostModelError`, which stops the run rather than fail its rows."""
    import_plugins(job.plugins)
    pin_threads()
    if job.optimum_known:
        optimum = job.optimum
    else:
        yield ("oracle",)
        optimum = _SETUPS.optimum(job)
    if job.cost_model.kernel() is None:  # a compiled kernel's bound is computed where it is used
        cost_lower_bound(job.terrain, job.goal, job.cost_model)  # checks it: a NaN bound would mislead A*
    yield ("optimum", optimum)
    for index, (planner, repeat) in enumerate(job.tasks):
        yield ("prepare", index)  # the kill timer first covers building, set-up and warm-up ...
        prepared = prepare_task(job, planner)
        yield ("start", index)  # ... then, afresh, the recorded query alone
        result = run_task(job, planner, repeat, optimum, prepared)
        result.row.peak_rss_mb = peak_rss_mb()  # this process's peak up to and including the row
        yield ("row", index, result)
