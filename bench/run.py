"""``python -m bench.run``: run planners on a map set and write contract section 5's results.

Also callable as a function: ``run_benchmark(BenchConfig(maps="test", planners=("astar",)))``
returns the output folder. What it does, in order:

1. check everything that can be checked before any work (options, ``--plugin`` modules, every
   planner name and its weights, the map set and the query ids) and stop at once if one is bad;
2. open the output folder and read what an earlier run computed there (a rerun resumes: rows
   already in ``runs.csv`` are not recomputed);
3. compute the pending rows query by query (see :mod:`bench.runner`), appending each to
   ``runs.csv`` / ``paths.jsonl`` as it arrives, with a progress bar;
4. rewrite both files in a canonical order and redraw every table and figure from them.

Results computed with another seed or cost model are never mixed in: a resume with different
ones stops with an error that names the folder.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from bench.figures import save_figure_data, write_figures
from bench.meta import build_meta, portable_path, read_meta, write_meta
from bench.paper import write_comparison
from bench.records import RunRow, RunStore
from bench.runner import BenchConfigError, QueryJob, execute_jobs, import_plugins
from bench.summary import write_summary
from bench.tables import CASE_QUERIES, write_case_tables
from terrain.cost import CostModel
from terrain.errors import LopaBenchError

DEFAULT_RESULTS = Path("results")


@dataclass(frozen=True)
class BenchConfig:
    """Everything a benchmark run depends on (the command line's options).

    Arguments:
        maps: a map-set folder, or the name of a shipped set (``train``, ``val``, ``test``).
        planners: registry names, in the order tables list them.
        queries: ``"all"``, ids such as ``"case1,case2"``, or a list of ids.
        out: output folder; default ``results/<map set name>/``.
        repeat: timing repeats per (query, planner); rows get repeat 0..repeat-1.
        seed: base seed; each row's planner seed is derived from it and the row's key.
        time_limit: seconds each planner gets per query.
        workers: parallel jobs (one job = one query); 1 runs in this process.
        scheduler: address of a dask scheduler; the jobs then run on that cluster.
        plugins: modules to import first (they register planners).
        figures: draw ``figures/`` (False: tables only).
        progress: show a tqdm progress bar on stderr.
        cost_model: the shared cost model's parameters.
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
    figures: bool = True
    progress: bool = True
    cost_model: CostModel = field(default_factory=CostModel)
    command: tuple[str, ...] = ()


def _check_options(config: BenchConfig) -> None:
    if not config.planners:
        raise BenchConfigError("--planners is empty")
    if len(set(config.planners)) != len(config.planners):
        raise BenchConfigError(f"--planners names a planner twice: {','.join(config.planners)}")
    if config.repeat < 1:
        raise BenchConfigError(f"--repeat must be >= 1, got {config.repeat}")
    if config.workers < 1:
        raise BenchConfigError(f"--workers must be >= 1, got {config.workers}")
    if not config.time_limit > 0:
        raise BenchConfigError(f"--time-limit must be > 0 seconds, got {config.time_limit}")


def _model_files(planners: Sequence[str]) -> dict[str, list[Path]]:
    """Build each planner once (unknown names and missing weights fail here) and list its model files."""
    from planners.registry import get_planner

    return {name: list(get_planner(name).model_files()) for name in planners}


def _check_resume(out: Path, config: BenchConfig) -> None:
    """Refuse to mix rows computed with another seed or cost model into this folder's results."""
    previous = read_meta(out / "meta.json")
    if previous is None:
        return
    options = previous.get("options", {})
    for key, now in (("seed", config.seed), ("cost_model", asdict(config.cost_model))):
        if key in options and options[key] != now:
            raise BenchConfigError(
                f"{out}: results there were computed with {key} {options[key]}, not {now}; "
                "use another --out or delete the folder"
            )


def _options(config: BenchConfig) -> dict:
    return {
        "maps": config.maps,
        "planners": list(config.planners),
        "queries": config.queries if isinstance(config.queries, str) else list(config.queries),
        "repeat": config.repeat,
        "seed": config.seed,
        "time_limit": config.time_limit,
        "workers": config.workers,
        "scheduler": config.scheduler,
        "plugins": list(config.plugins),
        "cost_model": asdict(config.cost_model),
    }


def run_benchmark(config: BenchConfig) -> Path:
    """Run (or resume) the benchmark described by ``config``; returns the output folder.

    Raises a :class:`terrain.errors.LopaBenchError` before doing any work when an option, a
    planner name, a plugin, the map set or a query id is bad.
    """
    from terrain.mapsets import load_map_set

    _check_options(config)
    import_plugins(config.plugins)
    model_files = _model_files(config.planners)
    map_set = load_map_set(config.maps)
    queries = map_set.queries_for(config.queries if isinstance(config.queries, str) else list(config.queries))
    out = Path(config.out) if config.out is not None else DEFAULT_RESULTS / map_set.name
    out.mkdir(parents=True, exist_ok=True)
    _check_resume(out, config)
    store = RunStore(out)
    resumed = len(store)

    used_files = {Path(map_set.load(name).source).name for name in {q.map for q in queries}}
    map_files = {file: digest for file, digest in map_set.file_hashes().items() if file in used_files}

    def meta(extra: dict) -> dict:
        return build_meta(
            command=list(config.command),
            options=_options(config),
            map_files=map_files,
            model_files=model_files,
            extra={"map_set": map_set.name, "map_set_root": portable_path(map_set.root), **extra},
        )

    started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    write_meta(out / "meta.json", meta({"started": started, "complete": False}))

    jobs = []
    for q in queries:
        tasks = tuple(
            (planner, repeat)
            for planner in config.planners
            for repeat in range(config.repeat)
            if (q.map, q.query, planner, repeat) not in store
        )
        if tasks:
            jobs.append(
                QueryJob(
                    terrain=map_set.load(q.map),
                    map_name=q.map,
                    query=q.query,
                    start=tuple(q.start),
                    goal=tuple(q.goal),
                    tasks=tasks,
                    seed=config.seed,
                    time_limit=config.time_limit,
                    cost_model=config.cost_model,
                    plugins=tuple(config.plugins),
                    keep_figure_data=q.query in CASE_QUERIES,
                )
            )
    _compute(jobs, store, out, config)

    map_order = {name: i for i, name in enumerate(map_set.map_names())}
    query_order = {(q.map, q.query): i for i, q in enumerate(map_set.queries)}
    planner_order = {name: i for i, name in enumerate(config.planners)}

    def canonical(row: RunRow) -> tuple:
        return (
            map_order.get(row.map, len(map_order)),
            row.map,
            query_order.get((row.map, row.query), len(query_order)),
            row.query,
            planner_order.get(row.planner, len(planner_order)),
            row.planner,
            row.repeat,
        )

    store.rewrite(canonical)
    planners = list(config.planners) + sorted({r.planner for r in store.rows.values()} - set(config.planners))
    write_reports(out, store, planners, map_set, config)
    computed = len(store) - resumed
    write_meta(
        out / "meta.json",
        meta({"started": started, "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "complete": True,
              "rows_resumed": resumed, "rows_computed": computed, "rows_total": len(store)}),
    )  # fmt: skip
    return out


def _compute(jobs: list[QueryJob], store: RunStore, out: Path, config: BenchConfig) -> None:
    """Run the jobs, storing every row (and its figure sidecar) the moment its query is done."""
    from tqdm import tqdm

    total = sum(len(job.tasks) for job in jobs)
    with tqdm(total=total, desc="bench", unit="run", disable=not config.progress or total == 0) as bar:
        for results in execute_jobs(jobs, config.workers, config.scheduler):
            for result in results:
                if result.figure_data:
                    save_figure_data(out, result.row, result.figure_data)
                store.append(result.row)
                bar.update(1)


def write_reports(out: Path, store: RunStore, planners: list[str], map_set, config: BenchConfig) -> None:
    """Tables, summary, paper-vs-ours and (unless ``--no-figures``) figures, all from the stored rows."""
    runs = store.frame()
    write_case_tables(runs, planners, out / "tables")
    write_summary(runs, planners, out / "tables", seed=config.seed)
    write_comparison(runs, planners, out / "tables")
    if config.figures:
        write_figures(out, runs, store.rows, planners, map_set.load, config.cost_model)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bench.run",
        description="Run global path planners on a map set; write runs.csv, paths.jsonl, tables/, "
        "figures/ and meta.json (contract section 5). A rerun with the same --out resumes.",
    )
    parser.add_argument("--maps", required=True, help="map-set folder, or a shipped set: train, val, test")
    parser.add_argument(
        "--planners", required=True, help="comma-separated planner names, e.g. lopa,astar,h3dm,rrt"
    )
    parser.add_argument("--queries", default="all", help="'all' or comma-separated query ids (default: all)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: results/<map set>/)")
    parser.add_argument(
        "--repeat", type=int, default=1, help="timing repeats per query and planner (default 1)"
    )
    parser.add_argument("--seed", type=int, default=0, help="base seed of the planners' seeds (default 0)")
    parser.add_argument(
        "--time-limit", type=float, default=60.0, help="seconds per planner and query (default 60)"
    )
    parser.add_argument(
        "--workers", type=int, default=1, help="parallel jobs, one query each (default 1: in this process)"
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="dask scheduler address: run the jobs on that cluster",
    )
    parser.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="import MODULE first (it registers planners); repeatable",
    )
    parser.add_argument("--no-figures", action="store_true", help="write tables but no figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def config_from_args(args: argparse.Namespace, command: Sequence[str]) -> BenchConfig:
    """The :class:`BenchConfig` of parsed command-line arguments."""
    return BenchConfig(
        maps=args.maps,
        planners=tuple(p.strip() for p in args.planners.split(",") if p.strip()),
        queries=args.queries,
        out=args.out,
        repeat=args.repeat,
        seed=args.seed,
        time_limit=args.time_limit,
        workers=args.workers,
        scheduler=args.scheduler,
        plugins=tuple(args.plugin),
        figures=not args.no_figures,
        progress=not args.no_progress,
        command=tuple(command),
    )


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; bad input prints one ``error: ...`` line to stderr and returns 2."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        out = run_benchmark(config_from_args(args, ["python", "-m", "bench.run", *argv]))
    except LopaBenchError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(f"results in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
