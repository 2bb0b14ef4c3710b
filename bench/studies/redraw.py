"""``python -m bench.studies.redraw [RESULTS]``: every committed table under ``results/`` written
again, in place, from its committed rows and CSVs by the current table code.

For a change of how tables are rendered (their ``.tex`` layout, a column's format): the tables
are redrawn without rerunning anything, each by the function that first wrote it:

- every ``bench.run`` folder (``runs.csv`` beside ``meta.json``): ``tables/`` (case tables,
  summary, and paper-vs-ours where the folder has one), its planners named with the parameters
  the run changed, from ``runs.csv``;
- every several-set folder (``families.csv``): ``families.*`` from its sets' rows, with the seeds
  study's block where that study added one (from ``seeds/seeds.csv``);
- the studies' own tables from their CSVs: experiment 2 (from its rows), the exploration ablation,
  the fine-tuning comparison, the seeds study, the cost-model sensitivity and the scaling fit.

``git diff`` then shows what changed; a ``.md`` or ``.csv`` that changes where only the layout
was meant to is a sign that the table code and the committed numbers disagree (but for the last
digits of a fit that another machine's floating-point library computed: ``scaling_fit.csv``).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from bench.harness.meta import portable_path
from bench.harness.records import read_rows
from bench.harness.runner import import_plugins
from bench.report.families import FAMILIES_STEM, write_families
from bench.report.paper import write_comparison
from bench.report.seeds import SEEDS_TITLE, seeds_table
from bench.report.summary import write_summary
from bench.report.tables import labelled_methods, write_case_tables, write_table
from planners.registry import changed_params
from terrain.plumbing.command import OneLineParser, exit_status

RESULTS = Path(__file__).resolve().parents[2] / "results"


def _read(path: Path, **options: Any) -> pd.DataFrame:
    """A committed CSV as the frame its writer held."""
    return pd.read_csv(path, **options)


def _meta(folder: Path) -> dict:
    return json.loads((folder / "meta.json").read_text(encoding="utf-8"))


def _labels(meta: dict) -> dict[str, dict]:
    """Planner -> the parameters its run changed (how its tables named it; its plug-ins imported
    where they import here, for their planners' defaults)."""
    import_plugins(meta["options"]["plugins"], skip_broken=True)
    return {name: changed_params(name, entry["params"]) for name, entry in meta["planners"].items()}


def _planners(meta: dict, runs: pd.DataFrame) -> list[str]:
    """The run's planners in its order, then those of stored rows it did not name (as bench.run)."""
    named = list(meta["options"]["planners"])
    return named + sorted(set(runs["planner"]) - set(named))


def run_tables(folder: Path) -> list[Path]:
    """``folder/tables/`` of a ``bench.run`` folder, from its rows."""
    meta = _meta(folder)
    runs = read_rows(folder)
    planners = _planners(meta, runs)
    tables = folder / "tables"
    with labelled_methods(_labels(meta)):
        written = write_case_tables(runs, planners, tables)
        written += write_summary(runs, planners, tables, seed=int(meta["options"]["seed"]))
        if (tables / "paper_vs_ours.csv").is_file():
            written += write_comparison(runs, planners, tables)
    return written


def families_tables(folder: Path, results: Path) -> list[Path]:
    """``folder/families.*`` of a several-set folder, from its sets' rows (and the seeds block
    where the committed ``families.md`` has one, from ``results/seeds/seeds.csv``)."""
    names = list(dict.fromkeys(_read(folder / f"{FAMILIES_STEM}.csv")["family"]))
    meta = _meta(folder / names[0])
    sets = [(name, read_rows(folder / name)) for name in names]
    seeds = None
    if SEEDS_TITLE in (folder / f"{FAMILIES_STEM}.md").read_text(encoding="utf-8"):
        source = results / "seeds" / "seeds.csv"
        seeds = seeds_table(_read(source), portable_path(source))
    with labelled_methods(_labels(meta)):
        return write_families(
            folder, sets, list(meta["options"]["planners"]), seed=int(meta["options"]["seed"]),
            figures=False, seeds=seeds,
        )  # fmt: skip


def exp2_tables(folder: Path) -> list[Path]:
    """Experiment 2's tables of ``folder`` (its ``experiment.json`` names the planners it ran)."""
    from bench.studies.experiments import write_globality_table

    ran = json.loads((folder / "experiment.json").read_text(encoding="utf-8"))["run"]
    return write_globality_table(folder, ran)


def ablation_tables(folder: Path) -> list[Path]:
    """The ablation's table from ``ablation.csv`` and ``ablation_queries.csv``."""
    from bench.studies.ablation import ablation_table

    frame = _read(folder / "ablation.csv", dtype={"Episodes": str})  # text: "4600 (running)" too
    settings = json.loads((folder / "ablation.json").read_text(encoding="utf-8"))
    variants = list(dict.fromkeys(frame["Variant"]))
    table = ablation_table(
        frame,
        _read(folder / "ablation_queries.csv"),
        variants,
        settings["episodes"],
        settings["sets"][1:],
    )
    return write_table(folder, "ablation", table)


def finetune_tables(folder: Path) -> list[Path]:
    """The fine-tuning comparison: each run's best on val, and the candidates paired with the
    baseline (the one candidate of ``val_queries.csv`` that ``val_paired.csv`` does not pair)."""
    from bench.studies.compare_runs import best_table, paired_table

    written = write_table(folder, "val_compare", best_table(_read(folder / "val_compare.csv")))
    paired = _read(folder / "val_paired.csv")
    (baseline,) = set(_read(folder / "val_queries.csv")["candidate"]) - set(paired["candidate"])
    return written + write_table(folder, "val_paired", paired_table(paired, baseline))


def seeds_tables(folder: Path) -> list[Path]:
    """The seeds study's two tables from ``seeds.csv`` and ``c2.csv``."""
    from bench.studies.seeds import c2_report

    written = write_table(folder, "seeds", seeds_table(_read(folder / "seeds.csv")))
    return written + write_table(folder, "c2", c2_report(_read(folder / "c2.csv")))


def sensitivity_tables(folder: Path) -> list[Path]:
    """The cost-model sensitivity's two tables from ``sensitivity.csv`` and ``stability.csv``."""
    from bench.studies.sensitivity import sensitivity_table, stability_table

    written = write_table(folder, "sensitivity", sensitivity_table(_read(folder / "sensitivity.csv")))
    return written + write_table(folder, "stability", stability_table(_read(folder / "stability.csv")))


def scaling_tables(folder: Path) -> list[Path]:
    """The scaling fit from ``scaling.csv`` (the planners and seed its ``meta.json`` records), and
    the memory table where its rows have the memory column (a study made before it has none)."""
    from bench.harness.records import MEMORY_COLUMN
    from bench.studies.scaling import fit_table, growth_fits, measured_sides, memory_table

    meta = _meta(folder)
    options = meta["options"]
    import_plugins(options["plugins"], skip_broken=True)  # the planners whose set-up is fitted
    table = _read(folder / "scaling.csv")
    planners = list(options["planners"])
    fits = growth_fits(table, planners, int(options["seed"]))
    written = write_table(folder, "scaling_fit", fit_table(list(fits.values()), measured_sides(table)))
    if MEMORY_COLUMN in table:
        skipped = {p: (int(s["above_side"]), s["why"]) for p, s in meta.get("scaling_skipped", {}).items()}
        written += write_table(folder, "scaling_memory", memory_table(table, planners, skipped))
    return written


STUDIES = {
    "ablation/ablation.csv": ablation_tables,
    "finetune/val_compare.csv": finetune_tables,
    "seeds/seeds.csv": seeds_tables,
    "sensitivity/sensitivity.csv": sensitivity_tables,
    "scaling/scaling_fit.csv": scaling_tables,
}
"""A study's table file under ``results/`` -> what redraws that study's tables in its folder."""


def redraw(results: Path = RESULTS) -> list[Path]:
    """Redraw every table under ``results`` in place; returns the files written."""
    written = []
    for rows in sorted(results.rglob("runs.csv")):
        folder = rows.parent
        if (folder / "meta.json").is_file() and (folder / "tables").is_dir():
            written += run_tables(folder)
        if (folder / "experiment.json").is_file():
            written += exp2_tables(folder)
    for families in sorted(results.rglob(f"{FAMILIES_STEM}.csv")):
        written += families_tables(families.parent, results)
    for table, redraw_study in STUDIES.items():
        if (results / table).is_file():
            written += redraw_study((results / table).parent)
    return written


@exit_status
def main(argv: Sequence[str] | None = None) -> None:
    parser = OneLineParser(prog="python -m bench.studies.redraw", description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="?", type=Path, default=RESULTS, help="folder (default: results/)")
    args = parser.parse_args(argv)
    written = redraw(args.results)
    print(f"wrote {len(written)} files under {args.results} (git diff shows what changed)")


if __name__ == "__main__":
    sys.exit(main())
