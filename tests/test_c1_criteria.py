"""Claim C1's two verdicts per run, success that holds and a mean ratio that holds, read off the
planner's rollout and (where it was logged) the paper's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from bench.studies.experiments import experiment1_progress
from lopa.train.runlog import sustained_ratio_episode


def exp1_run(root: Path, evals: pd.DataFrame, episodes: int = 10) -> Path:
    """A started experiment-1 run of lopa, seed 0, where the progress report looks for it
    (``root/runs/lopa_seed0``): ``episodes`` logged episodes and the evaluation log ``evals``."""
    run = root / "runs" / "lopa_seed0"
    run.mkdir(parents=True)
    pd.DataFrame({"episode": range(episodes)}).to_csv(run / "episodes.csv", index=False)
    evals.to_csv(run / "eval.csv", index=False)
    return run


SUCCESS = "greedy success >= 0.9 from episode"
RATIO_15, RATIO_125 = "mean ratio <= 1.5 from episode", "mean ratio <= 1.25 from episode"
PAPER_SUCCESS = "paper rollout: success >= 0.9 from episode"
PAPER_15, PAPER_125 = (f"paper rollout: {column}" for column in (RATIO_15, RATIO_125))


def progress(root: Path, *columns: str) -> tuple[str, ...]:
    """These columns of experiment 1's progress line of that run (10 episodes asked for)."""
    (row,) = experiment1_progress(root, ["lopa"], [0], episodes=10).to_dict("records")
    return tuple(row[column] for column in columns)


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
    assert progress(tmp_path, SUCCESS, RATIO_15, RATIO_125) == ("2", "4", "8")


def test_progress_reads_c1_off_the_paper_rollout_when_it_was_logged(tmp_path) -> None:
    evals = pd.DataFrame({"episode": [2, 4, 6, 8], "success_rate": [1.0] * 4, "mean_ratio": [1.1] * 4})
    run = exp1_run(tmp_path, evals)
    assert progress(tmp_path, PAPER_SUCCESS, PAPER_15) == ("not logged", "not logged")
    resumed = evals.assign(paper_success_rate=[np.nan, np.nan, 1.0, 1.0], paper_mean_ratio=np.nan)
    resumed.to_csv(run / "eval.csv", index=False)  # an old run resumed with the paper rollout
    assert progress(tmp_path, PAPER_SUCCESS, PAPER_125) == ("6", "never")
    paper = {"paper_success_rate": [0.2, 0.95, 0.8, 0.9], "paper_mean_ratio": [3.0, 1.2, 1.3, 1.2]}
    evals.assign(**paper).to_csv(run / "eval.csv", index=False)
    assert progress(tmp_path, SUCCESS, PAPER_SUCCESS, PAPER_125, PAPER_15) == ("2", "8", "8", "4")


def test_a_run_not_started_is_not_started_on_the_paper_rollout_too(tmp_path) -> None:
    assert progress(tmp_path, PAPER_SUCCESS, SUCCESS) == ("not started", "not started")
