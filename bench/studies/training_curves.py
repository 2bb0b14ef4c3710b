"""Fig. 4 of the paper: training curves of LOPA beside dueling-DQN on one map (experiment 1).

Each training run's ``episodes.csv`` (written by :class:`lopa.train.dqn.Trainer`) is cut into
consecutive windows of ``window`` episodes; per window we take the mean return ("reward"), the
mean number of steps and the number of failed episodes (those that did not reach the target
within the step limit). One column per method, one row per quantity; with several seeds the
line is the mean over seeds and the band spans the seeds' minimum to maximum, and each seed is
also drawn as a thin line so that single unstable runs stay visible (the paper's point).
"""

from __future__ import annotations

import textwrap

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from bench.report.tables import display_name  # noqa: E402

QUANTITIES = (("reward", "reward (mean per window)"), ("steps", "steps (mean per window)"),
              ("failed", "failed episodes per window"))  # fmt: skip
METHOD_TITLES = {"dqn": "dueling-DQN (whole map)", "lopa": "LOPA"}


def windowed(episodes: pd.DataFrame, window: int) -> pd.DataFrame:
    """Per window of ``window`` episodes: ``episode`` (window end), ``reward``, ``steps``, ``failed``.

    The last window may be partial; it is kept (its ``failed`` count is of fewer episodes).
    """
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    frame = episodes.sort_values("episode").reset_index(drop=True)
    success = frame["success"].astype(str).str.lower() == "true"
    block = np.arange(len(frame)) // window
    grouped = pd.DataFrame(
        {
            "block": block,
            "episode": frame["episode"] + 1,
            "reward": frame["return"].astype(float),
            "steps": frame["steps"].astype(float),
            "failed": (~success).astype(int),
        }
    ).groupby("block")
    return pd.DataFrame(
        {
            "episode": grouped["episode"].max(),
            "reward": grouped["reward"].mean(),
            "steps": grouped["steps"].mean(),
            "failed": grouped["failed"].sum(),
        }
    ).reset_index(drop=True)


def draw_training_curves(
    logs: dict[str, dict[int, pd.DataFrame]], window: int, title: str, max_steps: int | None = None
) -> plt.Figure:
    """The figure: ``logs[method][seed]`` is a run's episodes table; methods become columns."""
    methods = list(logs)
    fig, axes = plt.subplots(len(QUANTITIES), len(methods), figsize=(5.5 * len(methods), 8), squeeze=False)
    for col, method in enumerate(methods):
        runs = {seed: windowed(frame, window) for seed, frame in sorted(logs[method].items()) if len(frame)}
        for row, (quantity, label) in enumerate(QUANTITIES):
            ax = axes[row, col]
            if runs:
                length = min(len(w) for w in runs.values())
                x = next(iter(runs.values()))["episode"].to_numpy()[:length]
                values = np.array([w[quantity].to_numpy()[:length] for w in runs.values()])
                for seed, series in zip(runs, values, strict=True):
                    ax.plot(x, series, lw=0.6, alpha=0.5, label=f"seed {seed}" if len(runs) > 1 else None)
                ax.plot(
                    x, values.mean(axis=0), lw=1.8, color="black", label="mean" if len(runs) > 1 else None
                )
                if len(runs) > 1:
                    ax.fill_between(x, values.min(axis=0), values.max(axis=0), color="grey", alpha=0.25)
            if quantity == "steps" and max_steps:
                ax.axhline(max_steps, color="red", lw=0.8, ls="--")
            if quantity == "failed":
                ax.set_ylim(-0.5, window + 0.5)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            if row == 0:
                ax.set_title(METHOD_TITLES.get(method, display_name(method)))
            if row == len(QUANTITIES) - 1:
                ax.set_xlabel("episode")
            if len(runs) > 1 and row == 0:
                ax.legend(fontsize=7)
    width = 60 * len(methods)
    fig.suptitle("\n".join(textwrap.fill(line, width) for line in title.splitlines()), fontsize=9)
    fig.tight_layout()
    return fig
