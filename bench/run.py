"""``python -m bench.run``: run planners on map sets and write the results of docs/contract.md section 5.

Also callable as a function: ``run_benchmark(BenchConfig(maps="test", planners=("astar",)))``
returns the output folder. A run has three stages:

1. :func:`plan`: check everything that can be checked before any work (option values,
   ``--out``, ``--plugin`` modules, every planner with its ``--param`` values and weights, the
   map sets, their maps and the query ids of ``--queries`` and ``--figure-queries``), lock the
   output folders, read what an earlier run stored there and keep it only where every input of a
   stored row is unchanged (:mod:`bench.harness.fingerprint`); otherwise stop with one line that
   names the change;
2. :func:`compute`: compute the pending rows of every set in worker processes that enforce
   ``--time-limit`` (:mod:`bench.harness.isolation`), appending each row the moment it exists;
3. :func:`finalize`: rewrite the row files in a canonical order, redraw every table and
   figure from them, write ``meta.json`` (from the rows' own input records), and with
   several sets the cross-family tables and figures (:mod:`bench.report.families`).

With one set the results go to ``--out`` (default ``runs/<set>/``); with several, to one
subfolder per set under ``--out`` (default ``runs/<set1>+<set2>+.../``); a default folder names
every input that differs from the defaults after an ``@`` (:func:`default_out`). Committed results
under ``results/`` are written only by the Makefile's explicit targets.
"""

from __future__ import annotations

from bench.harness import startup

if __name__ == "__main__":  # before the imports below, which take a second or two
    startup.quiet_interrupt_while_starting()

import argparse
import atexit
import hashlib
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bench.harness.cli import (
    build_parser,
    check_out,
    check_values,
    make_folder,
    parse_figure_queries,
    parse_params,
)
from bench.harness.cluster import connect, run_on_cluster
from bench.harness.fingerprint import PLANNER_FIELDS, SHARED_FIELDS, first_change, plain, row_inputs
from bench.harness.meta import build_meta, portable_path, source_files, write_meta
from bench.harness.records import FolderLock, RunRow, RunStore
from bench.harness.runner import (
    TIME_LIMIT,
    BenchConfigError,
    PlannerSpec,
    QueryJob,
    build_planner,
    import_plugins,
)
from bench.report.figures import query_stem, save_figure_data, write_figures
from bench.report.paper import write_comparison
from bench.report.summary import write_summary
from bench.report.tables import CASE_QUERIES
from planners.registry import changed_params
from terrain.cost import CostModel, PaperCost
from terrain.cost_models import (
    DEFAULT_COST_MODEL,
    available_cost_models,
    cost_parameters,
    describe_cost_models,
    get_cost_model,
    parse_cost_params,
)
from terrain.mapsets import SHIPPED_SETS_DIR, MapSet, load_map_set
from terrain.mapsets.imported import import_map_set
from terrain.plumbing.command import RESUME, exit_status, parse_command
from terrain.plumbing.errors import LopaBenchError, QueryError
from terrain.plumbing.files import sha256_file
from terrain.plumbing.limits import cell_limit_set
from terrain.plumbing.names import check_name
from terrain.plumbing.text import split_commas
from terrain.query import Query, check_query

if TYPE_CHECKING:
    import pandas as pd

DEFAULT_RUNS = Path("runs")
SET_SEPARATOR = "+"
"""Joins the set names of a several-set run's default folder: ``runs/test+rugged-test``."""
FOLDER_NAME_MAX = 160
"""The longest default folder name (file systems allow 255 bytes)."""
_UNSAFE_IN_FOLDER = re.compile(r"[^A-Za-z0-9.=+_-]")


@dataclass(frozen=True)
class BenchConfig:
    """Everything a benchmark run depends on (the command line's options).

    Arguments:
        maps: a map-set folder or the name of a shipped set; several, comma-separated.
        planners: registry names, in the order tables list them.
        queries: ``"all"``, ids such as ``"case1,case2"``, or a list of ids (in every set); held as
            that text (a list is joined), the form ``--queries`` gives and ``meta.json`` records.
        out: output folder; default ``runs/<set>/`` (``runs/<set1>+<set2>+.../`` for several).
        repeat: timing repeats per (query, planner); rows get repeat 0..repeat-1.
        seed: base seed; each row's planner seed is derived from it and the row's key.
        time_limit: seconds each planner gets per query, enforced by the harness.
        workers: worker processes (each computes one query at a time).
        scheduler: address of a dask scheduler; the jobs then run on that cluster.
        plugins: modules to import first (they register planners).
        params: ``(planner, name, value)`` triples, the ``--param PLANNER.NAME=VALUE`` options.
        figures: draw ``figures/`` (False: tables only).
        figure_queries: ``(map, query)`` pairs (or ``"test_000/q0,test_001/q3"``) whose path, search
            and profile figures are drawn as well as the case queries' (``--figure-queries``); held as
            pairs, each once (a bad ``MAP/QUERY`` text is a one-line error when the config is made).
        retry_time_limits: compute again the stored rows that failed at the time limit
            (``--retry-time-limits``): a stall of a loaded machine is not the planner's answer.
        progress: show a tqdm progress bar on stderr.
        cost_model: the cost model every row is priced with (``--cost-model``, ``--cost``).
        command: the command line, recorded in ``meta.json``.
    """

    maps: str
    planners: tuple[str, ...]
    queries: str | tuple[str, ...] = "all"
    out: Path | None = None
    repeat: int = 1
    seed: int = 0
    time_limit: float = 60.0
    workers: int = 1
    scheduler: str | None = None
    plugins: tuple[str, ...] = ()
    params: tuple[tuple[str, str, str], ...] = ()
    figures: bool = True
    figure_queries: str | tuple[tuple[str, str], ...] = ()
    retry_time_limits: bool = False
    progress: bool = True
    cost_model: CostModel = field(default_factory=PaperCost)
    command: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Hold :attr:`queries` and :attr:`figure_queries` in one form each, whichever was given, so
        that every reader of the config reads that form."""
        if not isinstance(self.queries, str):
            object.__setattr__(self, "queries", ",".join(self.queries))
        if isinstance(self.figure_queries, str):
            pairs = parse_figure_queries(self.figure_queries)
        else:
            pairs = tuple(dict.fromkeys((str(m), str(q)) for m, q in self.figure_queries))
        object.__setattr__(self, "figure_queries", pairs)

    def set_names(self) -> list[str]:
        return split_commas(self.maps)


class BenchInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run: ``done`` of ``total`` pending rows were computed and stored."""

    def __init__(self, done: int, total: int) -> None:
        super().__init__(f"interrupted after {done} of {total} runs; rerun the same command to resume")
        self.done, self.total = done, total


@dataclass(frozen=True)
class PlannedPlanner:
    """A planner of the run: how to build it, and the inputs its rows record."""

    spec: PlannerSpec
    params: dict[str, Any]
    model_files: dict[str, str]
    """model file name -> sha256."""
    source: dict[str, str] = field(default_factory=dict)
    """A plug-in planner's source file name -> sha256 (empty for the project's own planners)."""


@dataclass
class SetRun:
    """One map set's share of a run: where it writes, what is stored there, what is left to do."""

    map_set: MapSet
    out: Path
    store: RunStore
    jobs: list[QueryJob] = field(default_factory=list)
    resumed: int = 0
    selected: list[Query] = field(default_factory=list)
    """The queries the command names (``--queries``): what its tables and figures cover."""

    def __post_init__(self) -> None:
        self.queries = {(q.map, q.query): q for q in self.map_set.queries}
        self._hashes = self.map_set.file_hashes()

    def map_file(self, map_name: str) -> str:
        """The manifest's file name of a map (loading it checks its bytes against the manifest's sha256)."""
        self.map_set.load(map_name)
        return self.map_set.file_of(map_name)

    def inputs_of(
        self, row: RunRow, config: BenchConfig, planner: PlannedPlanner | None = None
    ) -> dict[str, Any]:
        """The present inputs of ``row`` (its fingerprint, :func:`bench.harness.fingerprint.row_inputs`),
        with ``planner``'s parameters and files; without a planner (a row of a planner not in this run),
        only its shared inputs, :data:`bench.harness.fingerprint.SHARED_FIELDS`, are meaningful."""
        query = self.queries[row.map, row.query]
        return row_inputs(
            map_sha256=self._hashes[self.map_file(row.map)],
            start=query.start,
            goal=query.goal,
            seed=config.seed,
            time_limit=config.time_limit,
            cost_model=config.cost_model,
            params=planner.params if planner else {},
            model_files=planner.model_files if planner else {},
            source=planner.source if planner else None,
        )


@dataclass
class RunPlan:
    """What :func:`plan` prepared: the planners, one :class:`SetRun` per set, the held locks."""

    config: BenchConfig
    out: Path
    planners: dict[str, PlannedPlanner]
    sets: list[SetRun]
    locks: list[FolderLock]
    started: str = ""
    client: Any = None
    """The dask client of ``--scheduler``, connected while planning."""

    @property
    def pending(self) -> int:
        return sum(len(job.tasks) for s in self.sets for job in s.jobs)

    def release(self) -> None:
        if self.client is not None:
            self.client.close()
        for lock in self.locks:
            lock.release()


@dataclass(frozen=True)
class RunReport:
    """What a finished run wrote: the root folder and, per set, its folder and row counts."""

    out: Path
    sets: tuple[tuple[str, Path, int, int], ...]
    """``(set name, folder, rows resumed, rows computed)``."""


# ----------------------------------------------------------------------------------- 1. plan


def _planners(config: BenchConfig) -> dict[str, PlannedPlanner]:
    """Build every planner once (unknown names, bad parameters and missing weights fail here)."""
    planned = {}
    for name in config.planners:
        spec = PlannerSpec(name, tuple((n, v) for p, n, v in config.params if p == name))
        try:
            planner = build_planner(spec)
            files = {Path(path).name: sha256_file(path) for path in planner.model_files()}
        except LopaBenchError:
            raise
        except Exception as exc:  # a plug-in's constructor or model file: said in one line
            raise BenchConfigError(f"planner {name!r} cannot be built: {type(exc).__name__}: {exc}") from exc
        params = getattr(planner, "params", {})  # a plug-in whose __init__ skips Planner's has none
        planned[name] = PlannedPlanner(spec, plain(params), files, source_files(type(planner)))
    return planned


def default_out(set_names: Sequence[str], differences: Sequence[str] = ()) -> Path:
    """``runs/<set>`` for one set, ``runs/<set1>+<set2>+...`` for several, each of ``differences``
    (:func:`run_differences`) added after an ``@``: ``runs/test@distance@mu=0.3``.

    So a run whose inputs differ from the defaults gets a folder of its own instead of one that
    holds rows of other inputs (which a resume would refuse); a name longer than
    :data:`FOLDER_NAME_MAX` characters is cut and ends with a digest of the whole.
    """
    name = "".join(
        [SET_SEPARATOR.join(_safe_part(name) for name in set_names), *(f"@{d}" for d in differences)]
    )
    if len(name) > FOLDER_NAME_MAX:
        digest = hashlib.sha256(name.encode()).hexdigest()[:12]
        name = f"{name[: FOLDER_NAME_MAX - len(digest) - 1]}@{digest}"
    return DEFAULT_RUNS / name


def run_differences(config: BenchConfig, changed: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """What sets this run's rows apart from a run of the same sets at the defaults, as the default
    folder names it: the cost model and its changed parameters (``distance``, ``mu=0.3``), every
    planner parameter ``changed`` holds (``astar.weight=2.0``), and a seed, time limit or repeat
    count other than the default (``seed=3``, ``time-limit=5.0``, ``repeat=3``)."""
    model = config.cost_model
    defaults = cost_parameters(model.name) if model.name in available_cost_models() else {}
    parts = [] if model.name == DEFAULT_COST_MODEL else [model.name]
    parts += [
        f"{key}={_shown(value)}"
        for key, value in asdict(model).items()
        if key != "name" and (key not in defaults or defaults[key][0] != value)
    ]
    parts += [
        f"{planner}.{key}={_shown(value)}"
        for planner, params in changed.items()
        for key, value in params.items()
    ]
    plain = BenchConfig(maps="", planners=())
    parts += [
        f"{flag}={_shown(getattr(config, name))}"
        for name, flag in (("seed", "seed"), ("time_limit", "time-limit"), ("repeat", "repeat"))
        if getattr(config, name) != getattr(plain, name)
    ]
    return [_safe_part(part) for part in parts]


def _shown(value: Any) -> str:
    """A value as a folder name shows it: a float in full (``0.3``, ``2.0``), so two values never
    share a name."""
    return repr(value) if isinstance(value, float) else str(value)


def _safe_part(text: str) -> str:
    """``text`` as part of a folder name: characters other than letters, digits and ``.=+-_`` become
    ``_`` and, where any did, a digest of ``text`` follows, so two texts never give one name."""
    safe = _UNSAFE_IN_FOLDER.sub("_", text)
    return safe if safe == text else f"{safe.strip('_')}-{hashlib.sha256(text.encode()).hexdigest()[:8]}"


def set_label(name: str, map_set: MapSet) -> str:
    """How the default folder names a ``--maps`` entry: a DEM file by its file name with its suffix
    (``ridge.tif`` and ``ridge.asc`` are two runs), a set by its name."""
    return Path(name).name if Path(name).is_file() else map_set.name


def _load_sets(config: BenchConfig) -> list[MapSet]:
    names = config.set_names()
    if not names:
        raise BenchConfigError("--maps is empty")
    sets = [_open_set(name, config.seed) for name in names]
    seen: dict[str, str] = {}
    for name, map_set in zip(names, sets, strict=True):
        if map_set.name in seen:
            raise BenchConfigError(
                f"--maps names two sets called {map_set.name!r}: {seen[map_set.name]} and {name}"
            )
        seen[map_set.name] = name
    return sets


def _open_set(name: str, seed: int) -> MapSet:
    """A map set by folder or shipped name, or one DEM file made into a temporary set (said in one line)."""
    path = Path(name)
    if not path.is_file():
        return load_map_set(name)
    keep = f"rename the file, or keep a set of it: python -m terrain.mapsets import {path} --name NAME"
    check_name(path.stem, "map", f"--maps {path} ({keep} --out SET, then --maps SET)", BenchConfigError)
    root = Path(tempfile.mkdtemp(prefix="lopa-bench-")) / path.stem
    atexit.register(shutil.rmtree, root.parent, ignore_errors=True)
    map_set = import_map_set([path], root, seed=seed, pictures=False)
    print(
        f"{path}: a file, not a set; made a temporary map set of it ({len(map_set.queries)} queries, "
        f"seed {seed}; python -m terrain.mapsets import keeps one)",
        file=sys.stderr,
    )
    return map_set


def _check_stored(run: SetRun, planners: dict[str, PlannedPlanner], config: BenchConfig) -> None:
    """Refuse a resume unless every stored row was computed from the present inputs, and with no
    more repeats than ``--repeat`` asks (the tables would count repeats the run says it has not).

    Rows of planners not in this run stay (their planner inputs must agree among themselves);
    their shared inputs (map, query, seed, time limit, cost model) must still be the present ones.
    """
    most = max((row.repeat for row in run.store.rows.values()), default=-1) + 1
    if most > config.repeat:
        raise BenchConfigError(
            f"{run.out}: holds {most} timing repeats per row but --repeat is {config.repeat}; "
            f"rerun with --repeat {most} (or more), or use another --out"
        )
    first_of: dict[str, dict[str, Any]] = {}
    changes = []
    for row in run.store.rows.values():
        if (row.map, row.query) not in run.queries:
            raise BenchConfigError(
                f"{run.out}: holds rows of map {row.map!r} query {row.query!r}, which map set "
                f"{run.map_set.name!r} does not have (results of another set?); use another --out, "
                f"or delete {run.out} to start afresh"
            )
        stored = row.inputs or {}
        where = (row.map, row.query, row.planner)
        if row.planner in planners:
            now = run.inputs_of(row, config, planners[row.planner])
            change = first_change(stored, now, SHARED_FIELDS + PLANNER_FIELDS, where)
        else:
            shared = run.inputs_of(row, config)
            first = first_of.setdefault(row.planner, stored)
            change = first_change(stored, shared, SHARED_FIELDS, where) or first_change(
                stored, first, PLANNER_FIELDS, where
            )
        if change:
            changes.append((row, change))
    if changes:
        row, change = changes[0]
        raise BenchConfigError(
            f"{run.out}: {len(changes)} of {len(run.store)} stored rows were computed from other inputs: "
            f"{change} (first: map {row.map}, query {row.query}, planner {row.planner}); "
            f"use another --out, or delete {run.out} to start afresh"
        )


def _retry_time_limits(run: SetRun, queries: list, config: BenchConfig) -> None:
    """Forget the stored rows of this run's planners and queries that stopped at the time limit,
    so that they are computed again (rows the run does not name stay as they are)."""
    named = {(q.map, q.query) for q in queries}
    stalled = [
        key for key, row in run.store.rows.items()
        if row.error.startswith(TIME_LIMIT) and row.planner in config.planners and key[:2] in named
    ]  # fmt: skip
    dropped = run.store.discard(stalled)
    if dropped:
        rows = "row" if dropped == 1 else "rows"
        print(f"{run.out}: {dropped} {rows} stopped at the time limit; computing them again")


def _jobs(
    run: SetRun, queries: list, planners: dict[str, PlannedPlanner], config: BenchConfig
) -> list[QueryJob]:
    jobs = []
    specs = tuple(p.spec for p in planners.values())
    chosen = set(config.figure_queries)
    for q in queries:
        tasks = tuple(
            (name, repeat)
            for name in config.planners
            for repeat in range(config.repeat)
            if (q.map, q.query, name, repeat) not in run.store
        )
        if tasks:
            jobs.append(
                QueryJob(
                    set_name=run.map_set.name,
                    terrain=run.map_set.load(q.map),
                    map_name=q.map,
                    query=q.query,
                    start=tuple(q.start),
                    goal=tuple(q.goal),
                    tasks=tasks,
                    planners=specs,
                    seed=config.seed,
                    time_limit=config.time_limit,
                    cost_model=config.cost_model,
                    plugins=tuple(config.plugins),
                    keep_figure_data=q.query in CASE_QUERIES or (q.map, q.query) in chosen,
                )
            )
    return jobs


def _check_layout(root: Path, several: bool) -> None:
    """Refuse to write a several-set run over a one-set folder, or the other way round."""
    from bench.report.families import FAMILIES_STEM

    if several and (root / "runs.csv").exists():
        raise BenchConfigError(f"{root}: holds a one-set run (runs.csv); give several sets another --out")
    if not several and (root / f"{FAMILIES_STEM}.csv").exists():
        raise BenchConfigError(
            f"{root}: holds a several-set run (families.csv); use its subfolder {root}/<set> or another --out"
        )


def plan(config: BenchConfig) -> RunPlan:
    """Stage 1: check every input, lock the output folders and read what is stored there.

    Raises a :class:`terrain.plumbing.errors.LopaBenchError` (one line) before any work when something is bad.
    """
    check_values(
        planners=config.planners,
        repeat=config.repeat,
        seed=config.seed,
        workers=config.workers,
        time_limit=config.time_limit,
    )
    parse_params([f"{p}.{n}={v}" for p, n, v in config.params], config.planners)
    if config.out is not None:
        check_out(Path(config.out))
    import_plugins(config.plugins)
    planners = _planners(config)
    sets = _load_sets(config)
    selected = [m.queries_for(config.queries) for m in sets]
    for map_set, queries in zip(sets, selected, strict=True):
        if not queries:
            raise BenchConfigError(
                f"{map_set.root / 'queries.csv'}: lists no queries, so there is nothing to run"
            )
        for name in dict.fromkeys(q.map for q in queries):
            map_set.load(name)  # checks each map file against the manifest before any work
        _check_queries(map_set, queries)
    _check_figure_queries(config, sets, selected)
    if config.out is not None:
        root = Path(config.out)
    else:
        changed = {name: changed_params(name, planned.params) for name, planned in planners.items()}
        labels = [set_label(name, m) for name, m in zip(config.set_names(), sets, strict=True)]
        root = default_out(labels, run_differences(config, changed))
    check_out(root)
    folders = [root] if len(sets) == 1 else [root / m.name for m in sets]
    _check_layout(root, several=len(sets) > 1)
    locks: list[FolderLock] = []
    runs: list[SetRun] = []
    client = connect(config.scheduler) if config.scheduler is not None else None
    try:
        for folder in dict.fromkeys([root, *folders]):
            make_folder(folder)
            locks.append(FolderLock(folder))
        for map_set, folder in zip(sets, folders, strict=True):
            run = SetRun(map_set, folder, RunStore(folder))
            _check_stored(run, planners, config)
            runs.append(run)
        for run, queries in zip(runs, selected, strict=True):  # every set checked: now the work
            if config.retry_time_limits:
                _retry_time_limits(run, queries, config)
            run.resumed = len(run.store)
            run.selected = queries
            run.jobs = _jobs(run, queries, planners, config)
    except BaseException:
        RunPlan(config, root, planners, runs, locks, client=client).release()
        raise
    return RunPlan(config, root, planners, runs, locks, time.strftime("%Y-%m-%dT%H:%M:%S%z"), client)


def _check_figure_queries(config: BenchConfig, sets: list[MapSet], selected: list[list]) -> None:
    """Refuse a ``--figure-queries`` pair that no set of the run has, or that this run does not run,
    and two pairs whose figures would have one file name (``<map>_<query>``)."""
    named: dict[str, str] = {}
    for map_name, query in config.figure_queries:
        stem = query_stem(map_name, query)
        other = named.setdefault(stem, f"{map_name}/{query}")
        if other != f"{map_name}/{query}":
            raise BenchConfigError(
                f"--figure-queries {other} and {map_name}/{query}: their figures would share the name "
                f"{stem}; draw them in two runs"
            )
        item = f"--figure-queries {map_name}/{query}"
        owners = [m for m in sets if any(q.map == map_name and q.query == query for q in m.queries)]
        if not owners:
            where = ", ".join(f"{m.name!r} ({m.root / 'queries.csv'})" for m in sets)
            known = sorted({q.query for m in sets for q in m.queries if q.map == map_name})
            hint = (
                f"its queries on map {map_name!r}: {_some(known)}"
                if known
                else f"no map {map_name!r}; maps: {_some([n for m in sets for n in m.map_names()])}"
            )
            raise BenchConfigError(
                f"{item}: map set{'s' if len(sets) > 1 else ''} {where} "
                f"{'have' if len(sets) > 1 else 'has'} no query {query!r} on map {map_name!r} ({hint})"
            )
        if not any(q.map == map_name and q.query == query for queries in selected for q in queries):
            raise BenchConfigError(
                f"{item}: map set {owners[0].name!r} has it, but --queries "
                f"{config.queries!r} leaves it out; add {query} to --queries"
            )


def _some(names: list[str], most: int = 8) -> str:
    """The first ``most`` names, comma-separated, and how many more."""
    shown = ", ".join(names[:most])
    return shown if len(names) <= most else f"{shown}, ... ({len(names) - most} more)"


def _check_queries(map_set: MapSet, queries: list) -> None:
    """Refuse a query that no planner could run, by the check every planner makes
    (:func:`terrain.query.check_query`); the set's reader checks all but its no-go cells, which it
    cannot see without loading the maps, so a query on a no-go cell is what this finds."""
    for q in queries:
        try:
            check_query(map_set.load(q.map), tuple(q.start), tuple(q.goal))
        except QueryError as exc:
            raise BenchConfigError(f"{map_set.root / 'queries.csv'}: query {q.query!r}: {exc}") from exc


# ----------------------------------------------------------------------------------- 2. compute


def _execute(jobs: list[QueryJob], run_plan: RunPlan):
    """Every row of ``jobs``, each as soon as it is done, computed under the time limit."""
    from bench.harness.isolation import WorkerPool

    if run_plan.client is not None:
        yield from run_on_cluster(run_plan.client, jobs, run_plan.config.workers)
        return
    with WorkerPool(run_plan.config.workers) as pool:
        yield from pool.run(jobs)


def compute(run_plan: RunPlan) -> None:
    """Stage 2: compute every pending row, storing each (with its inputs) the moment it arrives.

    Ctrl-C stops the workers and raises :class:`BenchInterrupted`; the stored rows stay.
    """
    from tqdm import tqdm

    config = run_plan.config
    by_set = {s.map_set.name: s for s in run_plan.sets}
    total = run_plan.pending
    done = 0
    tqdm.monitor_interval = 0  # no monitor thread: workers are forked from this process
    try:
        with tqdm(total=total, desc="bench", unit="run", disable=not config.progress or total == 0) as bar:
            for result in _execute([job for s in run_plan.sets for job in s.jobs], run_plan):
                target = by_set[result.set_name]
                row = result.row
                row.output = result.output
                row.inputs = target.inputs_of(row, config, run_plan.planners[row.planner])
                if result.figure_data:
                    save_figure_data(target.out, row, result.figure_data)
                target.store.append(row)
                done += 1
                bar.update(1)
    except KeyboardInterrupt:
        raise BenchInterrupted(done, total) from None


# ----------------------------------------------------------------------------------- 3. finalize


def _canonical_order(map_set: MapSet, planners: Sequence[str]) -> Callable[[RunRow], tuple]:
    map_order = {name: i for i, name in enumerate(map_set.map_names())}
    query_order = {(q.map, q.query): i for i, q in enumerate(map_set.queries)}
    planner_order = {name: i for i, name in enumerate(planners)}

    def key(row: RunRow) -> tuple:
        return (
            map_order.get(row.map, len(map_order)),
            row.map,
            query_order.get((row.map, row.query), len(query_order)),
            row.query,
            planner_order.get(row.planner, len(planner_order)),
            row.planner,
            row.repeat,
        )

    return key


def _options(config: BenchConfig) -> dict:
    return {
        "maps": config.maps,
        "planners": list(config.planners),
        "queries": config.queries,
        "repeat": config.repeat,
        "seed": config.seed,
        "time_limit": config.time_limit,
        "workers": config.workers,
        "scheduler": config.scheduler,
        "plugins": list(config.plugins),
        "params": [f"{p}.{n}={v}" for p, n, v in config.params],
        "figure_queries": [f"{m}/{q}" for m, q in config.figure_queries],
        "retry_time_limits": config.retry_time_limits,
        "cost_model": asdict(config.cost_model),
    }


def _meta(run_plan: RunPlan, run: SetRun, extra: dict) -> dict:
    """``meta.json`` of one set's folder, its map and planner inputs taken from the stored rows."""
    rows = run.store.rows.values()
    files = {run.map_file(row.map): row.inputs["map_sha256"] for row in rows}
    planners: dict[str, dict[str, Any]] = {}
    for row in rows:
        recorded = {k: row.inputs[k] for k in PLANNER_FIELDS if k in row.inputs}  # source: plug-ins only
        entry = planners.setdefault(row.planner, {**recorded, "rows": 0})
        entry["rows"] += 1
    return build_meta(
        command=list(run_plan.config.command),
        options=_options(run_plan.config),
        map_files=files,
        planners=planners,
        extra={
            "map_set": run.map_set.name,
            "map_set_root": portable_path(run.map_set.root),
            "started": run_plan.started,
            **extra,
        },
    )


REPORT_FILES = {
    "tables": ("summary.*", "paper_vs_ours.*", "case[1-4].*", "*_case[1-4].*"),
    "figures": ("paths_*", "search_*", "profile_*", "ratio_to_optimum.*"),
}
"""The files :func:`write_reports` writes in each folder, as glob patterns: those it did not write
this time are an earlier command's, of planners or queries this one does not name."""


def write_reports(
    out: Path, runs: pd.DataFrame, rows: Mapping, planners: list[str], map_set: MapSet, config: BenchConfig
) -> list[Path]:
    """Tables, summary, paper-vs-ours (the paper's own test set only) and figures of ``runs`` (the
    rows of the command's planners and queries; ``rows``: the stored rows by key, for their paths),
    removing the reports an earlier command left of other planners or queries; returns the files
    written."""
    from bench.report.tables import write_case_tables

    written = write_case_tables(runs, planners, out / "tables")
    written += write_summary(runs, planners, out / "tables", seed=config.seed)
    if is_paper_set(map_set):
        written += write_comparison(runs, planners, out / "tables")
    folders = ["tables"]
    if config.figures:
        own = {(q.map, q.query) for q in map_set.queries}
        chosen = [pair for pair in config.figure_queries if pair in own]
        written += write_figures(out, runs, rows, planners, map_set.load, config.cost_model, chosen)
        folders.append("figures")
    for folder in folders:
        for pattern in REPORT_FILES[folder]:
            for path in (out / folder).glob(pattern):
                if path not in written and path.suffix in {".csv", ".tex", ".md", ".png", ".pdf"}:
                    path.unlink()
    return written


def _command_rows(run: SetRun, config: BenchConfig) -> pd.DataFrame:
    """The stored rows of the command's planners and queries: what its tables and figures cover
    (runs.csv keeps the rows earlier commands stored of other planners or queries)."""
    frame = run.store.frame()
    chosen = {(q.map, q.query) for q in run.selected}
    named = [
        p in config.planners and (m, q) in chosen
        for m, q, p in zip(frame["map"], frame["query"], frame["planner"], strict=True)
    ]
    return frame[named]


def _unsearched(run: SetRun, config: BenchConfig, written: list[Path]) -> list[str]:
    """Why each ``--figure-queries`` pair of this set got no search figure, one line each."""
    from bench.report.figures import FIGURE_DATA_DIR

    fresh = {(job.map_name, job.query, name) for job in run.jobs for name, repeat in job.tasks if repeat == 0}
    notes = []
    for map_name, query in config.figure_queries:
        stem = query_stem(map_name, query)
        if (map_name, query) not in run.queries or run.out / "figures" / f"search_{stem}.png" in written:
            continue
        resumed = [p for p in config.planners if (map_name, query, p) not in fresh]
        why = (
            f"the rows of {', '.join(resumed)} on it were stored by an earlier command whose "
            "--figure-queries did not name it, and only a row computed with it named keeps the cells "
            f"expanded or the tree grown ({FIGURE_DATA_DIR}/); a new --out computes them"
            if resumed
            else f"none of {', '.join(config.planners)} records a search (cells expanded or a tree)"
        )
        notes.append(f"{run.out}: --figure-queries {map_name}/{query}: no search_{stem}.png: {why}")
    return notes


def is_paper_set(map_set: MapSet) -> bool:
    """Whether ``map_set`` is the shipped test set, whose case queries are the paper's Tables III-VI."""
    return Path(map_set.root).resolve() == (SHIPPED_SETS_DIR / "test").resolve()


def finalize(run_plan: RunPlan) -> RunReport:
    """Stage 3: canonical row files, every report, ``meta.json``; the families table for several sets."""
    from bench.report.tables import labelled_methods

    changed = {name: changed_params(name, planned.params) for name, planned in run_plan.planners.items()}
    with labelled_methods(changed):
        return _finalize(run_plan)


def _finalize(run_plan: RunPlan) -> RunReport:
    config = run_plan.config
    report = []
    for run in run_plan.sets:
        run.store.rewrite(_canonical_order(run.map_set, config.planners))
        runs = _command_rows(run, config)
        written = write_reports(run.out, runs, run.store.rows, list(config.planners), run.map_set, config)
        others = len(run.store) - len(runs)
        if others:
            print(
                f"{run.out}: tables{' and figures' if config.figures else ''} cover this command's "
                f"planners and queries; runs.csv keeps {others} more rows of others",
                file=sys.stderr,
            )
        for note in _unsearched(run, config, written) if config.figures else ():
            print(note, file=sys.stderr)
        computed = len(run.store) - run.resumed
        finished = {
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "complete": True,
            "rows_resumed": run.resumed,
            "rows_computed": computed,
            "rows_total": len(run.store),
        }
        write_meta(run.out / "meta.json", _meta(run_plan, run, finished))
        report.append((run.map_set.name, run.out, run.resumed, computed))
    if len(run_plan.sets) > 1:
        from bench.report.families import write_families

        write_families(
            run_plan.out, [(r.map_set.name, _command_rows(r, config)) for r in run_plan.sets],
            list(config.planners), seed=config.seed, figures=config.figures,
        )  # fmt: skip
    return RunReport(run_plan.out, tuple(report))


def execute(config: BenchConfig) -> RunReport:
    """Plan, compute and finalize the run described by ``config``."""
    run_plan = plan(config)
    try:
        for run in run_plan.sets:
            write_meta(run.out / "meta.json", _meta(run_plan, run, {"complete": False}))
        compute(run_plan)
        return finalize(run_plan)
    finally:
        run_plan.release()


def run_benchmark(config: BenchConfig) -> Path:
    """Run (or resume) the benchmark described by ``config``; returns the output folder.

    Raises a :class:`terrain.plumbing.errors.LopaBenchError` before doing any work when an option, a
    planner, a parameter, a plugin, a map set or a query id is bad, or when stored rows in the
    output folder were computed from other inputs.
    """
    return execute(config).out


# ----------------------------------------------------------------------------------- the CLI


OPTIONS_AS_GIVEN = (
    "maps", "queries", "out", "repeat", "seed", "time_limit", "workers", "scheduler", "figure_queries",
    "retry_time_limits",
)  # fmt: skip
"""The :class:`BenchConfig` fields that the option of the same name gives as it is."""


def config_from_args(args: argparse.Namespace, command: Sequence[str]) -> BenchConfig:
    """The :class:`BenchConfig` of parsed command-line arguments (``--param`` values checked)."""
    planners = tuple(split_commas(args.planners))
    import_plugins(args.plugin)  # a plug-in may register the cost model named below
    return BenchConfig(
        **{name: getattr(args, name) for name in OPTIONS_AS_GIVEN},
        planners=planners,
        plugins=tuple(args.plugin),
        params=parse_params(args.param, planners),
        figures=not args.no_figures,
        progress=not args.no_progress,
        cost_model=get_cost_model(args.cost_model, parse_cost_params(args.cost)),
        command=tuple(command),
    )


def print_report(report: RunReport) -> None:
    """The summary table of every set (and the families table), then where everything went."""
    from bench.report.families import FAMILIES_STEM

    for name, folder, _, _ in report.sets:
        print(f"\n{name}: {folder / 'tables' / 'summary.md'}\n")
        print((folder / "tables" / "summary.md").read_text(encoding="utf-8").rstrip())
    families = report.out / f"{FAMILIES_STEM}.md"
    if len(report.sets) > 1 and families.exists():
        print(f"\nfamilies: {families}\n")
        print(families.read_text(encoding="utf-8").rstrip())
    print()
    for name, folder, resumed, computed in report.sets:
        print(f"{name}: {resumed + computed} rows ({resumed} resumed, {computed} computed) in {folder}/")
    print(f"results in {report.out}/")


def describe(name: str, plugins: Sequence[str] = ()) -> None:
    """Print planner ``name``'s parameters (``--describe``; ``lopa-bench describe``), its plug-ins
    imported first."""
    from planners.registry import describe_planner

    import_plugins(plugins)
    print(describe_planner(name))


def describe_costs(plugins: Sequence[str] = ()) -> None:
    """Print every cost model and its parameters (``--describe-cost``; ``lopa-bench describe-cost``)."""
    import_plugins(plugins)
    print(describe_cost_models())


@exit_status(interrupted=RESUME)
def main(argv: Sequence[str] | None = None) -> None:
    """The command line (exit status and error lines: :mod:`terrain.plumbing.command`)."""
    startup.started()
    args, command = parse_command(build_parser(), "bench.run", argv)
    if args.describe:
        describe(args.describe, args.plugin)
        return
    if args.describe_cost:
        describe_costs(args.plugin)
        return
    missing = [flag for flag, value in (("--maps", args.maps), ("--planners", args.planners)) if not value]
    if missing:
        raise BenchConfigError(f"{' and '.join(missing)} required (or --describe PLANNER, --describe-cost)")
    with cell_limit_set(args.max_cells):
        print_report(execute(config_from_args(args, command)))


if __name__ == "__main__":
    sys.exit(main())
