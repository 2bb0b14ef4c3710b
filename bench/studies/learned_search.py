"""``python -m bench.studies.learned_search``: the learned heuristic against weighted A* at equal expansions.

The question a reviewer asks first of a learned heuristic: does it buy more than inflating the
lower bound it corrects? ``learned-astar`` (at each ``--learned-weights``) and ``wastar`` (at each
``--wastar-weights``, ``--param wastar.weight=W``) run on the test families through the harness
(:func:`bench.run.execute`: the same workers, validator, exact optimum and resume; one run per
planner and weight under ``--runs``, default ``runs/learned_search/``), beside exact ``astar``, the
reference of the expansions (weighted A* at weight 1). Then, per family, the **matched weight**: the
weight at which weighted A*'s median expansions equal ``learned-astar``'s (at weight 1),
interpolated in log expansions between the two points around it (:func:`matched_weight`);
weighted A* is run at that weight on that family and the point joins the curve, up to
:data:`MATCH_TRIES` times or until the median expansions are within 5 % of the target (a median
of expansions moves in steps with the weight). The matched point is the measured one nearest the
target, so the comparison at equal expansions is measured, not interpolated. Written to ``--out``
(default ``results/learned_search/``, ``make learned_search``):

- ``learned_search.csv/.tex/.md``: per family, planner and weight (``matched``: the matched point),
  success, mean and p90 ratio, Opt (share of optimal paths), the median expanded cells, the median
  share of A*'s expansions on the same query, Exp (mean share of A*'s expansions saved,
  ``max(0, 1 - E / E_A*)``, 0 for a failure) and Hmean (the harmonic mean of Opt and Exp: Neural
  A*'s metrics), the median query time and, for ``learned-astar``, its median network time
  (``runs.csv``'s ``network_s``) and search time (``time_s - network_s``);
- ``equal_expansions.csv/.tex/.md``: per family, ``learned-astar`` (weight 1) beside weighted A* at
  the matched weight: expansions, mean ratio, Opt and times;
- ``learned_search.png`` (and ``.pdf``): mean ratio against the median share of A*'s expansions,
  one panel per family, one line per planner through its weights (the matched point ringed);
- ``meta.json``: the study's options, the matched weights, the weights' sidecar facts, the study's
  wall time, packages and commit.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from bench.report.tables import Shown, display_name, fixed, percent, shown_frame_table, write_table
from terrain.plumbing.command import RESUME, OneLineParser, exit_status, parse_command
from terrain.plumbing.text import split_commas

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from bench.report.tables import Table

FAMILIES: tuple[str, ...] = ("test", "rugged-test", "canyon-test", "real-test")
WASTAR_WEIGHTS: tuple[float, ...] = (1.02, 1.05, 1.1, 1.2, 1.5)
LEARNED_WEIGHTS: tuple[float, ...] = (1.0, 1.1)
LEARNED = "learned-astar"
WEIGHTED = ("astar", "wastar")
"""Weighted A*'s line: exact A* is its weight-1 point."""
OPTIMAL = 1.0 + 1e-9
MATCH_TRIES = 4
"""Weighted A* runs at most this many interpolated weights per family to match the expansions."""
MATCH_TOLERANCE = math.log(1.05)
"""A weight matches when its median expansions are within 5 % of the learned heuristic's."""
WEIGHT_DECIMALS = 3
"""A matched weight is rounded to this many decimals (its folder name and ``--param`` value)."""


def point_folder(runs: Path, planner: str, weight: float, family: str = "") -> Path:
    """The harness's folder of one point: ``runs/<planner>_w<weight>`` (``_<family>`` for a matched
    point, run on its family alone)."""
    return runs / (f"{planner}_w{weight:g}" + (f"_{family}" if family else ""))


def query_lines(frame: pd.DataFrame, astar: pd.DataFrame) -> pd.DataFrame:
    """One line per reachable query of one planner's rows ``frame`` (repeat 0), with A*'s expansions
    on the same query (``astar``: exact A*'s rows of the same family)."""
    mine = frame[(frame["repeat"] == 0) & frame["optimum"].notna()].set_index(["map", "query"])
    reference = astar[astar["repeat"] == 0].set_index(["map", "query"])["expanded"].rename("astar_expanded")
    return mine.join(reference, how="left")


def point_summary(lines: pd.DataFrame) -> dict[str, float]:
    """Success, ratios, Opt, expansions, Exp, Hmean and the median times (query, network, search:
    ``time_s - network_s``, NaN where the rows have no network time) of one point's query lines."""
    solved = lines["success"].astype(bool).to_numpy()
    ratio = lines["ratio"].to_numpy(dtype=float)
    share = lines["expanded"].to_numpy(dtype=float) / lines["astar_expanded"].to_numpy(dtype=float)
    opt = float(np.mean(solved & (np.nan_to_num(ratio, nan=np.inf) <= OPTIMAL)))
    exp = float(np.mean(np.where(solved, np.maximum(0.0, 1.0 - share), 0.0)))
    network = lines["network_s"].dropna() if "network_s" in lines else pd.Series(dtype=float)
    search = (lines["time_s"] - lines["network_s"]).dropna() if len(network) else network
    return {
        "queries": len(lines),
        "success_rate": float(solved.mean()),
        "mean_ratio": float(np.mean(ratio[solved])) if solved.any() else np.nan,
        "p90_ratio": float(np.quantile(ratio[solved], 0.9)) if solved.any() else np.nan,
        "opt": opt,
        "median_expanded": float(np.median(lines["expanded"])),
        "median_share": float(np.median(share)),
        "exp": exp,
        "hmean": 2 * opt * exp / (opt + exp) if opt + exp > 0 else 0.0,
        "median_time_ms": 1000 * float(np.median(lines["time_s"])),
        "network_ms": 1000 * float(network.median()) if len(network) else np.nan,
        "search_ms": 1000 * float(search.median()) if len(search) else np.nan,
    }


def matched_weight(curve: pd.DataFrame, target: float) -> float | None:
    """The weight at which ``curve`` (weighted A*'s points of one family: ``weight`` and
    ``median_expanded``) reaches ``target`` median expansions: linear in log expansions between the
    first two points by weight that enclose it, rounded to :data:`WEIGHT_DECIMALS`; None when no
    two do (the target lies outside the sweep)."""
    curve = curve.sort_values("weight")
    weights = curve["weight"].to_numpy(dtype=float)
    logs = np.log(curve["median_expanded"].to_numpy(dtype=float))
    goal = math.log(target)
    for i in range(len(weights) - 1):
        low, high = logs[i], logs[i + 1]
        if min(low, high) <= goal <= max(low, high):
            step = 0.0 if high == low else (goal - low) / (high - low)
            return round(float(weights[i] + step * (weights[i + 1] - weights[i])), WEIGHT_DECIMALS)
    return None


def equal_expansions(table: pd.DataFrame) -> pd.DataFrame:
    """Per family with a matched point: ``learned-astar`` at weight 1 beside weighted A* at the
    matched weight (the line of ``table`` whose ``matched`` is true)."""
    out = []
    for family, rows in table.groupby("family", sort=False):
        learned = rows[(rows["planner"] == LEARNED) & (rows["weight"] == 1.0)]
        matched = rows[rows["matched"].astype(bool)]
        if learned.empty or matched.empty:
            continue
        ours, theirs = learned.iloc[0], matched.iloc[0]
        out.append(
            {
                "family": family,
                "wastar_weight": float(theirs["weight"]),
                "learned_expanded": float(ours["median_expanded"]),
                "wastar_expanded": float(theirs["median_expanded"]),
                "learned_ratio": float(ours["mean_ratio"]),
                "wastar_ratio": float(theirs["mean_ratio"]),
                "learned_opt": float(ours["opt"]),
                "wastar_opt": float(theirs["opt"]),
                "learned_success": float(ours["success_rate"]),
                "learned_network_ms": float(ours["network_ms"]),
                "learned_search_ms": float(ours["search_ms"]),
                "wastar_time_ms": float(theirs["median_time_ms"]),
            }
        )
    return pd.DataFrame(out)


SWEEP_SHOWN = (
    Shown("Family", lambda r: r.family, "l"),
    Shown("Method", lambda r: display_name(r.planner), "l"),
    Shown("w", lambda r: f"{r.weight:g}" + (" (matched)" if r.matched else ""), "l"),
    Shown("Success", lambda r: percent(r.success_rate)),
    Shown("Mean ratio", lambda r: fixed(r.mean_ratio, 4)),
    Shown("p90", lambda r: fixed(r.p90_ratio, 4)),
    Shown("Opt", lambda r: percent(r.opt)),
    Shown("Expanded", lambda r: fixed(r.median_expanded, 0)),
    Shown("x A*", lambda r: fixed(r.median_share, 2)),
    Shown("Exp", lambda r: percent(r.exp)),
    Shown("Hmean", lambda r: percent(r.hmean)),
    Shown("Time (ms)", lambda r: fixed(r.median_time_ms, 2)),
    Shown("Network (ms)", lambda r: fixed(r.network_ms, 2)),
    Shown("Search (ms)", lambda r: fixed(r.search_ms, 2)),
)


def sweep_table(table: pd.DataFrame) -> Table:
    return shown_frame_table(
        table, SWEEP_SHOWN,
        title="The learned heuristic against weighted A*",
        note="Per family and weight: Expanded is the median over queries, 'x A*' the median of the "
        "expansions over exact A*'s on the same query; Opt, Exp and Hmean are Neural A*'s metrics; Time is "
        "the median query time, which for learned-astar is its network's time (inputs and forward pass) "
        "plus its search's; '(matched)': weighted A* at the weight whose median expansions match "
        "learned-astar's.",
    )  # fmt: skip


def learned_split(r: Any) -> str:
    """``learned-astar``'s median network and search times, ``8.10 / 0.72`` (ms)."""
    return f"{r.learned_network_ms:.2f} / {r.learned_search_ms:.2f}"


EQUAL_SHOWN = (
    Shown("Family", lambda r: r.family, "l"),
    Shown("WA* w", lambda r: f"{r.wastar_weight:g}"),
    Shown("Expanded (learned / WA*)", lambda r: f"{r.learned_expanded:.0f} / {r.wastar_expanded:.0f}"),
    Shown("Ratio learned", lambda r: fixed(r.learned_ratio, 4)),
    Shown("Ratio WA*", lambda r: fixed(r.wastar_ratio, 4)),
    Shown("Opt learned", lambda r: percent(r.learned_opt)),
    Shown("Opt WA*", lambda r: percent(r.wastar_opt)),
    Shown("Learned network / search (ms)", learned_split),
    Shown("WA* time (ms)", lambda r: fixed(r.wastar_time_ms, 2)),
)


def equal_table(frame: pd.DataFrame) -> Table:
    return shown_frame_table(
        frame, EQUAL_SHOWN,
        title="At equal expansions",
        note="learned-astar (weight 1) beside weighted A* run at the weight whose median expansions match "
        "its own (interpolated along the sweep, then measured): median expansions, mean ratio to the "
        "optimum, share of optimal paths, and median times.",
    )  # fmt: skip


def draw_sweep(table: pd.DataFrame, families: Sequence[str]) -> Figure:
    """Mean ratio against the median share of A*'s expansions, a panel per family, a line per planner
    in its own style (:func:`bench.report.figures.planner_style`), the matched point ringed."""
    import matplotlib.pyplot as plt

    from bench.report.figures import planner_colours, planner_styles

    colours, styles = planner_colours(["wastar", LEARNED]), planner_styles(["wastar", LEARNED])
    fig, axes = plt.subplots(1, len(families), figsize=(4.2 * len(families), 3.8), squeeze=False)
    for ax, family in zip(axes[0], families, strict=True):
        rows = table[table["family"] == family]
        curves = {"wastar": rows[rows["planner"].isin(WEIGHTED)], LEARNED: rows[rows["planner"] == LEARNED]}
        for planner, curve in curves.items():
            curve = curve.sort_values("median_share")
            label = "weighted A*" if planner == "wastar" else LEARNED
            ax.plot(curve["median_share"], curve["mean_ratio"], color=colours[planner], label=label,
                    **styles[planner])  # fmt: skip
            for r in curve.itertuples(index=False):
                ax.annotate(f"{r.weight:g}", (r.median_share, r.mean_ratio), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")  # fmt: skip
        matched = rows[rows["matched"].astype(bool)]
        ax.scatter(matched["median_share"], matched["mean_ratio"], s=140, facecolors="none",
                   edgecolors="black", label="matched expansions")  # fmt: skip
        ax.set_title(family)
        ax.set_xlabel("median expansions / exact A*'s")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("mean Cost / optimum")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def build_parser() -> argparse.ArgumentParser:
    from bench.studies.cli import add_harness_options, add_study_folders

    parser = OneLineParser(
        prog="python -m bench.studies.learned_search", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--families", default=",".join(FAMILIES), help=f"default {','.join(FAMILIES)}")
    parser.add_argument("--wastar-weights", default=",".join(f"{w:g}" for w in WASTAR_WEIGHTS))
    parser.add_argument("--learned-weights", default=",".join(f"{w:g}" for w in LEARNED_WEIGHTS))
    parser.add_argument("--queries", default="all", help="query ids run in every family (default all)")
    add_study_folders(parser, "learned_search", 60.0)
    add_harness_options(parser, "workers of the harness (default 1: the times are the study's too)")
    return parser


def run_point(args: argparse.Namespace, command: Sequence[str], planner: str, weight: float,
              families: Sequence[str], family: str = "") -> dict[str, pd.DataFrame]:  # fmt: skip
    """One point's rows by family, computed by the harness (or resumed from ``--runs``)."""
    from bench.harness.records import RunStore
    from bench.run import BenchConfig, execute

    print(f"{planner} weight {weight:g}" + (f" on {family}" if family else ""), file=sys.stderr)
    params = () if planner == "astar" else ((planner, "weight", f"{weight:g}"),)
    queries = "all" if args.queries == "all" else tuple(split_commas(args.queries))
    config = BenchConfig(
        maps=",".join(families), planners=(planner,), queries=queries, params=params,
        out=point_folder(args.runs, planner, weight, family), seed=args.seed, time_limit=args.time_limit,
        workers=args.workers, figures=False, progress=not args.no_progress, command=tuple(command),
    )  # fmt: skip
    return {name: RunStore(folder).frame() for name, folder, _, _ in execute(config).sets}


def ordered(table: pd.DataFrame, families: Sequence[str]) -> pd.DataFrame:
    """``table``'s lines by family (in ``families``' order), then exact A*, weighted A*, the learned
    heuristic, each by weight."""
    rank = {"astar": 0, "wastar": 1, LEARNED: 2}
    keys = table.assign(f=table["family"].map({f: i for i, f in enumerate(families)}),
                        p=table["planner"].map(rank))  # fmt: skip
    return table.loc[keys.sort_values(["f", "p", "weight"]).index].reset_index(drop=True)


@exit_status(interrupted=RESUME)
def main(argv: Sequence[str] | None = None) -> None:
    """Run the sweep and the matched points (resuming their rows) and write the outputs."""
    from bench.harness.meta import git_commit, package_versions, write_meta
    from bench.report.figures import save_figure
    from bench.studies.cli import print_written

    started = time.perf_counter()
    args, command = parse_command(build_parser(), "bench.studies.learned_search", argv)
    families = split_commas(args.families)
    points = [("astar", 1.0)]
    points += [("wastar", float(w)) for w in split_commas(args.wastar_weights)]
    points += [(LEARNED, float(w)) for w in split_commas(args.learned_weights)]
    if (LEARNED, 1.0) not in points:
        points.append((LEARNED, 1.0))  # the point the matched weights are matched to
    frames = {point: run_point(args, command, *point, families) for point in points}
    given = dict(zip(list(frames[("astar", 1.0)]), families, strict=True))  # set name -> as given
    families = list(given)

    def line(planner: str, weight: float, family: str, rows: pd.DataFrame, matched: bool) -> dict:
        summary = point_summary(query_lines(rows, frames[("astar", 1.0)][family]))
        return {"family": family, "planner": planner, "weight": weight, "matched": matched, **summary}

    lines = [line(p, w, f, frames[(p, w)][f], False) for f in families for (p, w) in points]
    matches: dict[str, float | None] = {}
    for family in families:
        mine = [x for x in lines if x["family"] == family]
        target = next(x["median_expanded"] for x in mine if x["planner"] == LEARNED and x["weight"] == 1.0)
        curve = [x for x in mine if x["planner"] in WEIGHTED]
        for _ in range(MATCH_TRIES):  # each try puts a point nearer the target into the curve
            weight = matched_weight(pd.DataFrame(curve), target)
            if weight is None or any(x["weight"] == weight for x in curve):
                break
            rows = run_point(args, command, "wastar", weight, [given[family]], family)[family]
            curve.append(line("wastar", weight, family, rows, False))
            lines.append(curve[-1])
            if abs(math.log(curve[-1]["median_expanded"] / target)) <= MATCH_TOLERANCE:
                break
        nearest = min(curve, key=lambda x: abs(math.log(x["median_expanded"] / target)))
        nearest["matched"] = True
        matches[family] = nearest["weight"]
    table = ordered(pd.DataFrame(lines), families)
    args.out.mkdir(parents=True, exist_ok=True)
    written = write_table(args.out, "learned_search", sweep_table(table))
    written += write_table(args.out, "equal_expansions", equal_table(equal_expansions(table)))
    written += save_figure(draw_sweep(table, families), args.out / "learned_search.png")
    import lopa  # noqa: F401  (registers learned-astar)
    from planners import get_planner

    sidecar = get_planner(LEARNED).sidecar
    record = {"command": command, "families": list(given.values()), "points": points,
              "matched_weights": matches, "queries": args.queries, "seed": args.seed,
              "time_limit": args.time_limit, "workers": args.workers,
              "wall_s": round(time.perf_counter() - started, 1),
              "weights": {k: sidecar.get(k) for k in ("git_commit", "wall_time_s", "steps", "val_score")},
              "packages": package_versions(), "git_commit": git_commit()}  # fmt: skip
    written.append(write_meta(args.out / "meta.json", record))
    print_written(args.out / "equal_expansions.md", written, args.out, args.runs)


if __name__ == "__main__":
    sys.exit(main())
