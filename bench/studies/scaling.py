"""``python -m bench.studies.scaling``: how each planner's time grows with the map, on ``large-test``.

It drives the harness itself (:func:`bench.run.execute`: the same workers, time limits,
fingerprints and resume) on a set of maps of growing side, keeping the rows in
``runs/scaling/`` (git-ignored; a rerun resumes there), and writes into ``--out``
(default ``results/scaling/``):

- ``scaling.csv``: ``planner, side, map, query, success, ratio, time_s, expanded``, one line
  per row (``side`` is the map's side in cells, ``sqrt(rows * cols)`` for a non-square map);
- ``scaling_fit.csv`` / ``.md``: per planner, the growth exponent ``k`` of ``time ~ side**k``
  (least squares on log time against log side over the successful rows), with the number of
  rows and sides it rests on, and where LOPA's fitted time crosses A*'s, if the two lines cross;
- ``scaling.png`` (and ``.pdf``): time against side on log-log axes, one colour per planner, the
  fitted lines dashed, failures marked with a cross at the time they took (the title counts them);
- ``meta.json``: the harness run's own record (inputs, versions, CPU).
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from bench.harness.records import csv_text
from bench.report.tables import Table, csv_cell, display_name, write_table
from terrain.files import atomic_write_text, save_figure
from terrain.text import split_commas

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from terrain.mapsets import MapSet

PLANNERS: tuple[str, ...] = ("dijkstra", "astar", "h3dm", "rrt", "lopa")
SCALING_COLUMNS: tuple[str, ...] = (
    "planner",
    "side",
    "map",
    "query",
    "success",
    "ratio",
    "time_s",
    "expanded",
)


@dataclass(frozen=True)
class Growth:
    """A planner's fitted ``time_s = exp(intercept) * side ** exponent`` over ``rows`` successful rows."""

    planner: str
    exponent: float
    intercept: float
    rows: int
    sides: int

    def time_at(self, side: float) -> float:
        return math.exp(self.intercept) * side**self.exponent


def scaling_rows(runs: pd.DataFrame, sides: dict[str, float]) -> pd.DataFrame:
    """``runs.csv`` rows with each map's side, in :data:`SCALING_COLUMNS` order, by planner and side."""
    table = runs.assign(side=runs["map"].map(sides), expanded=runs["expanded"].astype("Int64"))
    table = table[list(SCALING_COLUMNS)]
    return table.sort_values(["planner", "side", "map", "query"], kind="stable").reset_index(drop=True)


def fit_growth(table: pd.DataFrame, planner: str) -> Growth | None:
    """The least-squares growth of ``planner``'s time with the side; None with fewer than two sides."""
    ok = table[(table["planner"] == planner) & table["success"] & (table["time_s"] > 0)]
    if ok["side"].nunique() < 2:
        return None
    slope, intercept = np.polyfit(np.log(ok["side"].astype(float)), np.log(ok["time_s"].astype(float)), 1)
    return Growth(planner, float(slope), float(intercept), len(ok), int(ok["side"].nunique()))


def crossing_side(a: Growth, b: Growth) -> float | None:
    """The side where the two fitted lines meet, or None if they are parallel."""
    if math.isclose(a.exponent, b.exponent):
        return None
    return math.exp((b.intercept - a.intercept) / (a.exponent - b.exponent))


def fit_table(fits: list[Growth], measured: tuple[float, float]) -> Table:
    cells = [[display_name(f.planner), f"{f.exponent:.2f}", str(f.rows), str(f.sides)] for f in fits]
    raw = [[f.planner, f.exponent, f.intercept, f.rows, f.sides] for f in fits]
    by_name = {f.planner: f for f in fits}
    note = (
        "Exponent k of time ~ side^k, least squares on log time against log side over the successful "
        f"rows; sides measured: {measured[0]:g} to {measured[1]:g} cells."
    )
    if "lopa" in by_name and "astar" in by_name:
        side = crossing_side(by_name["lopa"], by_name["astar"])
        if side is None:
            note += " LOPA's and A*'s fitted times grow alike and do not cross."
        else:
            where = "inside" if measured[0] <= side <= measured[1] else "outside"
            note += f" LOPA's fitted time crosses A*'s at a side of {side:.0f} cells ({where} the range)."
    return Table(
        ("Method", "Growth exponent", "Rows", "Sides"),
        cells,
        ("planner", "exponent", "log_intercept", "rows", "sides"),
        raw,
        "lrrr",
        title="Time against map side",
        note=note,
    )


def draw_scaling(table: pd.DataFrame, fits: dict[str, Growth], planners: list[str]) -> Figure:
    """Log-log time against side per planner; failures as crosses; fitted lines dashed."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullLocator

    from bench.report.figures import planner_colours

    colours = planner_colours(planners)
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    for planner in planners:
        mine = table[(table["planner"] == planner) & (table["time_s"] > 0)]
        ok, failed = mine[mine["success"]], mine[~mine["success"]]
        label = display_name(planner) + (f" (k = {fits[planner].exponent:.2f})" if planner in fits else "")
        ax.scatter(ok["side"], ok["time_s"], s=14, color=colours[planner], alpha=0.7, label=label)
        ax.scatter(failed["side"], failed["time_s"], s=30, color=colours[planner], marker="x")
        if planner in fits:
            sides = np.geomspace(mine["side"].min(), mine["side"].max(), 20)
            ax.plot(
                sides, [fits[planner].time_at(s) for s in sides], "--", color=colours[planner], linewidth=1
            )
    ax.set_xscale("log")
    ax.set_yscale("log")
    measured = sorted(table["side"].unique())
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xticks(measured, [f"{side:g}" for side in measured])
    ax.set_xlabel("map side (cells)")
    ax.set_ylabel("time per query (s)")
    failures = int((~table["success"]).sum())
    ax.set_title("Planning time against map size" + (f" (x: {failures} failed queries)" if failures else ""))
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def write_scaling(run_folder: Path, out: Path, map_set: MapSet, planners: list[str]) -> list[Path]:
    """``scaling.csv``, the fit table and ``scaling.png`` in ``out``, from the rows in ``run_folder``."""
    from bench.harness.records import RunStore

    runs = RunStore(run_folder).frame()
    sides = {name: math.sqrt(np.prod(map_set.load(name).shape)) for name in runs["map"].unique()}
    table = scaling_rows(runs[runs["planner"].isin(planners)], sides)
    cells = [[csv_cell(v) for v in row] for row in table.itertuples(index=False)]
    written = [atomic_write_text(out / "scaling.csv", csv_text(SCALING_COLUMNS, cells))]
    fits = {p: f for p in planners if (f := fit_growth(table, p)) is not None}
    measured = (float(table["side"].min()), float(table["side"].max())) if len(table) else (0.0, 0.0)
    written += write_table(out, "scaling_fit", fit_table(list(fits.values()), measured))
    written += save_figure(draw_scaling(table, fits, planners), out / "scaling.png")
    shutil.copyfile(run_folder / "meta.json", out / "meta.json")
    return [*written, out / "meta.json"]


def build_parser() -> argparse.ArgumentParser:
    from bench.harness.cli import OneLineParser
    from bench.studies.cli import add_harness_options

    parser = OneLineParser(prog="python -m bench.studies.scaling", description=__doc__.split("\n\n")[0])
    parser.add_argument("--maps", default="large-test", help="map set of growing sides (default large-test)")
    parser.add_argument("--planners", default=",".join(PLANNERS), help=f"default {','.join(PLANNERS)}")
    parser.add_argument("--out", type=Path, default=Path("results/scaling"), help="default results/scaling")
    parser.add_argument(
        "--runs", type=Path, default=Path("runs/scaling"), help="the harness's rows (default runs/scaling)"
    )
    parser.add_argument(
        "--time-limit", type=float, default=600.0, help="seconds per planner and query (default 600)"
    )
    add_harness_options(parser, "worker processes (default 1: timings undisturbed)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study (resuming its rows) and write its outputs; one-line errors exit 2."""
    from bench.run import BenchConfig, execute, run_command
    from terrain.mapsets import load_map_set

    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    planners = split_commas(args.planners)
    config = BenchConfig(
        maps=args.maps, planners=tuple(planners), out=args.runs, seed=args.seed, time_limit=args.time_limit,
        workers=args.workers, figures=False, progress=not args.no_progress,
        command=("python", "-m", "bench.studies.scaling", *argv),
    )  # fmt: skip

    def body() -> None:
        report = execute(config)
        written = write_scaling(report.out, args.out, load_map_set(args.maps), planners)
        print((args.out / "scaling_fit.md").read_text(encoding="utf-8").rstrip())
        print(f"\nwrote {', '.join(p.name for p in written)} to {args.out}/ (rows in {report.out}/)")

    return run_command(body)


if __name__ == "__main__":
    sys.exit(main())
