"""Per-planner summary over queries: success, ratio to the optimum (mean with a bootstrap CI, p90,
share optimal), times (query time with a bootstrap CI and the repeats' spread, per-map set-up).

Why over queries: repeats of a planner on one query are timing repeats (same seed, same path),
so the unit of evidence is the query. Success is counted over the queries whose goal can be
reached at all (a finite optimum): a query no planner could solve says nothing about one; a
query is solved when every repeat solved it.
Ratios are over the successful queries only (a failure has no Cost); a query's ratio is the mean
over its successful repeats. The mean ratio's 95% interval is a percentile bootstrap that
resamples queries with a seeded generator, so the same ``runs.csv`` always gives the same
interval. A path is optimal when its ratio is at most 1 + 1e-9 (float rounding of equal Costs).

Times: a query's time is the median over its repeats (``time_s``, the query alone); the median
time is the median of those over queries, with a 95% percentile-bootstrap interval over queries;
``median_time_solved_s`` is the median over the solved queries only (a planner that fails fast, or
runs to the time limit, moves the median over all queries but not this one), and ``repeat_spread``
is the median over queries of the repeats' range divided by their median
(0 with one repeat). ``median_setup_s`` is the median of ``setup_s`` (the planner's per-map set-up,
the same on every row of a map), ``median_network_s`` that of ``network_s`` (the part of the query
time a learned heuristic's network took; NaN for a planner whose rows have none, or rows read from
a ``runs.csv`` written before the column). The median time is bold only when its interval lies wholly
below the next best's (:func:`bench.report.tables.clear_lowest`).

Learned-search measures (Neural A*, TransPath), for the planners that search the grid (the
compiled best-first search of :mod:`planners.search`: ``astar``, ``wastar``, ``h3dm``,
``dijkstra``, a learned heuristic's) in a run that has ``astar`` too: ``exp`` is the mean over the
reachable queries of ``max(0, 1 - expanded / astar's expanded)`` (the share of A*'s expansions
saved; a failure saves nothing), ``share_optimal`` the Opt of those papers, and ``hmean`` the
harmonic mean of the two. They are NaN for the other planners, whose ``expanded`` counts another
thing (a rollout's steps, a tree's samples).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from bench.report.tables import Table, best_mask, clear_lowest, display_name, write_table

BOOTSTRAP_RESAMPLES = 2000
OPTIMAL_TOLERANCE = 1e-9
"""A ratio <= 1 + this counts as optimal."""

READING = (
    "Success is over the queries with a reachable goal; ratios (mean with its 95% bootstrap "
    "interval, p90, share optimal: ratio <= 1 + 1e-9) are over the successful queries; median time "
    "over all queries, solved time over the successful ones."
)


@dataclass(frozen=True)
class PlannerSummary:
    """One planner's line. Ratio fields are NaN when no query succeeded."""

    planner: str
    method: str
    n_reachable: int
    n_success: int
    success_rate: float
    mean_ratio: float
    ratio_ci_low: float
    ratio_ci_high: float
    p90_ratio: float
    share_optimal: float
    median_time_s: float
    time_ci_low: float
    time_ci_high: float
    median_time_solved_s: float
    """The median time over the queries the planner solved (NaN when it solved none)."""
    repeat_spread: float
    median_setup_s: float
    median_network_s: float
    """The median ``network_s`` (NaN where the planner reports none)."""
    median_expanded: float
    exp: float
    """The share of A*'s expansions saved (module docstring); NaN where it does not apply."""
    hmean: float
    """The harmonic mean of ``share_optimal`` and ``exp``."""


SUMMARY_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(PlannerSummary))


def bootstrap_mean_ci(
    values: np.ndarray,
    seed: int,
    resamples: int = BOOTSTRAP_RESAMPLES,
    level: float = 0.95,
    statistic: Callable[..., np.ndarray] = np.mean,
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean (or ``statistic``, e.g. ``np.median``, called with
    ``axis=1``) of ``values``; ``(nan, nan)`` for no values."""
    values = np.asarray(values, dtype=np.float64)
    if len(values) == 0:
        return (float("nan"), float("nan"))
    rng = np.random.default_rng(seed)
    means = statistic(values[rng.integers(0, len(values), size=(resamples, len(values)))], axis=1)
    tail = (1.0 - level) / 2.0
    # an infinite value (a path dearer than a zero optimum) makes some resamples infinite: take
    # the resamples themselves, as interpolating between inf and a number gives nan
    method = "inverted_cdf" if np.isinf(values).any() else "linear"
    low, high = np.quantile(means, [tail, 1.0 - tail], method=method)
    return (float(low), float(high))


def query_times(rows: pd.DataFrame) -> tuple[pd.Series, pd.Series]:
    """Per query of ``rows`` (one planner's), indexed by (map, query): the median ``time_s`` over its
    repeats, and the repeats' range relative to that median."""
    grouped = rows.dropna(subset=["time_s"]).groupby(["map", "query"])["time_s"]
    median = grouped.median()
    spread = (grouped.max() - grouped.min()) / median.where(median > 0)
    return median, spread.fillna(0.0)


def paired_differences(minuend: pd.Series, subtrahend: pd.Series) -> pd.Series:
    """``minuend - subtrahend`` on the keys (index labels) where both have a value, in
    ``minuend``'s order: the per-query differences of a paired comparison, where a failed query
    has no ratio (NaN) and so drops out."""
    both = pd.concat({"minuend": minuend, "subtrahend": subtrahend}, axis=1, join="inner").dropna()
    return both["minuend"] - both["subtrahend"]


@dataclass(frozen=True)
class PairedComparison:
    """A paired comparison: the per-query ``differences`` (a Series keyed by query), their mean and
    its 95% percentile bootstrap interval (one resample draws whole queries)."""

    differences: pd.Series
    mean: float
    ci_low: float
    ci_high: float

    @classmethod
    def of(cls, differences: pd.Series, seed: int = 0) -> PairedComparison:
        """The comparison of these per-query differences (NaN mean and interval for none)."""
        low, high = bootstrap_mean_ci(differences.to_numpy(), seed)
        mean = float(differences.mean()) if len(differences) else float("nan")
        return cls(differences, mean, low, high)

    def __len__(self) -> int:
        return len(self.differences)


def paired_comparison(minuend: pd.Series, subtrahend: pd.Series, seed: int = 0) -> PairedComparison:
    """The one paired comparison of the suite (ablation, experiments, compare_runs): ``minuend -
    subtrahend`` on the queries where both have a value (:func:`paired_differences`), with the
    mean's bootstrap interval."""
    return PairedComparison.of(paired_differences(minuend, subtrahend), seed)


REFERENCE_SEARCH = "astar"
"""The planner whose expansions the learned-search measures count against."""


def searches_the_grid(planner: str) -> bool:
    """Whether ``planner`` is a registered best-first search of the grid (its ``expanded`` counts
    closed cells, comparable with A*'s)."""
    from planners.base import PlannerError
    from planners.registry import planner_class
    from planners.search import SearchPlanner

    try:
        found = planner_class(planner)
    except PlannerError:  # a plug-in this process has not imported
        return False
    return found is not None and issubclass(found, SearchPlanner)


def expansions_saved(mine: pd.DataFrame, runs: pd.DataFrame) -> float:
    """``exp`` of ``mine`` (one planner's rows) against :data:`REFERENCE_SEARCH`'s rows in ``runs``
    on the same reachable queries (module docstring); NaN without the reference's rows."""
    keys = ["map", "query"]
    reference = runs[(runs["planner"] == REFERENCE_SEARCH) & runs["optimum"].notna()]
    if reference.empty:
        return float("nan")
    theirs = reference.groupby(keys)["expanded"].median()
    reachable = mine[mine["optimum"].notna()]
    solved = reachable.groupby(keys)["success"].all()
    ours = reachable.groupby(keys)["expanded"].median()
    both = pd.concat({"theirs": theirs, "solved": solved}, axis=1, join="inner")
    both = both[both["theirs"].notna()]  # only a query without the reference's count drops out
    if both.empty:
        return float("nan")
    ours = ours.reindex(both.index)  # a failure row may have no count: it saves nothing anyway
    saved = (1.0 - ours / both["theirs"].where(both["theirs"] > 0)).clip(lower=0.0).fillna(0.0)
    return float(saved.where(both["solved"].astype(bool), 0.0).mean())


def harmonic_mean(a: float, b: float) -> float:
    """``2ab / (a + b)``; 0 when both are 0, NaN when either is."""
    if np.isnan(a) or np.isnan(b):
        return float("nan")
    return 0.0 if a + b == 0 else 2.0 * a * b / (a + b)


def summarize_planner(runs: pd.DataFrame, planner: str, seed: int = 0) -> PlannerSummary | None:
    """The summary of ``planner``'s rows in ``runs``; None when it has none."""
    mine = runs[runs["planner"] == planner]
    if mine.empty:
        return None
    reachable = mine[mine["optimum"].notna()]
    per_query = reachable.groupby(["map", "query"])["success"].all()
    # ratios over the solved queries only: a query with a failed repeat counts as a failure, so
    # none of its repeats' ratios enter the mean (the module docstring's rule)
    solved = per_query[per_query].index
    by_query = mine[mine["success"]].groupby(["map", "query"])["ratio"].mean()
    ratios = by_query[by_query.index.isin(solved)].dropna().to_numpy()
    low, high = bootstrap_mean_ci(ratios, seed)
    some = len(ratios) > 0
    by_query_time, spreads = query_times(mine)
    times = by_query_time.to_numpy()
    solved_times = by_query_time[by_query_time.index.isin(solved)].to_numpy()
    time_low, time_high = bootstrap_mean_ci(times, seed, statistic=np.median)
    setup = mine["setup_s"].dropna() if "setup_s" in mine else pd.Series(dtype=float)
    network = mine["network_s"].dropna() if "network_s" in mine else pd.Series(dtype=float)
    optimal = float(np.mean(ratios <= 1.0 + OPTIMAL_TOLERANCE)) if some else float("nan")
    saved = expansions_saved(mine, runs) if searches_the_grid(planner) else float("nan")
    return PlannerSummary(
        planner=planner,
        method=display_name(planner),
        n_reachable=len(per_query),
        n_success=int(per_query.sum()),
        success_rate=float(per_query.mean()) if len(per_query) else float("nan"),
        mean_ratio=float(ratios.mean()) if some else float("nan"),
        ratio_ci_low=low,
        ratio_ci_high=high,
        p90_ratio=float(np.quantile(ratios, 0.9)) if some else float("nan"),
        share_optimal=optimal,
        median_time_s=float(np.median(times)) if len(times) else float("nan"),
        time_ci_low=time_low,
        time_ci_high=time_high,
        median_time_solved_s=float(np.median(solved_times)) if len(solved_times) else float("nan"),
        repeat_spread=float(np.median(spreads)) if len(spreads) else float("nan"),
        median_setup_s=float(setup.median()) if len(setup) else float("nan"),
        median_network_s=float(network.median()) if len(network) else float("nan"),
        median_expanded=float(mine["expanded"].median()),
        exp=saved,
        hmean=harmonic_mean(optimal, saved),
    )


def summarize(runs: pd.DataFrame, planners: list[str], seed: int = 0) -> list[PlannerSummary]:
    """One :class:`PlannerSummary` per planner that has rows, in ``planners`` order."""
    return [line for line in (summarize_planner(runs, p, seed) for p in planners) if line is not None]


def fmt(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals; empty for NaN (infinity prints as ``inf``)."""
    return "" if np.isnan(value) else f"{value:.{digits}f}"


def percent(value: float) -> str:
    return "" if not np.isfinite(value) else f"{100 * value:.1f}%"


def interval(low: float, high: float) -> str:
    if np.isnan(low):
        return ""
    return f"[{fmt(low, 4)}, {fmt(high, 4)}]"


DISPLAY_COLUMNS: tuple[str, ...] = (
    "Method", "Success", "Mean ratio", "95% CI", "p90 ratio", "Optimal", "Median time (s)", "Time 95% CI",
    "Solved time (s)", "Set-up (s)", "Network (s)", "Median expanded", "Exp", "Hmean",
)  # fmt: skip
TIME_COLUMN = DISPLAY_COLUMNS.index("Median time (s)")


def display_cells(line: PlannerSummary) -> list[str]:
    """A summary line as displayed (success as ``k/n (p%)``)."""
    return [
        line.method,
        f"{line.n_success}/{line.n_reachable} ({percent(line.success_rate)})",
        fmt(line.mean_ratio, 4),
        interval(line.ratio_ci_low, line.ratio_ci_high),
        fmt(line.p90_ratio, 4),
        percent(line.share_optimal),
        fmt(line.median_time_s, 4),
        interval(line.time_ci_low, line.time_ci_high),
        fmt(line.median_time_solved_s, 4),
        fmt(line.median_setup_s, 4),
        fmt(line.median_network_s, 4),
        fmt(line.median_expanded, 0),
        percent(line.exp),
        percent(line.hmean),
    ]


def bold_best(lines: list[PlannerSummary], columns: dict[str, int]) -> set[tuple[int, int]]:
    """Cells to bold: the highest success, share optimal, Exp and Hmean, the lowest mean/p90 ratio,
    and the median time whose interval is clear of the next best's."""
    bold = set()
    for attr, column in columns.items():
        values = [getattr(line, attr) for line in lines]
        if attr == "median_time_s":
            marks = clear_lowest(values, [x.time_ci_low for x in lines], [x.time_ci_high for x in lines])
        else:
            marks = best_mask(values, highest=attr in ("success_rate", "share_optimal", "exp", "hmean"))
        bold |= {(i, column) for i, best in enumerate(marks) if best}
    return bold


BOLD_COLUMNS = {
    "success_rate": 1,
    "mean_ratio": 2,
    "p90_ratio": 4,
    "share_optimal": 5,
    "median_time_s": TIME_COLUMN,
    "exp": DISPLAY_COLUMNS.index("Exp"),
    "hmean": DISPLAY_COLUMNS.index("Hmean"),
}
"""Summary fields whose best is bold, and their display columns."""


def summary_table(lines: list[PlannerSummary]) -> Table:
    """The summary as a :class:`Table` (best of each measure in bold)."""
    bold = bold_best(lines, BOLD_COLUMNS)
    return Table(
        columns=DISPLAY_COLUMNS,
        cells=[display_cells(line) for line in lines],
        csv_columns=SUMMARY_COLUMNS,
        csv_rows=[list(asdict(line).values()) for line in lines],
        align="lrrlrrrlrrrrrr",
        bold=frozenset(bold),
        title="Summary over all queries",
        note=READING,
    )


def write_summary(runs: pd.DataFrame, planners: list[str], folder: str | Path, seed: int = 0) -> list[Path]:
    """Write ``summary.csv``, ``summary.tex`` (booktabs) and ``summary.md`` into ``folder``."""
    return write_table(folder, "summary", summary_table(summarize(runs, planners, seed)))
