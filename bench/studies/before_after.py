"""One learned planner with two weights files on the same test queries: what a retraining changed.

``python -m bench.studies.before_after --planner lopa --before lopa/weights/lopa.safetensors
--after runs/lopa_clone/selected.safetensors --out results/nogo_walls``

Made for claim C2's no-go encoding change (the shipped weights saw no-go cells as level ground in
the global view; weights trained since see them as walls), and usable for any two weights of one
planner: each is a harness run (:func:`bench.studies.seeds.evaluate_weights`, the seeds study's own
evaluation) into ``OUT/runs/before/`` and ``OUT/runs/after/`` (a rerun resumes them), and the two are
paired query by query on every family of ``--maps``.

Per family (and over all of them) ``before_after.{csv,tex,md}`` gives each side's success rate
and McNemar's exact test on which queries each solved; the mean penalised ratio (Cost/optimum, a
failure counted as :data:`~bench.report.seeds.FAIL_RATIO`, over the reachable queries) of each side
and after minus before with a bootstrap interval over the queries and a TOST verdict
(:mod:`bench.report.paired`); and after minus before in ratio on the queries both solved.

Read it with care: each side is one training seed, so a difference mixes what changed between the
recipes with the draw of the seed (``results/seeds/seeds.md`` shows how far seeds of one recipe
lie apart); on a family without no-go cells the encoding change cannot be what moved it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from bench.harness.meta import portable_path
from bench.report.paired import EQUIVALENCE_MARGIN, compare, mcnemar_p
from bench.report.seeds import FAIL_RATIO
from bench.report.tables import Table, formatted_frame_table, write_table
from bench.studies.seeds import FAMILY_TESTS, encoding_text, evaluate_weights, query_values
from lopa.planner.agents import LEARNED_NAMES
from terrain.plumbing.command import RESUME, OneLineParser, exit_status
from terrain.plumbing.errors import LopaBenchError
from terrain.plumbing.files import atomic_write_text
from terrain.plumbing.text import split_commas

SIDES = ("before", "after")
KEYS = ["family", "map", "query"]


class BeforeAfterError(LopaBenchError):
    """The two runs cannot be paired (different queries, missing weights)."""


def paired_values(before: pd.DataFrame, after: pd.DataFrame) -> pd.DataFrame:
    """One row per reachable query of both runs: ``solved_*``, ``value_*`` (penalised ratio) and
    ``ratio_*`` of each side; :class:`BeforeAfterError` when the runs did not answer the same queries."""
    columns = [*KEYS, "solved", "value", "ratio"]
    sides = [query_values(rows.assign(seed=0))[columns] for rows in (before, after)]
    both = sides[0].merge(sides[1], on=KEYS, how="outer", suffixes=("_before", "_after"), indicator=True)
    unpaired = both[both["_merge"] != "both"]
    if len(unpaired):
        first = unpaired.iloc[0]
        raise BeforeAfterError(
            f"{len(unpaired)} queries are in one run only (first: {first['family']} {first['map']} "
            f"{first['query']}); both sides must answer the same queries"
        )
    return both.drop(columns="_merge")


def family_rows(values: pd.DataFrame) -> pd.DataFrame:
    """After minus before per family and over ``all`` (see the module docstring for the columns)."""
    rows = []
    for family in [*dict.fromkeys(values["family"]), "all"]:
        part = values if family == "all" else values[values["family"] == family]
        solved_b, solved_a = part["solved_before"].to_numpy(bool), part["solved_after"].to_numpy(bool)
        found = compare(part["value_after"].to_numpy(), part["value_before"].to_numpy())
        both = solved_b & solved_a
        ratio = (
            compare(part["ratio_after"].to_numpy()[both], part["ratio_before"].to_numpy()[both])
            if both.any()
            else None
        )
        rows.append(
            {
                "family": family, "queries": len(part),
                "success_before": solved_b.mean(), "success_after": solved_a.mean(),
                "mcnemar_p": mcnemar_p(solved_a, solved_b),
                "penalised_before": part["value_before"].mean(),
                "penalised_after": part["value_after"].mean(),
                "difference": found.difference, "ci_low": found.low, "ci_high": found.high,
                "verdict": found.verdict("after", "before"), "both_solved": int(both.sum()),
                "ratio_difference": ratio.difference if ratio else np.nan,
                "ratio_low": ratio.low if ratio else np.nan, "ratio_high": ratio.high if ratio else np.nan,
            }
        )  # fmt: skip
    return pd.DataFrame(rows)


def _ratio_cell(row) -> str:
    """After minus before in ratio on the queries both solved, or ``-`` where there are none."""
    if not row.both_solved:
        return "- (0)"
    return f"{row.ratio_difference:+.4f} [{row.ratio_low:+.4f}, {row.ratio_high:+.4f}] ({row.both_solved})"


def report(table: pd.DataFrame, planner: str, encodings: dict[str, str]) -> Table:
    """The table of :func:`family_rows`, for ``planner``, with each side's view encoding in the note."""
    rows = [
        [row.family, str(row.queries), f"{100 * row.success_before:.1f} / {100 * row.success_after:.1f}",
         f"{row.mcnemar_p:.3g}", f"{row.penalised_before:.4f} / {row.penalised_after:.4f}",
         f"{row.difference:+.4f} [{row.ci_low:+.4f}, {row.ci_high:+.4f}]", row.verdict,
         _ratio_cell(row)]
        for row in table.itertuples()
    ]  # fmt: skip
    columns = (
        "Family", "Queries", "Success % before / after", "McNemar p", "Penalised before / after",
        "After - before [95%]", "Verdict", "Ratio, both solved [95%] (n)",
    )  # fmt: skip
    return formatted_frame_table(
        table, columns, rows, "lrrrrrlr",
        title=f"{planner}: after minus before on the same queries, penalised ratio",
        note=(
            f"Before: {encodings['before']}; after: {encodings['after']}. Negative means the after weights' "
            f"paths are cheaper (a failure counts {FAIL_RATIO:g}). Interval: bootstrap over the queries; "
            f"equal means within +-{EQUIVALENCE_MARGIN:g} by TOST. McNemar: exact test on which queries "
            "each side solved. Each side is one training seed: a difference mixes the recipes' change with "
            "the seed's draw."
        ),
    )  # fmt: skip


@exit_status(interrupted=RESUME)
def main(argv: list[str] | None = None) -> None:
    parser = OneLineParser(prog="python -m bench.studies.before_after", description=__doc__.splitlines()[0])
    parser.add_argument("--planner", required=True, choices=LEARNED_NAMES, help="the learned planner")
    parser.add_argument("--before", type=Path, required=True, help="weights file (.safetensors) before")
    parser.add_argument("--after", type=Path, required=True, help="weights file (.safetensors) after")
    parser.add_argument("--maps", default=",".join(FAMILY_TESTS), help="test sets, comma-separated")
    parser.add_argument("--queries", default="all", help="query ids, as bench.run's --queries")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, required=True, help="output folder (the two runs are kept there)")
    args = parser.parse_args(argv)

    weights = {"before": args.before, "after": args.after}
    for side, path in weights.items():
        if not path.is_file():
            raise BeforeAfterError(f"{path}: --{side} weights file not found")
    encodings = {side: encoding_text(path) for side, path in weights.items()}
    runs = {
        side: evaluate_weights(
            args.planner, path, args.maps, args.out / "runs" / side, args.workers, args.queries
        )
        for side, path in weights.items()
    }
    table = family_rows(paired_values(runs["before"], runs["after"]))
    written = write_table(args.out, "before_after", report(table, args.planner, encodings))
    files = {
        side: {"file": portable_path(path), "view_encoding": encodings[side]}
        for side, path in weights.items()
    }
    record = {"planner": args.planner, "maps": split_commas(args.maps), "weights": files}
    atomic_write_text(args.out / "before_after.json", json.dumps(record, indent=2) + "\n")
    for path in [*written, args.out / "before_after.json"]:
        print(path)


if __name__ == "__main__":
    raise SystemExit(main())
