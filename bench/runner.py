"""Compute the benchmark's rows: every planner on every selected query, validated and scored.

The unit of work is one query: its optimum (exact Dijkstra over the whole grid, once) and then
every pending (planner, repeat) on it. Jobs run in-process (``workers=1``), on local processes
(joblib/loky) or on a dask cluster, and give the same paths in every case because a planner's
seed comes from ``--seed`` and the row's (map, query, planner), never from worker order. Repeats
of one planner on one query share that seed: they are timing repeats of the same computation.

Every returned path goes through :func:`terrain.cost.validate_path` and is scored with
:func:`terrain.cost.path_metrics`; anything else a planner does (raise, return None, return an
invalid path, claim a path to an unreachable goal) becomes a failure row whose ``error`` says why.
"""

from __future__ import annotations

import hashlib
import importlib
import math
import traceback
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.records import RunRow
from terrain.cost import CostModel, path_metrics, validate_path
from terrain.errors import InvalidPathError, LopaBenchError
from terrain.maps import TerrainMap
from terrain.moves import Cell

FIGURE_EXTRAS: tuple[str, ...] = ("expanded_cells", "tree")
"""PlanResult extras the case figures draw (search area, RRT tree)."""


class BenchConfigError(LopaBenchError):
    """The benchmark cannot start: bad option, unknown plugin, results of another configuration."""


def import_plugins(modules: Sequence[str]) -> None:
    """Import the user's modules that register planners (``--plugin``), then the built-in planners."""
    for module in modules:
        try:
            importlib.import_module(module)
        except Exception as exc:  # any failure of a user's module is a bad option, said in one line
            raise BenchConfigError(
                f"cannot import plugin module {module!r}: {type(exc).__name__}: {exc}"
            ) from exc
    importlib.import_module("planners")


def row_seed(seed: int, map_name: str, query: str, planner: str) -> int:
    """The planner's seed for a row: a hash of ``--seed`` and the row's key, in ``[0, 2**31)``."""
    digest = hashlib.sha256(f"{seed}\x1f{map_name}\x1f{query}\x1f{planner}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF


@dataclass(frozen=True)
class QueryJob:
    """One query and the (planner, repeat) pairs still to compute on it; picklable for workers."""

    terrain: TerrainMap
    map_name: str
    query: str
    start: Cell
    goal: Cell
    tasks: tuple[tuple[str, int], ...]
    seed: int
    time_limit: float
    cost_model: CostModel
    plugins: tuple[str, ...] = ()
    keep_figure_data: bool = False


@dataclass
class RowResult:
    """A computed row, and (for case figures, repeat 0) the planner's extras worth drawing."""

    row: RunRow
    figure_data: dict[str, np.ndarray] = field(default_factory=dict)


def query_optimum(terrain: TerrainMap, start: Cell, goal: Cell, model: CostModel) -> float | None:
    """The exact least Cost from ``start`` to ``goal``, or ``None`` when no valid path reaches it."""
    from terrain.graph import cost_to_go

    value = float(cost_to_go(terrain, goal, model)[tuple(start)])
    return value if math.isfinite(value) else None


def _one_line(text: str) -> str:
    return " ".join(str(text).split()) or "no reason given"


def _check_integral(path: Any) -> None:
    """InvalidPathError if a cell is not a whole number (the validator would truncate 1.5 to 1)."""
    cells = np.asarray(path)
    if cells.dtype.kind == "f" and not np.array_equal(cells, np.round(cells)):
        raise InvalidPathError(
            "path has non-integer cells; a continuous path must be converted to grid cells"
        )
    if cells.dtype.kind not in "iuf" and cells.size:
        raise InvalidPathError(f"path cells are {cells.dtype}, not integers")


def score_result(job: QueryJob, planner: str, repeat: int, result: Any, optimum: float | None) -> RowResult:
    """Turn what a planner returned into a row: validated and scored, or a failure with its reason."""
    from planners.base import PlanResult

    base = {"map": job.map_name, "query": job.query, "planner": planner, "repeat": repeat, "optimum": optimum}
    if not isinstance(result, PlanResult):
        return RowResult(
            RunRow(success=False, error=f"planner returned {type(result).__name__}, not a PlanResult", **base)
        )
    base["time_s"] = float(result.time_s)
    base["expanded"] = None if result.expanded is None else int(result.expanded)
    if result.path is None:
        return RowResult(RunRow(success=False, error=_one_line(result.error or "no path found"), **base))
    try:
        _check_integral(result.path)
        validate_path(job.terrain, result.path, job.start, job.goal, job.cost_model)
    except (InvalidPathError, TypeError, ValueError, IndexError) as exc:  # a non-path is invalid too
        return RowResult(RunRow(success=False, error=_one_line(f"invalid path: {exc}"), **base))
    path = [[int(r), int(c)] for r, c in np.asarray(result.path, dtype=np.int64)]
    if optimum is None:
        error = "planner claims a path to a goal that no valid path reaches (bug in the planner or validator)"
        return RowResult(RunRow(success=False, error=error, **base))
    metrics = path_metrics(job.terrain, path, job.cost_model)
    row = RunRow(
        success=True,
        energy_kj=metrics.energy_kj,
        distance_m=metrics.distance_m,
        sum=metrics.sum,
        cost=metrics.cost,
        ratio=metrics.cost / optimum if optimum > 0 else None,
        steps=metrics.steps,
        path=path,
        **base,
    )
    figure_data = {}
    if job.keep_figure_data and repeat == 0:
        for name in FIGURE_EXTRAS:
            if name in result.extras and result.extras[name] is not None:
                figure_data[name] = np.asarray(result.extras[name])
    return RowResult(row, figure_data)


def run_query_job(job: QueryJob) -> list[RowResult]:
    """Compute every pending row of one query (in a worker or in-process)."""
    from planners.base import PlanOptions
    from planners.registry import get_planner

    import_plugins(job.plugins)
    optimum = query_optimum(job.terrain, job.start, job.goal, job.cost_model)
    results = []
    built: dict[str, Any] = {}
    for planner_name, repeat in job.tasks:
        options = PlanOptions(
            seed=row_seed(job.seed, job.map_name, job.query, planner_name),
            time_limit=job.time_limit,
            cost_model=job.cost_model,
        )
        try:
            if planner_name not in built:
                built[planner_name] = get_planner(planner_name)
            result = built[planner_name].run(job.terrain, job.start, job.goal, options)
        except Exception as exc:  # a planner's bug is a failure row, the run goes on
            where = traceback.extract_tb(exc.__traceback__)[-1]
            reason = (
                f"planner raised {type(exc).__name__}: {exc} (at {Path(where.filename).name}:{where.lineno})"
            )
            base = {"map": job.map_name, "query": job.query, "planner": planner_name, "repeat": repeat}
            results.append(RowResult(RunRow(success=False, optimum=optimum, error=_one_line(reason), **base)))
            continue
        results.append(score_result(job, planner_name, repeat, result, optimum))
    return results


def execute_jobs(jobs: Sequence[QueryJob], workers: int, scheduler: str | None) -> Iterator[list[RowResult]]:
    """Run ``jobs`` and yield each one's rows as soon as it is done (in completion order).

    ``workers == 1`` without a scheduler runs in this process (planners registered at run time,
    e.g. in a test, are then visible); otherwise joblib runs them on ``workers`` loky processes,
    or on the dask cluster at ``scheduler`` (``joblib.parallel_config(backend="dask")``).
    """
    if workers == 1 and scheduler is None:
        for job in jobs:
            yield run_query_job(job)
        return
    import joblib

    if scheduler is None:
        parallel = joblib.Parallel(n_jobs=workers, return_as="generator_unordered", batch_size=1)
        yield from parallel(joblib.delayed(run_query_job)(job) for job in jobs)
        return
    try:
        from distributed import Client
    except ImportError as exc:
        raise BenchConfigError(
            "--scheduler needs dask.distributed (pip install 'lopa-bench[cluster]')"
        ) from exc
    try:
        client = Client(scheduler, timeout="30s")
    except (OSError, TimeoutError) as exc:
        raise BenchConfigError(f"cannot reach the dask scheduler at {scheduler!r}: {exc}") from exc
    with client, joblib.parallel_config(backend="dask", n_jobs=workers):
        parallel = joblib.Parallel(return_as="generator_unordered", batch_size=1)
        yield from parallel(joblib.delayed(run_query_job)(job) for job in jobs)
