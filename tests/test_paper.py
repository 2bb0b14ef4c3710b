"""The paper's tables beside ours (:mod:`bench.report.paper`), against the committed results."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from bench.harness.records import read_rows
from bench.report.paper import COMPARISON_COLUMNS, comparison, load_paper_tables

RESULTS = Path(__file__).resolve().parents[1] / "results" / "families" / "test"


def committed_runs() -> tuple[pd.DataFrame, list[str]]:
    runs = read_rows(RESULTS)  # the harness's reader: a runs.csv written before the added columns too
    return runs, json.loads((RESULTS / "meta.json").read_text())["options"]["planners"]


def test_the_comparison_of_the_committed_runs_is_the_committed_table():
    runs, planners = committed_runs()
    ours = pd.DataFrame(comparison(runs, planners), columns=list(COMPARISON_COLUMNS)).fillna(value=np.nan)
    committed = pd.read_csv(RESULTS / "tables" / "paper_vs_ours.csv")
    pd.testing.assert_frame_equal(ours, committed, check_dtype=False)


def test_every_paper_method_is_listed_and_our_extra_planners_after_them():
    runs, planners = committed_runs()
    records = pd.DataFrame(comparison(runs, planners))
    paper = load_paper_tables()
    for case, theirs in paper.groupby("case"):
        listed = list(records[records["case"] == case]["method"])
        assert listed[: len(theirs)] == list(theirs["method"])  # the paper's methods first, in its order
        extra = records[(records["case"] == case) & ~records["method"].isin(theirs["method"])]
        assert len(extra) and extra["paper_sum"].isna().all() and extra["ours_sum"].notna().any()
        mine = records[(records["case"] == case) & records["method"].isin(theirs["method"])]
        np.testing.assert_allclose(mine["paper_sum"], theirs["sum"])
