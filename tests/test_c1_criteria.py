"""Claim C1's two verdicts per run: success that holds, and a mean ratio that holds."""

from __future__ import annotations

import numpy as np
import pandas as pd
from conftest import exp1_run

from bench.studies.experiments import experiment1_progress
from lopa.train.runlog import sustained_ratio_episode


def test_the_ratio_verdict_is_the_first_episode_after_the_last_breach() -> None:
    evals = pd.DataFrame({"episode": [100, 200, 300, 400], "mean_ratio": [4.2, 1.2, 1.6, 1.1]})
    assert sustained_ratio_episode(evals, 1.25) == 400
    assert sustained_ratio_episode(evals, 1.6) == 200
    assert sustained_ratio_episode(evals, 1.05) is None
    unsolved = evals.assign(mean_ratio=[1.1, 1.1, np.nan, 1.1])  # nothing solved: no ratio, no hold
    assert sustained_ratio_episode(unsolved, 1.25) == 400


def test_progress_reports_both_criteria(tmp_path) -> None:
    evals = pd.DataFrame(
        {"episode": [2, 4, 6, 8], "success_rate": [0.95, 1.0, 1.0, 1.0], "mean_ratio": [4.1, 1.4, 1.3, 1.2]}
    )
    exp1_run(tmp_path, evals)
    (row,) = experiment1_progress(tmp_path, ["lopa"], [0], episodes=10).to_dict("records")
    assert row["greedy success >= 0.9 from episode"] == "2"
    assert row["mean ratio <= 1.5 from episode"] == "4"
    assert row["mean ratio <= 1.25 from episode"] == "8"
