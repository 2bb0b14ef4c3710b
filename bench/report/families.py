"""Across terrain families: one table and two figures over the sets of a several-set run.

``families.csv/.tex/.md``: per family (one map set) and planner, the summary of
:mod:`bench.report.summary` (success over reachable queries; mean ratio with its 95% interval, p90
ratio and share optimal over successes; median query time with its interval, per-map set-up time),
the best of each measure within a family in bold. ``figures/families_ratio.png``: a heatmap of the
mean ratio (planner x family); ``figures/families_success.png``: success per family, one bar per
planner.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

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

FAMILIES_STEM = "families"


def family_lines(sets: Sequence[tuple[str, pd.DataFrame]], planners: list[str], seed: int = 0) -> list:
    """``(family, [PlannerSummary, ...])`` per set, in the run's order."""
    return [(name, summarize(runs, planners, seed)) for name, runs in sets]


def families_table(lines: list[tuple[str, list[PlannerSummary]]]) -> Table:
    """One row per (family, planner); the best value of each measure within a family in bold."""
    cells, raw, bold = [], [], set()
    for family, summaries in lines:
        offset = len(cells)
        marks = bold_best(summaries, {attr: column + 1 for attr, column in BOLD_COLUMNS.items()})
        bold |= {(offset + i, j) for i, j in marks}
        for line in summaries:
            cells.append([family, *display_cells(line)[:-1]])
            raw.append([family, *list(asdict(line).values())[:-1]])
    columns = ("Family", *DISPLAY_COLUMNS[:-1])
    csv_columns = ("family", *SUMMARY_COLUMNS[:-1])
    return Table(
        columns,
        cells,
        csv_columns,
        raw,
        "llrrlrrrlr",
        frozenset(bold),
        "Planners across terrain families",
        READING,
    )


def _matrix(lines, planners: list[str], attr: str) -> np.ndarray:
    values = np.full((len(planners), len(lines)), np.nan)
    for j, (_, summaries) in enumerate(lines):
        for line in summaries:
            values[planners.index(line.planner), j] = getattr(line, attr)
    return values


def draw_ratio_heatmap(lines, planners: list[str]):
    """Mean ratio to the optimum, planner (rows) x family (columns), each cell labelled."""
    import matplotlib.pyplot as plt

    values = _matrix(lines, planners, "mean_ratio")
    fig, ax = plt.subplots(figsize=(1.6 * len(lines) + 2.5, 0.55 * len(planners) + 1.8))
    image = ax.imshow(values, cmap="viridis_r", aspect="auto")
    ax.set_xticks(range(len(lines)), [family for family, _ in lines])
    ax.set_yticks(range(len(planners)), [display_name(p) for p in planners])
    for (i, j), value in np.ndenumerate(values):
        if np.isnan(value):
            ax.text(j, i, "no success", ha="center", va="center", fontsize=8, color="0.4")
            continue
        light = image.norm(value) < 0.5  # viridis_r is light for low values
        ax.text(j, i, f"{value:.3f}", ha="center", va="center", fontsize=8, color="k" if light else "w")
    fig.colorbar(image, ax=ax, label="mean Cost / optimum (successes)")
    ax.set_title("Mean ratio to the optimum per family")
    fig.tight_layout()
    return fig


def draw_success_bars(lines, planners: list[str]):
    """Success rate (over reachable queries) per family, one bar per planner."""
    import matplotlib.pyplot as plt

    values = _matrix(lines, planners, "success_rate")
    fig, ax = plt.subplots(figsize=(1.8 * len(lines) + 3.5, 4.0))
    width = 0.8 / max(1, len(planners))
    x = np.arange(len(lines))
    for i, planner in enumerate(planners):
        ax.bar(
            x + (i - (len(planners) - 1) / 2) * width,
            100 * np.nan_to_num(values[i]),
            width,
            label=display_name(planner),
        )
    ax.set_xticks(x, [family for family, _ in lines])
    ax.set_ylabel("success (% of reachable queries)")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(axis="y", alpha=0.3)
    ax.set_title("Success per family")
    fig.tight_layout()
    return fig


def write_families(
    out: str | Path,
    sets: Sequence[tuple[str, pd.DataFrame]],
    planners: list[str],
    seed: int = 0,
    figures: bool = True,
) -> list[Path]:
    """Write ``families.csv/.tex/.md`` and (``figures``) the two figures under ``out``."""
    out = Path(out)
    present = {p for _, runs in sets for p in runs["planner"].unique()}
    planners = [p for p in planners if p in present] + sorted(present - set(planners))
    lines = family_lines(sets, planners, seed)
    written = write_table(out, FAMILIES_STEM, families_table(lines))
    if figures and planners:
        from bench.report.figures import save_png

        written.append(save_png(draw_ratio_heatmap(lines, planners), out / "figures" / "families_ratio.png"))
        written.append(save_png(draw_success_bars(lines, planners), out / "figures" / "families_success.png"))
    return written
