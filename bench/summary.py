"""Per-planner summary over all queries: success rate, ratio to the optimum with a bootstrap CI, times.

Why over queries: repeats of a planner on one query are timing repeats (same seed, same path),
so the unit of evidence is the query. A query's ratio is the mean over its successful repeats;
the mean ratio's 95% interval is a percentile bootstrap that resamples queries with a seeded
generator, so the same ``runs.csv`` always gives the same interval. Queries with no optimum
(unreachable goal) or where the planner failed carry no ratio and are left out of the mean;
the success rate (over all rows) tells how many.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from bench.records import atomic_write_text, csv_text
from bench.tables import display_name, tex_escape

BOOTSTRAP_RESAMPLES = 2000
SUMMARY_COLUMNS: tuple[str, ...] = (
    "planner",
    "method",
    "n",
    "success_rate",
    "mean_ratio",
    "ratio_ci_low",
    "ratio_ci_high",
    "median_time_s",
    "median_expanded",
)


@dataclass(frozen=True)
class PlannerSummary:
    """One planner's line. ``n`` counts queries; ratio fields are NaN when no query succeeded."""

    planner: str
    method: str
    n: int
    success_rate: float
    mean_ratio: float
    ratio_ci_low: float
    ratio_ci_high: float
    median_time_s: float
    median_expanded: float


def bootstrap_mean_ci(
    values: np.ndarray, seed: int, resamples: int = BOOTSTRAP_RESAMPLES, level: float = 0.95
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``values``; ``(nan, nan)`` for no values."""
    values = np.asarray(values, dtype=np.float64)
    if len(values) == 0:
        return (float("nan"), float("nan"))
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, len(values), size=(resamples, len(values)))].mean(axis=1)
    tail = (1.0 - level) / 2.0
    low, high = np.quantile(means, [tail, 1.0 - tail])
    return (float(low), float(high))


def summarize(runs: pd.DataFrame, planners: list[str], seed: int = 0) -> list[PlannerSummary]:
    """One :class:`PlannerSummary` per planner that has rows, in ``planners`` order."""
    lines = []
    for planner in planners:
        mine = runs[runs["planner"] == planner]
        if mine.empty:
            continue
        per_query = mine[mine["success"]].groupby(["map", "query"])["ratio"].mean().dropna()
        ratios = per_query.to_numpy()
        low, high = bootstrap_mean_ci(ratios, seed)
        lines.append(
            PlannerSummary(
                planner=planner,
                method=display_name(planner),
                n=int(mine[["map", "query"]].drop_duplicates().shape[0]),
                success_rate=float(mine["success"].mean()),
                mean_ratio=float(ratios.mean()) if len(ratios) else float("nan"),
                ratio_ci_low=low,
                ratio_ci_high=high,
                median_time_s=float(mine["time_s"].median()),
                median_expanded=float(mine["expanded"].median()),
            )
        )
    return lines


def _fmt(value: float, digits: int) -> str:
    return "" if not np.isfinite(value) else f"{value:.{digits}f}"


def _display_cells(line: PlannerSummary) -> list[str]:
    ci = (
        f"[{_fmt(line.ratio_ci_low, 4)}, {_fmt(line.ratio_ci_high, 4)}]"
        if np.isfinite(line.ratio_ci_low)
        else ""
    )
    return [
        line.method,
        str(line.n),
        f"{100 * line.success_rate:.1f}%",
        _fmt(line.mean_ratio, 4),
        ci,
        _fmt(line.median_time_s, 4),
        _fmt(line.median_expanded, 0),
    ]


_DISPLAY_HEADER = ("Method", "n", "Success", "Mean ratio", "95% CI", "Median time (s)", "Median expanded")


def write_summary(runs: pd.DataFrame, planners: list[str], folder: str | Path, seed: int = 0) -> list[Path]:
    """Write ``summary.csv``, ``summary.tex`` (booktabs) and ``summary.md`` into ``folder``."""
    folder = Path(folder)
    lines = summarize(runs, planners, seed)
    csv_rows = [[_csv_cell(v) for v in asdict(line).values()] for line in lines]
    md = ["| " + " | ".join(_DISPLAY_HEADER) + " |", "|---|---:|---:|---:|---|---:|---:|"]
    md += ["| " + " | ".join(_display_cells(line)) + " |" for line in lines]
    tex = [
        r"% requires \usepackage{booktabs}",
        r"\begin{tabular}{lrrrlrr}",
        r"\toprule",
        " & ".join(tex_escape(h) for h in _DISPLAY_HEADER) + r" \\",
        r"\midrule",
    ]
    tex += [" & ".join(tex_escape(c) for c in _display_cells(line)) + r" \\" for line in lines]
    tex += [r"\bottomrule", r"\end{tabular}"]
    return [
        atomic_write_text(folder / "summary.csv", csv_text(SUMMARY_COLUMNS, csv_rows)),
        atomic_write_text(folder / "summary.tex", "\n".join(tex) + "\n"),
        atomic_write_text(folder / "summary.md", "\n".join(md) + "\n"),
    ]


def _csv_cell(value: object) -> str:
    if isinstance(value, float):
        return repr(value) if np.isfinite(value) else ""
    return str(value)
