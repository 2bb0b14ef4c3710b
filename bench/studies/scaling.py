"""``python -m bench.studies.scaling``: how each planner's set-up and query time grow with the map.

It drives the harness itself (:func:`bench.run.execute`: the same workers, time limits,
fingerprints, warm-up, repeats and resume) on maps of growing side, keeping the rows in
``runs/scaling/`` (git-ignored; a rerun resumes there). The maps are the ``large`` family's
(:func:`terrain.mapsets.families.large_test_contents`) on ``--sides`` (default 250, 500, 1000, 2000, 4000)
with ``--queries`` long queries each (default 5), generated on first use into ``--map-dir``
(default ``runs/scaling_maps/``; the sides ``large-test`` has are its maps, its queries the first
three); ``--maps`` runs on a map set instead. It writes into ``--out`` (default ``results/scaling/``):

- ``scaling.csv``: ``planner, side, map, query, success, ratio, time_s, setup_s, expanded``, one
  line per query (times: the median over its repeats; ``side`` is ``sqrt(rows * cols)``);
- ``scaling_fit.csv`` / ``.md``: per planner and clock (``query``: ``time_s``; ``setup``:
  ``setup_s``; ``total``: their sum, a map set up for one query), the growth exponent ``k`` of
  ``time ~ side**k`` (least squares on log time against log side over the successful queries)
  with a 95% bootstrap interval (queries resampled within each side, seeded), and where LOPA's
  fitted line crosses A*'s, for the query time and for set-up plus query;
- ``scaling.png`` (and ``.pdf``): query time and set-up plus query time against side, log-log, one colour per
  planner, fitted lines dashed, failures crossed;
- ``meta.json``: the harness run's own record (inputs, versions, CPU, timing protocol).
"""

from __future__ import annotations

import argparse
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

from bench.harness.records import RUN_COLUMNS
from bench.report.tables import Table, csv_cell, display_name, write_table
from terrain.plumbing.command import RESUME, OneLineParser, exit_status, parse_command
from terrain.plumbing.files import atomic_write_text, csv_text, save_figure
from terrain.plumbing.text import split_commas

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from terrain.mapsets import MapSet

PLANNERS: tuple[str, ...] = ("dijkstra", "astar", "h3dm", "rrt", "lopa")
SIDES: tuple[int, ...] = (250, 500, 1000, 2000, 4000)
QUERIES_PER_SIDE = 5
CLOCKS: dict[str, str] = {"query": "time_s", "setup": "setup_s", "total": "total_s"}
"""The fitted clocks and their columns (``total_s = setup_s + time_s``)."""
BOOTSTRAP_RESAMPLES = 1000
SCALING_COLUMNS: tuple[str, ...] = (
    "planner",
    "side",
    "map",
    "query",
    "success",
    *(c for c in RUN_COLUMNS[RUN_COLUMNS.index("ratio") : RUN_COLUMNS.index("steps")] if c != "network_s"),
)
"""``scaling.csv``'s columns: a query's planner, map side, map, id and success, then its ratio, times
(not ``network_s``, which only ``learned-astar`` reports, not a planner of the study) and expansions
as ``runs.csv`` names and orders them (:data:`bench.harness.records.RUN_COLUMNS`)."""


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
    """One line per (planner, query): the median times over its repeats, with the map's side."""
    keys = ["planner", "map", "query"]
    first = runs.sort_values("repeat", kind="stable").drop_duplicates(keys)  # repeat 0's row, whole
    times = runs.groupby(keys, as_index=False)[["time_s", "setup_s"]].median()
    table = first.drop(columns=["time_s", "setup_s"]).merge(times, on=keys)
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


def draw_scaling(table: pd.DataFrame, fits: dict[tuple[str, str], Growth], planners: list[str]) -> Figure:
    """Log-log query time (left) and set-up plus query time (right) against side per planner."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullLocator

    from bench.report.figures import planner_colours

    colours = planner_colours(planners)
    table = table.assign(total_s=table["setup_s"].fillna(0.0) + table["time_s"])
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.8), sharey=True)
    measured = sorted(table["side"].unique())
    for ax, clock, title in ((axes[0], "query", "query"), (axes[1], "total", "set-up + query")):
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
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xticks(measured, [f"{side:g}" for side in measured])
        ax.set_xlabel("map side (cells)")
        failures = int((~table["success"]).sum())
        marked = f" (x: {failures} failed)" if failures else ""
        ax.set_title(f"{title} time against map size{marked}")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("seconds per query")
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
    run_folder: Path, out: Path, map_set: MapSet, planners: list[str], seed: int = 0
) -> list[Path]:
    """``scaling.csv``, the fit table and ``scaling.png`` in ``out``, from the rows in ``run_folder``."""
    from bench.harness.records import RunStore

    runs = RunStore(run_folder).frame()
    sides = {name: math.sqrt(np.prod(map_set.load(name).shape)) for name in runs["map"].unique()}
    table = scaling_rows(runs[runs["planner"].isin(planners)], sides)
    cells = [[csv_cell(v) for v in row] for row in table.itertuples(index=False)]
    written = [atomic_write_text(out / "scaling.csv", csv_text(SCALING_COLUMNS, cells))]
    fits = growth_fits(table, planners, seed)
    written += write_table(out, "scaling_fit", fit_table(list(fits.values()), measured_sides(table)))
    written += save_figure(draw_scaling(table, fits, planners), out / "scaling.png")
    shutil.copyfile(run_folder / "meta.json", out / "meta.json")
    return [*written, out / "meta.json"]


STUDY_FILE = "study.json"
"""In ``--map-dir``: the sides and queries its maps were made for (another choice remakes them)."""


def scaling_maps(where: Path, sides: Sequence[int], n_queries: int) -> Path:
    """The study's map set in ``where``: made on first use (the large family), reused after."""
    from terrain.mapsets import write_map_set
    from terrain.mapsets.families import large_test_contents

    wanted = {"sides": list(sides), "queries": n_queries}
    study = where / STUDY_FILE
    if study.is_file() and json.loads(study.read_text(encoding="utf-8")) == wanted:
        return where
    if where.exists():
        shutil.rmtree(where)
    write_map_set(where, *large_test_contents(tuple(sides), n_queries))
    atomic_write_text(study, json.dumps(wanted) + "\n")
    return where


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
        "--repeat", type=int, default=1, help="timing repeats per query and planner (default 1)"
    )
    add_harness_options(parser, "worker processes (default 1: timings undisturbed)")
    return parser


@exit_status(interrupted=RESUME)
def main(argv: Sequence[str] | None = None) -> None:
    """Run the study (resuming its rows) and write its outputs; one-line errors exit 2."""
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

    maps = args.maps or str(scaling_maps(args.map_dir, [int(side) for side in sides], args.queries))
    config = BenchConfig(
        maps=maps, planners=tuple(planners), out=args.runs, seed=args.seed, time_limit=args.time_limit,
        workers=args.workers, repeat=args.repeat, figures=False, progress=not args.no_progress,
        command=tuple(command),
    )  # fmt: skip
    report = execute(config)
    written = write_scaling(report.out, args.out, load_map_set(maps), planners, args.seed)
    print_written(args.out / "scaling_fit.md", written, args.out, report.out)


if __name__ == "__main__":
    sys.exit(main())
