"""The paper's per-case tables (Tables III-VI) from ``runs.csv`` rows, as CSV, LaTeX and Markdown.

A table has one row per planner: Method, Energy (kJ), Distance (m), Sum, Time (s). With timing
repeats the time is the median over the repeats, and the path metrics are those of the first
successful repeat (repeats of a planner use one seed, so their paths agree). The best Sum and
the best Time are bold in ``.tex`` and ``.md`` (ties are all bold); ``.csv`` keeps plain numbers
for machines to read. A planner that failed on the query shows "failed" and takes no bold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from bench.records import atomic_write_text, csv_text

CASE_QUERIES: tuple[str, ...] = ("case1", "case2", "case3", "case4")
"""Query ids that reproduce the paper's Tables III-VI."""

DISPLAY_NAMES: dict[str, str] = {
    "lopa": "LOPA",
    "astar": "A*",
    "h3dm": "H3DM",
    "rrt": "RRT",
    "rrtstar": "RRT*",
    "dijkstra": "Dijkstra",
    "wastar": "WA*",
    "dqn": "DQN",
    "ldqn": "LDQN",
}

TABLE_COLUMNS: tuple[str, ...] = ("Method", "Energy (kJ)", "Distance (m)", "Sum", "Time (s)")

_TEX_SPECIALS = {"&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{", "}": r"\}"}


def display_name(planner: str) -> str:
    """The paper's name of a planner (``astar`` -> ``A*``); unknown names are shown as they are."""
    return DISPLAY_NAMES.get(planner, planner)


@dataclass(frozen=True)
class CaseRow:
    """One method's line of a case table; metrics are ``None`` when the planner failed."""

    planner: str
    energy_kj: float | None
    distance_m: float | None
    sum: float | None
    time_s: float | None

    @property
    def method(self) -> str:
        return display_name(self.planner)


def case_rows(runs: pd.DataFrame, map_name: str, query: str, planners: list[str]) -> list[CaseRow]:
    """The lines of the table for ``(map_name, query)``, one per planner with rows, in ``planners`` order."""
    rows = runs[(runs["map"] == map_name) & (runs["query"] == query)]
    lines = []
    for planner in planners:
        mine = rows[rows["planner"] == planner].sort_values("repeat")
        if mine.empty:
            continue
        ok = mine[mine["success"]]
        times = mine["time_s"].dropna()
        time_s = float(times.median()) if len(times) else None
        if ok.empty:
            lines.append(CaseRow(planner, None, None, None, time_s))
            continue
        first = ok.iloc[0]
        lines.append(CaseRow(planner, first["energy_kj"], first["distance_m"], first["sum"], time_s))
    return lines


def _best(values: list[float | None]) -> list[bool]:
    """Which entries equal the smallest finite value (relative tolerance 1e-9, so ties are all best)."""
    finite = [v for v in values if v is not None and math.isfinite(v)]
    if not finite:
        return [False] * len(values)
    low = min(finite)
    return [v is not None and bool(np.isclose(v, low, rtol=1e-9, atol=0.0)) for v in values]


def _formatted(line: CaseRow) -> list[str]:
    if line.sum is None:
        metrics = ["failed", "failed", "failed"]
    else:
        metrics = [f"{line.energy_kj:.2f}", f"{line.distance_m:.2f}", f"{line.sum:.2f}"]
    time = "" if line.time_s is None else f"{line.time_s:.3f}"
    return [line.method, *metrics, time]


def tex_escape(text: str) -> str:
    """Escape LaTeX's special characters; ``A*`` style names become math (``$A^*$``)."""
    if text.endswith("*") and text[:-1].isalpha():
        return f"${text[:-1]}^*$"
    return "".join(_TEX_SPECIALS.get(ch, ch) for ch in text)


def render_csv(lines: list[CaseRow]) -> str:
    cells = [
        [
            line.method,
            *("" if v is None else repr(float(v)) for v in (line.energy_kj, line.distance_m, line.sum)),
            "" if line.time_s is None else repr(float(line.time_s)),
        ]
        for line in lines
    ]
    return csv_text(TABLE_COLUMNS, cells)


def render_markdown(lines: list[CaseRow], title: str) -> str:
    best_sum = _best([line.sum for line in lines])
    best_time = _best([line.time_s if line.sum is not None else None for line in lines])
    out = [f"**{title}**", "", "| " + " | ".join(TABLE_COLUMNS) + " |", "|---|---:|---:|---:|---:|"]
    for line, bold_sum, bold_time in zip(lines, best_sum, best_time, strict=True):
        cells = _formatted(line)
        if bold_sum:
            cells[3] = f"**{cells[3]}**"
        if bold_time:
            cells[4] = f"**{cells[4]}**"
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def render_tex(lines: list[CaseRow], caption: str) -> str:
    best_sum = _best([line.sum for line in lines])
    best_time = _best([line.time_s if line.sum is not None else None for line in lines])
    header = " & ".join(rf"\textbf{{{tex_escape(c)}}}" for c in TABLE_COLUMNS)
    out = [
        r"% requires \usepackage{booktabs}",
        r"\begin{table}[htp]",
        r"\centering",
        rf"\caption{{{tex_escape(caption)}}}",
        r"\begin{tabular}{lcccc}",
        r"\toprule",
        header + r" \\",
        r"\midrule",
    ]
    for line, bold_sum, bold_time in zip(lines, best_sum, best_time, strict=True):
        cells = _formatted(line)
        cells[0] = tex_escape(cells[0])
        if bold_sum:
            cells[3] = rf"\textbf{{{cells[3]}}}"
        if bold_time:
            cells[4] = rf"\textbf{{{cells[4]}}}"
        out.append(" & ".join(cells) + r" \\")
    out += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(out) + "\n"


def case_queries(runs: pd.DataFrame) -> list[tuple[str, str]]:
    """The ``(map, query)`` pairs whose query id is ``case1``..``case4``, in case order."""
    pairs = runs.loc[runs["query"].isin(CASE_QUERIES), ["map", "query"]].drop_duplicates()
    return sorted(((m, q) for m, q in pairs.itertuples(index=False)), key=lambda p: (p[1], p[0]))


def table_stem(map_name: str, query: str, pairs: list[tuple[str, str]]) -> str:
    """``case1``, or ``<map>_case1`` when several maps have a query named ``case1``."""
    return query if sum(1 for _, q in pairs if q == query) == 1 else f"{map_name}_{query}"


def write_case_tables(runs: pd.DataFrame, planners: list[str], folder: str | Path) -> list[Path]:
    """Write ``<case>.csv/.tex/.md`` for every case query in ``runs``; returns the files written."""
    folder = Path(folder)
    pairs = case_queries(runs)
    written = []
    for map_name, query in pairs:
        lines = case_rows(runs, map_name, query, planners)
        stem = table_stem(map_name, query, pairs)
        title = f"Quantitative result of {query.replace('case', 'Case ')} (map {map_name})"
        written.append(atomic_write_text(folder / f"{stem}.csv", render_csv(lines)))
        written.append(atomic_write_text(folder / f"{stem}.tex", render_tex(lines, title)))
        written.append(atomic_write_text(folder / f"{stem}.md", render_markdown(lines, title)))
    return written
