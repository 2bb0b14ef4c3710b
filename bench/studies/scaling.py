"""``python -m bench.studies.scaling``: how each planner's set-up, query time and memory grow with the map.

It drives the harness itself (:func:`bench.run.execute`: the same workers, time limits,
fingerprints, warm-up, repeats and resume) on maps of growing side, keeping the rows in
``runs/scaling/`` (git-ignored; a rerun resumes there). The maps are the ``large`` family's
(:func:`terrain.mapsets.families.large_map`) on ``--sides`` (default 250, 500, 1000, 2000, 4000,
8000) with ``--queries`` long queries each (default 5), generated on first use, one map set per
side, into ``--map-dir`` (default ``runs/scaling_maps/``; the sides ``large-test`` has are its maps,
its queries the first three); ``--maps`` runs on a map set instead.

Each (side, planner) is a pass of its own (``runs/scaling/large_<side>/``, a harness run with
fresh workers), so a row's ``peak_rss_mb`` (the worker's peak resident memory, contract section
5.1) is that of a worker that held one map and ran its exact optima and one planner: the memory
of that planner on that side, with what the worker shares with the study's process, which builds
every planner before the first pass (libraries, weights: the same start for every worker, recorded
as ``scaling_baseline_rss_mb`` in ``meta.json``). With ``--maps`` each planner is one pass over
the whole set, and its memory is the worker's over every map up to the row. A planner whose cost
on large maps is out of reach (:data:`SIDE_LIMITS`: its largest side and why) is not run above it,
and the memory table and ``meta.json`` say so;
``--every-side`` runs it all the same. Repeats above :data:`FEW_REPEATS_ABOVE` cells are
``--large-repeat`` (default 1). With these defaults and ``--workers 2`` (what ``make scaling``
runs; the default is 1) the study was estimated at about 30 minutes (2026-12-22, from one measured
query of each planner at 2000, 4000 and 8000 cells and a measured run of the 250 and 500 sides),
maps generated on first use included. ``learned-astar`` runs on every side since its network
computes on tiles and its search prices lazily (2026-12-22; it stopped at 2000 before, past 6 GB a
worker at 4000): one query took 33 s at 4000 cells and 145 s at 8000, nearly all of it the
network, with 1.19 and 3.04 GB peak (one worker, the machine loaded by two trainings), so its two
sides add about 25 minutes of worker time (3 repeats at 4000, 1 at 8000, each worker's warm-up).

It writes into ``--out`` (default ``results/scaling/``):

- ``scaling.csv``: ``planner, side, map, query, success, ratio, time_s, setup_s, expanded,
  peak_rss_mb``, one line per query (times: the median over its repeats; memory: the largest over
  them; ``side`` is ``sqrt(rows * cols)``);
- ``scaling_fit.csv`` / ``.md`` / ``.tex``: per planner and clock (``query``: ``time_s``; ``setup``:
  ``setup_s``; ``total``: their sum, a map set up for one query), the growth exponent ``k`` of
  ``time ~ side**k`` (least squares on log time against log side over the successful queries)
  with a 95% bootstrap interval (queries resampled within each side, seeded), and where LOPA's
  fitted line crosses A*'s, for the query time and for set-up plus query;
- ``scaling_memory.csv`` / ``.md`` / ``.tex``: per planner and side, the worker's peak resident
  memory (the largest over the side's rows), and the sides a planner was not run on;
- ``scaling.png`` (and ``.pdf``): query time, set-up plus query time and peak memory against side,
  log-log, one colour per planner, fitted lines dashed, failures crossed;
- ``meta.json``: the last pass's harness record (inputs, versions, CPU, timing protocol) with the
  study's planners and every pass (side, planner, repeats, rows) in ``scaling_passes``.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import shutil
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from bench.harness.records import MEMORY_COLUMN, RUN_COLUMNS
from bench.report.tables import Table, csv_cell, display_name, write_table
from terrain.plumbing.command import RESUME, OneLineParser, exit_status, parse_command
from terrain.plumbing.files import atomic_write_text, csv_text, save_figure
from terrain.plumbing.text import split_commas

if TYPE_CHECKING:
    from matplotlib.figure import Figure


PLANNERS: tuple[str, ...] = ("dijkstra", "astar", "h3dm", "rrt", "lopa", "learned-astar")
SIDES: tuple[int, ...] = (250, 500, 1000, 2000, 4000, 8000)
QUERIES_PER_SIDE = 5
REPEATS = 3
FEW_REPEATS_ABOVE = 4000
"""Sides above this get ``--large-repeat`` timing repeats (default :data:`LARGE_REPEATS`)."""
LARGE_REPEATS = 1
SIDE_LIMITS: dict[str, tuple[int, str]] = {
    "dijkstra": (
        2000,
        "it settles every cell nearer the goal than the start (10.8 million at 4000 cells a side: 56 s "
        "a query, measured), so 4000 and 8000 would take most of the study's time; every row's "
        "optimum is the exact oracle's all the same",
    ),
    "rrt": (
        2000,
        "its set-up prices every move of the map: at 4000 cells a side one query took 44 s of set-up, "
        "102 s of query and 13.1 GB (measured)",
    ),
}
"""Planners not run above a side by default: ``planner -> (largest side, why)`` (``--every-side``
runs them everywhere)."""
CLOCKS: dict[str, str] = {"query": "time_s", "setup": "setup_s", "total": "total_s"}
"""The fitted clocks and their columns (``total_s = setup_s + time_s``)."""
BOOTSTRAP_RESAMPLES = 1000
SCALING_COLUMNS: tuple[str, ...] = (
    "planner",
    "side",
    "map",
    "query",
    "success",
    *RUN_COLUMNS[RUN_COLUMNS.index("ratio") : RUN_COLUMNS.index("expanded") + 1],
    MEMORY_COLUMN,
)
"""``scaling.csv``'s columns: a query's planner, map side, map, id and success, then its ratio, times
(``network_s``: the part of ``time_s`` a planner's network took, empty for planners without one) and
expansions as ``runs.csv`` names and orders them (:data:`bench.harness.records.RUN_COLUMNS`), and the
worker's peak memory."""


@dataclass(frozen=True)
class Growth:
    """A planner's fitted ``seconds = exp(intercept) * side ** exponent`` of one clock over ``rows`` queries.

    ``low``/``high``: the exponent's 95% bootstrap interval (NaN when not computed).
    """

    planner: str
    exponent: float
    intercept: float
    rows: int
    sides: int
    clock: str = "query"
    low: float = math.nan
    high: float = math.nan

    def time_at(self, side: float) -> float:
        return math.exp(self.intercept) * side**self.exponent


def scaling_rows(runs: pd.DataFrame, sides: dict[str, float]) -> pd.DataFrame:
    """One line per (planner, query): the median times over its repeats and the largest peak memory
    (empty for rows written before the harness measured it), with the map's side."""
    keys = ["planner", "map", "query"]
    first = runs.sort_values("repeat", kind="stable").drop_duplicates(keys)  # repeat 0's row, whole
    clocks = ["time_s", "setup_s", "network_s"]
    times = runs.groupby(keys, as_index=False)[clocks].median()
    memory = runs.groupby(keys, as_index=False)[MEMORY_COLUMN].max()
    table = first.drop(columns=[*clocks, MEMORY_COLUMN]).merge(times, on=keys)
    table = table.merge(memory, on=keys)
    table = table.assign(side=table["map"].map(sides), expanded=table["expanded"].astype("Int64"))
    table = table[list(SCALING_COLUMNS)]
    return table.sort_values(["planner", "side", "map", "query"], kind="stable").reset_index(drop=True)


def _log_fit(sides: np.ndarray, seconds: np.ndarray) -> tuple[float, float]:
    slope, intercept = np.polyfit(np.log(sides), np.log(seconds), 1)
    return float(slope), float(intercept)


def fit_growth(table: pd.DataFrame, planner: str, clock: str = "query", seed: int = 0) -> Growth | None:
    """The least-squares growth of ``planner``'s ``clock`` with the side, with a bootstrap interval
    on the exponent (queries resampled within each side); None with fewer than two sides."""
    column = CLOCKS[clock]
    mine = table[(table["planner"] == planner) & table["success"]]
    if column == "total_s":
        mine = mine.assign(total_s=mine["setup_s"] + mine["time_s"])
    ok = mine[mine[column] > 0]
    if ok["side"].nunique() < 2:
        return None
    sides, seconds = ok["side"].to_numpy(float), ok[column].to_numpy(float)
    exponent, intercept = _log_fit(sides, seconds)
    rng = np.random.default_rng(seed)
    groups = [np.flatnonzero(sides == side) for side in np.unique(sides)]
    draws = []
    for _ in range(BOOTSTRAP_RESAMPLES):
        picked = np.concatenate([rng.choice(group, size=len(group)) for group in groups])
        draws.append(_log_fit(sides[picked], seconds[picked])[0])
    low, high = np.quantile(draws, [0.025, 0.975])
    return Growth(planner, exponent, intercept, len(ok), len(groups), clock, float(low), float(high))


def crossing_side(a: Growth, b: Growth) -> float | None:
    """The side where the two fitted lines meet, or None if they are parallel."""
    if math.isclose(a.exponent, b.exponent):
        return None
    return math.exp((b.intercept - a.intercept) / (a.exponent - b.exponent))


def crossing_note(fits: list[Growth], clock: str, measured: tuple[float, float]) -> str:
    """Where LOPA's fitted ``clock`` line crosses A*'s, in one sentence ("" without both)."""
    by_name = {f.planner: f for f in fits if f.clock == clock}
    if "lopa" not in by_name or "astar" not in by_name:
        return ""
    what = "query time" if clock == "query" else "set-up plus query time"
    side = crossing_side(by_name["lopa"], by_name["astar"])
    if side is None:
        return f" LOPA's and A*'s fitted {what} grow alike and do not cross."
    where = "inside" if measured[0] <= side <= measured[1] else "outside"
    return f" LOPA's fitted {what} crosses A*'s at a side of {side:.0f} cells ({where} the range)."


def fit_table(fits: list[Growth], measured: tuple[float, float]) -> Table:
    cells = [
        [
            display_name(f.planner),
            f.clock,
            f"{f.exponent:.2f}",
            f"[{f.low:.2f}, {f.high:.2f}]",
            str(f.rows),
            str(f.sides),
        ]
        for f in fits
    ]
    raw = [[f.planner, f.clock, f.exponent, f.low, f.high, f.intercept, f.rows, f.sides] for f in fits]
    note = (
        "Exponent k of seconds ~ side^k, least squares on log time against log side over the successful "
        "queries, with a 95% bootstrap interval (queries resampled within each side); clocks: query "
        "(time_s), setup (setup_s, the planner's per-map set-up), total (set-up plus one query); "
        f"sides measured: {measured[0]:g} to {measured[1]:g} cells."
    )
    note += crossing_note(fits, "query", measured) + crossing_note(fits, "total", measured)
    return Table(
        ("Method", "Clock", "Growth exponent", "95% CI", "Queries", "Sides"),
        cells,
        (
            "planner",
            "clock",
            "exponent",
            "exponent_ci_low",
            "exponent_ci_high",
            "log_intercept",
            "rows",
            "sides",
        ),
        raw,
        "llrlrr",
        title="Time against map side",
        note=note,
    )


def memory_table(table: pd.DataFrame, planners: Sequence[str], skipped: dict[str, tuple[int, str]]) -> Table:
    """Per planner (rows) and side (columns): the peak resident memory of its worker, MB, the largest
    over the side's rows (``scaling.csv``'s ``peak_rss_mb``); ``-`` where it was not run, with why."""
    sides = sorted(table["side"].unique())
    peak = table.groupby(["planner", "side"])[MEMORY_COLUMN].max()
    cells, raw = [], []
    for planner in planners:
        values = [peak.get((planner, side), math.nan) for side in sides]
        cells.append([display_name(planner), *("-" if math.isnan(v) else f"{v:.0f}" for v in values)])
        raw.append([planner, *values])
    note = (
        "Peak resident memory (MB) of the worker that ran the planner on the side's maps: its exact "
        "optima and that planner, with the pages it shares with the study's process (libraries and "
        "every planner built, the same for every worker); the largest over the side's rows."
    )
    for planner in [p for p in planners if p in skipped]:  # in the table's order, however stored
        side, reason = skipped[planner]
        note += f" {display_name(planner)} is not run above {side} cells a side: {reason}."
    return Table(
        ("Method", *(f"{side:g}" for side in sides)),
        cells,
        ("planner", *(f"side_{side:g}" for side in sides)),
        raw,
        "l" + "r" * len(sides),
        title="Peak memory against map side",
        note=note,
    )


def draw_scaling(table: pd.DataFrame, fits: dict[tuple[str, str], Growth], planners: list[str]) -> Figure:
    """Log-log query time, set-up plus query time and peak memory against side per planner."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullLocator

    from bench.report.figures import planner_colours

    colours = planner_colours(planners)
    table = table.assign(total_s=table["setup_s"].fillna(0.0) + table["time_s"])
    fig, axes = plt.subplots(1, 3, figsize=(17.0, 4.8))
    measured = sorted(table["side"].unique())
    panels = ((axes[0], "query", "query time"), (axes[1], "total", "set-up + query time"))
    for ax, clock, title in panels:
        column = CLOCKS[clock]
        for planner in planners:
            mine = table[(table["planner"] == planner) & (table[column] > 0)]
            ok, failed = mine[mine["success"]], mine[~mine["success"]]
            fit = fits.get((planner, clock))
            label = display_name(planner) + (f" (k = {fit.exponent:.2f})" if fit else "")
            ax.scatter(ok["side"], ok[column], s=14, color=colours[planner], alpha=0.7, label=label)
            ax.scatter(failed["side"], failed[column], s=30, color=colours[planner], marker="x")
            if fit and len(mine):
                sides = np.geomspace(mine["side"].min(), mine["side"].max(), 20)
                ax.plot(sides, [fit.time_at(s) for s in sides], "--", color=colours[planner], linewidth=1)
        failures = int((~table["success"]).sum())
        marked = f" (x: {failures} failed)" if failures else ""
        ax.set_title(f"{title} against map size{marked}")
        ax.set_ylabel("seconds per query")
    memory = table.groupby(["planner", "side"], as_index=False)[MEMORY_COLUMN].max().dropna()
    for planner in planners:
        mine = memory[memory["planner"] == planner]
        label = display_name(planner)
        axes[2].plot(mine["side"], mine[MEMORY_COLUMN], "o-", color=colours[planner], label=label)
    axes[2].set_title("peak memory of the worker against map size")
    axes[2].set_ylabel("peak resident memory (MB)")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xticks(measured, [f"{side:g}" for side in measured])
        ax.set_xlabel("map side (cells)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


SETUP_FLOOR_S = 1e-4
"""A planner whose median ``setup_s`` is below this has no per-map set-up, only timer noise."""


def growth_fits(table: pd.DataFrame, planners: Sequence[str], seed: int = 0) -> dict[tuple[str, str], Growth]:
    """Every planner's growth of each clock of ``table`` (``scaling.csv``'s rows) with the side,
    keyed ``(planner, clock)``; a planner whose rows show no per-map set-up (median ``setup_s``
    under :data:`SETUP_FLOOR_S`: the lazy searches, the learned planners) has only timer noise in
    ``setup_s``, so nothing is fitted there. Read from the rows, not the code, so that a study's
    committed rows are fitted as they were measured."""
    with_setup = {
        p for p in planners if table.loc[table["planner"] == p, "setup_s"].median() >= SETUP_FLOOR_S
    }
    return {
        (p, clock): f
        for p in planners
        for clock in CLOCKS
        if (clock != "setup" or p in with_setup) and (f := fit_growth(table, p, clock, seed)) is not None
    }


def measured_sides(table: pd.DataFrame) -> tuple[float, float]:
    """The least and greatest map side of ``table`` (0, 0 when it is empty)."""
    return (float(table["side"].min()), float(table["side"].max())) if len(table) else (0.0, 0.0)


def write_scaling(
    run_folders: Sequence[Path],
    out: Path,
    sides: dict[str, float],
    planners: list[str],
    meta: dict,
    skipped: dict[str, tuple[int, str]],
    seed: int = 0,
) -> list[Path]:
    """``scaling.csv``, the fit and memory tables, ``scaling.png`` and ``meta.json`` in ``out``, from
    the rows in ``run_folders`` (``sides``: each map's side, from its manifest)."""
    from bench.harness.meta import write_meta
    from bench.harness.records import RunStore

    runs = pd.concat([RunStore(folder, read_only=True).frame() for folder in run_folders], ignore_index=True)
    table = scaling_rows(runs[runs["planner"].isin(planners)], sides)
    cells = [[csv_cell(v) for v in row] for row in table.itertuples(index=False)]
    written = [atomic_write_text(out / "scaling.csv", csv_text(SCALING_COLUMNS, cells))]
    fits = growth_fits(table, planners, seed)
    written += write_table(out, "scaling_fit", fit_table(list(fits.values()), measured_sides(table)))
    written += write_table(out, "scaling_memory", memory_table(table, planners, skipped))
    written += save_figure(draw_scaling(table, fits, planners), out / "scaling.png")
    return [*written, write_meta(out / "meta.json", meta)]


STUDY_FILE = "study.json"
"""In each side's map set of ``--map-dir``: the side, seed index and queries it was made for (another
choice remakes it)."""


def side_index(side: int) -> int:
    """The ``large`` family's seed index of a side's map: its place in :data:`SIDES`, else the side
    itself (sides are >= 8, past that list), so a side's map does not depend on the other sides asked."""
    return SIDES.index(side) if side in SIDES else side


def scaling_maps(where: Path, sides: Sequence[int], n_queries: int) -> dict[int, Path]:
    """The study's map sets in ``where``, one per side (``large_<side>/``, made from the ``large``
    family's seed of index :func:`side_index`): each made on first use, reused after. One map is
    generated and held at a time."""
    from terrain.mapsets import write_map_set
    from terrain.mapsets.families import large_map

    folders = {}
    for side in sides:
        index = side_index(side)
        folder = where / f"large_{side}"
        wanted = {"side": side, "index": index, "queries": n_queries}
        study = folder / STUDY_FILE
        if not (study.is_file() and json.loads(study.read_text(encoding="utf-8")) == wanted):
            if folder.exists():
                shutil.rmtree(folder)
            terrain, queries = large_map(index, side, n_queries)
            write_map_set(folder, [terrain], queries)
            del terrain
            atomic_write_text(study, json.dumps(wanted) + "\n")
        folders[side] = folder
    return folders


@dataclass(frozen=True)
class Pass:
    """One harness run of the study: a map set (one side's, or ``--maps``) and one planner."""

    maps: Path
    planner: str
    repeat: int
    runs: Path


def study_passes(
    sets: dict[int, Path],
    planners: Sequence[str],
    limits: dict[str, tuple[int, str]],
    repeat: int,
    large: int,
    runs: Path,
) -> list[Pass]:
    """The passes of a generated study: per side, smallest first, each planner that
    ``limits`` allows there, with ``large`` repeats above :data:`FEW_REPEATS_ABOVE` cells."""
    return [
        Pass(folder, planner, large if side > FEW_REPEATS_ABOVE else repeat, runs / folder.name)
        for side, folder in sorted(sets.items())
        for planner in planners
        if side <= limits.get(planner, (math.inf, ""))[0]
    ]


def build_all(planners: Sequence[str]) -> float:
    """Build every planner of the study in this process before the first pass, and return this
    process's peak resident memory then, MB: each pass's workers are forked from this process, so
    every one of them starts from the same pages (libraries, weights) whichever pass it serves, and
    a planner's memory at a side does not depend on which planners ran before it."""
    from bench.harness.memory import peak_rss_mb
    from bench.harness.runner import PlannerSpec, build_planner, import_plugins

    import_plugins(())
    for planner in planners:
        build_planner(PlannerSpec(planner))
    return peak_rss_mb()


def build_parser() -> argparse.ArgumentParser:
    from bench.studies.cli import add_harness_options, add_study_folders

    parser = OneLineParser(prog="python -m bench.studies.scaling", description=__doc__.split("\n\n")[0])
    parser.add_argument("--maps", help="a map set of growing sides instead of the generated one")
    parser.add_argument(
        "--sides",
        default=",".join(map(str, SIDES)),
        help=f"generated sides (default {','.join(map(str, SIDES))})",
    )
    parser.add_argument(
        "--queries", type=int, default=QUERIES_PER_SIDE, help="queries per generated side (default 5)"
    )
    parser.add_argument(
        "--map-dir", type=Path, default=Path("runs/scaling_maps"), help="default runs/scaling_maps"
    )
    parser.add_argument("--planners", default=",".join(PLANNERS), help=f"default {','.join(PLANNERS)}")
    add_study_folders(parser, "scaling", 600.0)
    parser.add_argument(
        "--repeat", type=int, default=REPEATS, help=f"repeats per query and planner (default {REPEATS})"
    )
    parser.add_argument(
        "--large-repeat",
        type=int,
        default=LARGE_REPEATS,
        help=f"timing repeats on sides above {FEW_REPEATS_ABOVE} (default {LARGE_REPEATS})",
    )
    parser.add_argument(
        "--every-side", action="store_true", help="run every planner on every side (no SIDE_LIMITS)"
    )
    add_harness_options(parser, "worker processes (default 1: timings undisturbed)")
    return parser


@exit_status(interrupted=RESUME)
def main(argv: Sequence[str] | None = None) -> None:
    """Run the study (resuming its rows) pass by pass and write its outputs; one-line errors exit 2."""
    from bench.harness.meta import portable_path
    from bench.run import BenchConfig, execute
    from bench.studies.cli import print_written
    from terrain.mapsets import load_map_set

    parser = build_parser()
    args, command = parse_command(parser, "bench.studies.scaling", argv)
    planners = split_commas(args.planners)
    sides = split_commas(args.sides)
    if not sides or not all(side.isdigit() and int(side) >= 8 for side in sides):
        parser.error(f"--sides must be whole numbers >= 8, comma-separated, got {args.sides!r}")
    if args.queries < 1:
        parser.error(f"--queries must be >= 1, got {args.queries}")
    if args.repeat < 1 or args.large_repeat < 1:
        parser.error(f"--repeat and --large-repeat must be >= 1, got {args.repeat}, {args.large_repeat}")

    limits = {} if args.every_side else SIDE_LIMITS
    if args.maps:
        passes = [Pass(Path(args.maps), planner, args.repeat, args.runs) for planner in planners]
    else:
        sets = scaling_maps(args.map_dir, [int(side) for side in sides], args.queries)
        passes = study_passes(sets, planners, limits, args.repeat, args.large_repeat, args.runs)
    if not passes:
        parser.error(
            f"no planner of {args.planners!r} runs on a side of {args.sides!r}: each stops at its side in "
            "SIDE_LIMITS (--every-side runs it on every side)"
        )
    baseline = build_all(planners)
    done = []
    for one in passes:
        config = BenchConfig(
            maps=str(one.maps), planners=(one.planner,), out=one.runs, seed=args.seed,
            time_limit=args.time_limit, workers=args.workers, repeat=one.repeat, figures=False,
            progress=not args.no_progress, command=tuple(command),
        )  # fmt: skip
        report = execute(config)
        rows = {
            "rows_resumed": sum(resumed for _, _, resumed, _ in report.sets),
            "rows_computed": sum(computed for *_, computed in report.sets),
        }
        done.append({"maps": portable_path(one.maps), "planner": one.planner, "repeat": one.repeat, **rows})
        gc.collect()  # the pass's maps go before the next pass forks its workers
    folders = list(dict.fromkeys(one.runs for one in passes))
    map_sides = {}
    for one in dict.fromkeys(one.maps for one in passes):
        map_set = load_map_set(one)
        map_sides |= {name: math.sqrt(rows * cols) for name, (rows, cols) in map_set.shapes().items()}
    meta = json.loads((folders[-1] / "meta.json").read_text(encoding="utf-8"))
    largest = max(map_sides.values())
    skipped = {p: lim for p, lim in limits.items() if p in planners and lim[0] < largest and not args.maps}
    maps = portable_path(Path(args.maps) if args.maps else args.map_dir)
    meta["options"] |= {"planners": planners, "maps": maps}
    meta["scaling_passes"] = done
    meta["scaling_baseline_rss_mb"] = baseline
    meta["scaling_skipped"] = {p: {"above_side": side, "why": why} for p, (side, why) in skipped.items()}
    written = write_scaling(folders, args.out, map_sides, planners, meta, skipped, args.seed)
    print_written(args.out / "scaling_fit.md", written, args.out, args.runs)


if __name__ == "__main__":
    sys.exit(main())
