"""Across terrain families: one table and two figures over the sets of a several-set run.

``families.csv/.tex/.md``: per family (one map set) and planner, the summary of
:mod:`bench.report.summary` (success over reachable queries; mean ratio with its 95% interval, p90
ratio and share optimal over successes; median query time with its interval, per-map set-up time,
a learned heuristic's network time),
the best of each measure within a family in bold. ``figures/families_ratio.png``: a heatmap of the
mean ratio (planner x family) over each planner's own successes, each cell with its success count;
``figures/families_success.png``: success per family, one bar per planner with its 95% Wilson
interval (a 0% bar shows as its interval and a mark at zero). Both also as PDF.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from bench.report.summary import (
    BOLD_COLUMNS,
    DISPLAY_COLUMNS,
    READING,
    SUMMARY_COLUMNS,
    PlannerSummary,
    bold_best,
    display_cells,
    summarize,
)
from bench.report.tables import Table, display_name, write_table

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FamilyLines = Sequence[tuple[str, Sequence[PlannerSummary]]]
"""Per family, in order: its name and its planners' summaries."""

FAMILIES_STEM = "families"


def family_lines(sets: Sequence[tuple[str, pd.DataFrame]], planners: list[str], seed: int = 0) -> list:
    """``(family, [PlannerSummary, ...])`` per set, in the run's order."""
    return [(name, summarize(runs, planners, seed)) for name, runs in sets]


FAMILY_FIELDS = tuple(name for name in SUMMARY_COLUMNS if name != "median_expanded")
"""The summary's fields in ``families.csv``: all but the median expanded cells (which differ by map
size more than by planner)."""
FAMILY_COLUMNS = tuple(name for name in DISPLAY_COLUMNS if name != "Median expanded")


def families_table(lines: list[tuple[str, list[PlannerSummary]]]) -> Table:
    """One row per (family, planner); the best value of each measure within a family in bold."""
    cells, raw, bold = [], [], set()
    for family, summaries in lines:
        offset = len(cells)
        where = {
            attr: 1 + FAMILY_COLUMNS.index(DISPLAY_COLUMNS[column]) for attr, column in BOLD_COLUMNS.items()
        }
        bold |= {(offset + i, j) for i, j in bold_best(summaries, where)}
        for line in summaries:
            shown, fields = dict(zip(DISPLAY_COLUMNS, display_cells(line), strict=True)), asdict(line)
            cells.append([family, *(shown[name] for name in FAMILY_COLUMNS)])
            raw.append([family, *(fields[name] for name in FAMILY_FIELDS)])
    columns = ("Family", *FAMILY_COLUMNS)
    csv_columns = ("family", *FAMILY_FIELDS)
    return Table(
        columns,
        cells,
        csv_columns,
        raw,
        "llrrlrrrlrrrrr",
        frozenset(bold),
        "Planners across terrain families",
        READING,
        keys=2,
    )


def _matrix(lines: FamilyLines, planners: list[str], attr: str) -> np.ndarray:
    values = np.full((len(planners), len(lines)), np.nan)
    for j, (_, summaries) in enumerate(lines):
        for line in summaries:
            values[planners.index(line.planner), j] = getattr(line, attr)
    return values


WILSON_Z = 1.959963984540054
"""The normal quantile of a two-sided 95% interval."""


def wilson_interval(successes: np.ndarray, trials: np.ndarray, z: float = WILSON_Z) -> tuple:
    """The Wilson score interval ``(low, high)`` of a binomial proportion, elementwise; NaN for no trials."""
    n = np.asarray(trials, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.asarray(successes, dtype=float) / n
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return np.clip(centre - half, 0.0, 1.0), np.clip(centre + half, 0.0, 1.0)


def draw_ratio_heatmap(lines: FamilyLines, planners: list[str]) -> Figure:
    """Mean ratio to the optimum over each planner's own successes, planner (rows) x family
    (columns); each cell shows the mean and ``successes/reachable`` under it."""
    import matplotlib.pyplot as plt

    values = _matrix(lines, planners, "mean_ratio")
    solved, reachable = _matrix(lines, planners, "n_success"), _matrix(lines, planners, "n_reachable")
    fig, ax = plt.subplots(figsize=(1.8 * len(lines) + 3.0, 0.7 * len(planners) + 1.8))
    image = ax.imshow(values, cmap="viridis_r", aspect="auto")
    ax.set_xticks(range(len(lines)), [family for family, _ in lines])
    ax.set_yticks(range(len(planners)), [display_name(p) for p in planners])
    for (i, j), value in np.ndenumerate(values):
        count = "" if np.isnan(reachable[i, j]) else f"\n{solved[i, j]:.0f}/{reachable[i, j]:.0f}"
        if np.isnan(value):
            ax.text(j, i, f"no success{count}", ha="center", va="center", fontsize=9, color="0.4")
            continue
        light = image.norm(value) < 0.5  # viridis_r is light for low values
        colour = "k" if light else "w"
        ax.text(j, i, f"{value:.3f}{count}", ha="center", va="center", fontsize=9, color=colour)
    fig.colorbar(image, ax=ax, label="mean Cost / optimum")
    ax.set_title("Mean ratio to the optimum over each planner's successes\n(solved/reachable in each cell)")
    fig.tight_layout()
    return fig


def draw_success_bars(lines: FamilyLines, planners: list[str]) -> Figure:
    """Success rate (over reachable queries) per family, one bar per planner with its 95% Wilson
    interval; a bar of 0% still shows, as its interval and a mark on the axis."""
    import matplotlib.pyplot as plt

    from bench.report.figures import planner_colours

    values = _matrix(lines, planners, "success_rate")
    low, high = wilson_interval(
        _matrix(lines, planners, "n_success"), _matrix(lines, planners, "n_reachable")
    )
    colours = planner_colours(planners)
    fig, ax = plt.subplots(figsize=(1.9 * len(lines) + 3.8, 4.4))
    width = 0.8 / max(1, len(planners))
    x = np.arange(len(lines))
    for i, planner in enumerate(planners):
        where = x + (i - (len(planners) - 1) / 2) * width
        shown = 100 * np.nan_to_num(values[i])
        ax.bar(where, shown, width, color=colours[planner], label=display_name(planner))
        errors = np.clip(np.nan_to_num(100 * np.vstack([values[i] - low[i], high[i] - values[i]])), 0, None)
        ax.errorbar(where, shown, yerr=errors, fmt="none", ecolor="k", elinewidth=0.8, capsize=2)
        zero = shown == 0
        ax.plot(where[zero], shown[zero], "_", color=colours[planner], markersize=10, markeredgewidth=2)
    ax.set_xticks(x, [family for family, _ in lines])
    ax.set_ylabel("success (% of reachable queries)")
    ax.set_ylim(-2, 105)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(axis="y", alpha=0.3)
    ax.set_title("Success per family (95% Wilson intervals)")
    fig.tight_layout()
    return fig


def write_families(
    out: str | Path,
    sets: Sequence[tuple[str, pd.DataFrame]],
    planners: list[str],
    seed: int = 0,
    figures: bool = True,
    seeds: Table | None = None,
) -> list[Path]:
    """Write ``families.csv/.tex/.md`` and (``figures``) the two figures under ``out``; ``seeds``
    (:func:`bench.report.seeds.seeds_table`) is shown under the families table in ``.md`` and ``.tex``."""
    out = Path(out)
    present = {p for _, runs in sets for p in runs["planner"].unique()}
    planners = [p for p in planners if p in present] + sorted(present - set(planners))
    lines = family_lines(sets, planners, seed)
    after = [("seeds", seeds)] if seeds is not None else []
    written = write_table(out, FAMILIES_STEM, families_table(lines), after)
    if figures and planners:
        from terrain.plumbing.files import save_figure

        written += save_figure(draw_ratio_heatmap(lines, planners), out / "figures" / "families_ratio.png")
        written += save_figure(draw_success_bars(lines, planners), out / "figures" / "families_success.png")
    return written
