"""``python -m bench.studies.sensitivity``: do the suite's verdicts hold under other cost models?

Every planner is run on the four test families under each preset of :mod:`terrain.cost_models`
(``paper``, ``distance``, ``energy``, ``passage-energy``) and under a one-at-a-time sweep of the
paper model's parameters (``mu``, ``mass``, ``max_slope_deg``, ``w_energy``, ``w_distance``, each
below and above its default). The learned planners run as they were trained, on the paper
model: under any other model their rows are a transfer test, and the tables say so.

It drives the harness itself (:func:`bench.run.execute`: same workers, validation, exact optimum
and resume), one several-set run per model in ``--runs`` (default ``runs/sensitivity/<model>/``,
git-ignored; a rerun resumes), and writes into ``--out`` (default ``results/sensitivity/``):

- ``sensitivity.csv/.tex/.md``: per family, model and planner, success (over reachable queries),
  mean ratio to the optimum under that model, and the planner's rank (success first, then mean
  ratio; ties share the better rank);
- ``stability.csv/.tex/.md``: per family and model, Kendall's tau between its ranking and the
  paper model's, whether the order is the same, and the spread of the mean ratios (worst minus 1);
- ``rank_stability.png``: each family's ranks across the models, one line per planner;
- ``meta.json``: the study's options, the models' records, package versions and the commit.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
import scipy.stats

from bench.report.tables import Shown, Table, display_name, fixed, percent, shown_frame_table, write_table
from terrain.cost import CostModel
from terrain.cost_models import get_cost_model, model_label
from terrain.plumbing.command import RESUME, OneLineParser, exit_status, parse_command
from terrain.plumbing.text import split_commas

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FAMILIES: tuple[str, ...] = ("test", "rugged-test", "real-test", "canyon-test")
PLANNERS: tuple[str, ...] = ("astar", "h3dm", "rrt", "straight", "lopa", "ldqn")
"""The default field: the exact search, the heuristic and sampling planners, the straight line and
the two best learned planners (any registered planner can be added with ``--planners``)."""
PRESETS: tuple[str, ...] = ("paper", "distance", "energy", "passage-energy")
SWEEP: dict[str, tuple[float, float]] = {
    "mu": (0.05, 0.3),
    "mass": (500.0, 3000.0),
    "max_slope_deg": (20.0, 40.0),
    "w_energy": (0.5, 2.0),
    "w_distance": (0.5, 2.0),
}
"""The paper model's parameters, each set below and above its default while the others keep theirs."""
REFERENCE = "paper"


def study_models() -> list[CostModel]:
    """The presets, then the one-at-a-time sweep of the paper model."""
    sweep = [get_cost_model(REFERENCE, {key: value}) for key, values in SWEEP.items() for value in values]
    return [get_cost_model(name) for name in PRESETS] + sweep


def chosen_models(labels: str) -> list[CostModel]:
    """The study's models whose labels are listed (comma-separated), or all of them for ``all``."""
    from bench.harness.runner import BenchConfigError
    from bench.studies.cli import is_choice_of

    models = study_models()
    if labels.strip() == "all":
        return models
    by_label = {model_label(m): m for m in models}
    wanted = split_commas(labels)
    if not is_choice_of(wanted, by_label):
        raise BenchConfigError(
            f"--models {labels!r}: not a model of the study; they are: {', '.join(by_label)}"
        )
    return [by_label[label] for label in wanted]


def folder_name(model: CostModel) -> str:
    """The model's label as a folder name: ``paper_mu=0.3``."""
    return model_label(model).replace(" ", "_")


LINE_FIELDS = ("n_reachable", "n_success", "success_rate", "mean_ratio")
"""What a line keeps of the planner's :class:`bench.report.summary.PlannerSummary`."""


def family_lines(
    family: str, model: str, runs: pd.DataFrame, planners: Sequence[str], learned: set[str]
) -> list[dict]:
    """A line per planner with rows in ``runs`` (one family's ``runs.csv`` under ``model``): family,
    model, planner, ``transfer`` (a learned planner under a model it was not trained for) and
    :data:`LINE_FIELDS`."""
    from bench.report.summary import summarize

    present = [p for p in planners if p in set(runs["planner"])]
    lines = []
    for line in summarize(runs, present):
        transfer = model != REFERENCE and line.planner in learned
        kept = {name: getattr(line, name) for name in LINE_FIELDS}
        lines.append(
            {"family": family, "model": model, "planner": line.planner, "transfer": transfer, **kept}
        )
    return lines


def with_ranks(lines: pd.DataFrame) -> pd.DataFrame:
    """``lines`` with ``rank`` within each (family, model): higher success first, then lower mean
    ratio (a planner with no success last); equal planners share the better rank."""
    keys = list(zip(-lines["success_rate"].round(9), lines["mean_ratio"].fillna(np.inf), strict=True))
    ranks = pd.Series(0, index=lines.index)
    for _, group in lines.groupby(["family", "model"], sort=False):
        ordered = sorted(keys[i] for i in group.index)
        for i in group.index:
            ranks[i] = ordered.index(keys[i]) + 1
    return lines.assign(rank=ranks)


def stability(table: pd.DataFrame, reference: str = REFERENCE) -> pd.DataFrame:
    """Per family and model: Kendall's tau of its ranks against ``reference``'s, the same order or
    not, and the mean ratio of the worst planner that succeeds everywhere it can."""
    out = []
    for (family, model), group in table.groupby(["family", "model"], sort=False):
        base = table[(table["family"] == family) & (table["model"] == reference)].set_index("planner")["rank"]
        ranks = group.set_index("planner")["rank"].reindex(base.index)
        tau = scipy.stats.kendalltau(base.values, ranks.values).statistic if len(base) > 1 else np.nan
        full = group[group["success_rate"] >= 1.0]
        out.append(
            {
                "family": family,
                "model": model,
                "kendall_tau": float(tau),
                "same_order": bool((ranks == base).all()),
                "best": ", ".join(display_name(p) for p in group.loc[group["rank"] == 1, "planner"]),
                "worst_ratio": float(full["mean_ratio"].max()) if len(full) else np.nan,
            }
        )
    return pd.DataFrame(out)


SENSITIVITY_SHOWN = (
    Shown("Family", lambda r: r.family, "l"),
    Shown("Model", lambda r: r.model, "l"),
    Shown("Method", lambda r: display_name(r.planner) + (" (transfer)" if r.transfer else ""), "l"),
    Shown("Success", lambda r: f"{r.n_success}/{r.n_reachable}"),
    Shown("Rate", lambda r: percent(r.success_rate)),
    Shown("Mean ratio", lambda r: fixed(r.mean_ratio, 4)),
    Shown("Rank", lambda r: str(r.rank)),
)


def sensitivity_table(table: pd.DataFrame) -> Table:
    return shown_frame_table(
        table, SENSITIVITY_SHOWN,
        title="Planners under other cost models",
        note="Ratios are to the exact optimum under each model; rank: higher success first, then lower mean "
        "ratio. '(transfer)': a learned planner trained on the paper model, run under another.",
    )  # fmt: skip


STABILITY_SHOWN = (
    Shown("Family", lambda r: r.family, "l"),
    Shown("Model", lambda r: r.model, "l"),
    Shown("Kendall tau vs paper", lambda r: fixed(r.kendall_tau, 2)),
    Shown("Same order", lambda r: "yes" if r.same_order else "no", "l"),
    Shown("Best", lambda r: r.best, "l"),
    Shown("Worst full-success ratio", lambda r: fixed(r.worst_ratio, 4), "l"),
)


def stability_table(frame: pd.DataFrame) -> Table:
    return shown_frame_table(
        frame, STABILITY_SHOWN,
        title="Rank stability across cost models",
        note="Kendall's tau between each model's ranking and the paper model's (1: the same order); "
        "the worst mean ratio among planners that reach every reachable goal shows how far the field "
        "spreads.",
    )  # fmt: skip


def draw_rank_stability(table: pd.DataFrame, families: Sequence[str], models: Sequence[str]) -> Figure:
    """One panel per family: rank (1 at the top) against the model, one line per planner."""
    import matplotlib.pyplot as plt

    from bench.report.figures import planner_colours, planner_styles

    planners = list(dict.fromkeys(table["planner"]))
    colours, styles = planner_colours(planners), planner_styles(planners)
    fig, axes = plt.subplots(len(families), 1, figsize=(12, 3.2 * len(families)), sharex=True, squeeze=False)
    x = np.arange(len(models))
    for ax, family in zip(axes[:, 0], families, strict=True):
        rows = table[table["family"] == family]
        for planner in planners:
            ranks = rows[rows["planner"] == planner].set_index("model")["rank"].reindex(models)
            ax.plot(x, ranks.values, color=colours[planner], label=display_name(planner), **styles[planner])
        ax.set_ylim(len(planners) + 0.5, 0.5)
        ax.set_ylabel(f"{family}\nrank")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(ncol=len(planners), fontsize=8, loc="lower left", bbox_to_anchor=(0, 1.02))
    axes[-1, 0].set_xticks(x, models, rotation=35, ha="right")
    fig.tight_layout()
    return fig


def write_sensitivity(
    folders: Sequence[tuple[CostModel, str, Path]], out: Path, planners: Sequence[str], meta: dict
) -> list[Path]:
    """The tables, the figure and ``meta.json`` in ``out``, from the rows of each ``(model, family,
    folder)`` the harness wrote."""
    from bench.harness.meta import git_commit, package_versions, write_meta
    from bench.harness.records import RunStore
    from bench.report.figures import save_figure
    from planners.registry import get_planner

    learned = {p for p in planners if get_planner(p).model_files()}
    lines = []
    for model, family, folder in folders:
        lines += family_lines(family, model_label(model), RunStore(folder).frame(), planners, learned)
    table = with_ranks(pd.DataFrame(lines))
    written = write_table(out, "sensitivity", sensitivity_table(table))
    written += write_table(out, "stability", stability_table(stability(table)))
    models = list({model_label(m): m for m, _, _ in folders}.items())
    families = list(dict.fromkeys(family for _, family, _ in folders))
    figure = draw_rank_stability(table, families, [label for label, _ in models])
    written += save_figure(figure, out / "rank_stability.png")
    record = {**meta, "models": [asdict(m) for _, m in models], "packages": package_versions(),
              "git_commit": git_commit()}  # fmt: skip
    written.append(write_meta(out / "meta.json", record))
    return written


def build_parser() -> argparse.ArgumentParser:
    from bench.studies.cli import add_harness_options, add_study_folders

    parser = OneLineParser(prog="python -m bench.studies.sensitivity", description=__doc__.split("\n\n")[0])
    parser.add_argument("--planners", default=",".join(PLANNERS), help=f"default {','.join(PLANNERS)}")
    parser.add_argument(
        "--models",
        default="all",
        help="comma-separated model labels (e.g. 'paper,paper mu=0.3'); default all",
    )
    parser.add_argument(
        "--families", default=",".join(FAMILIES), help=f"map sets, default {','.join(FAMILIES)}"
    )
    parser.add_argument(
        "--queries", default="q0", help="query ids run in every family (default q0: one per map)"
    )
    add_study_folders(parser, "sensitivity", 60.0)
    add_harness_options(parser)
    return parser


@exit_status(interrupted=RESUME)
def main(argv: Sequence[str] | None = None) -> None:
    """Run the study (resuming its rows) and write its outputs; one-line errors exit 2."""
    from bench.run import BenchConfig, execute
    from bench.studies.cli import print_written

    args, command = parse_command(build_parser(), "bench.studies.sensitivity", argv)
    planners = tuple(split_commas(args.planners))
    queries = tuple(split_commas(args.queries))
    families = split_commas(args.families)

    folders = []
    for model in chosen_models(args.models):
        print(f"cost model {model_label(model)}", file=sys.stderr)
        config = BenchConfig(
            maps=",".join(families), planners=planners, queries=queries,
            out=args.runs / folder_name(model), seed=args.seed, time_limit=args.time_limit,
            workers=args.workers, figures=False, progress=not args.no_progress, cost_model=model,
            command=tuple(command),
        )  # fmt: skip
        folders += [(model, name, folder) for name, folder, _, _ in execute(config).sets]
    meta = {"command": command, "families": families, "planners": list(planners),
            "queries": list(queries), "seed": args.seed, "time_limit": args.time_limit}  # fmt: skip
    written = write_sensitivity(folders, args.out, planners, meta)
    print_written(args.out / "stability.md", written, args.out, args.runs)


if __name__ == "__main__":
    sys.exit(main())
