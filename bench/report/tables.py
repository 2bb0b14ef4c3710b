"""Every table the harness writes, rendered once (:class:`Table`, :func:`write_table`), and the
paper's per-case tables (Tables III-VI) from ``runs.csv`` rows.

A case table has one row per planner: Method, Energy (kJ), Distance (m), Sum, Time (s), the time to
three significant digits (:func:`significant`). With timing repeats the time is the median over the
repeats, and the path metrics are those of the first successful repeat (repeats of a planner use
one seed, so their paths agree). The best Sum is bold
in ``.tex`` and ``.md`` (ties are all bold; none is where no planner falls short of the best); the
best Time is bold only when its interval (the repeats' range) lies wholly below the next best's
(:func:`clear_lowest`: a time within the timing noise of another is no win). ``.csv`` keeps plain
numbers for machines to read. A planner that failed on the query shows "failed" and takes no bold.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bench.report import texfit
from terrain.plumbing.files import atomic_write_text, csv_text
from terrain.plumbing.names import file_name

CASE_QUERIES: tuple[str, ...] = ("case1", "case2", "case3", "case4")
"""Query ids that reproduce the paper's Tables III-VI."""

DISPLAY_NAMES: dict[str, str] = {
    "lopa": "LOPA",
    "lopa-wide": "LOPA-wide",
    "astar": "A*",
    "h3dm": "H3DM",
    "rrt": "RRT",
    "rrtstar": "RRT*",
    "dijkstra": "Dijkstra",
    "wastar": "WA*",
    "dqn": "DQN",
    "ldqn": "LDQN",
    "lopa-drl": "LOPA-DRL",
    "ldqn-drl": "LDQN-DRL",
}

TABLE_COLUMNS: tuple[str, ...] = ("Method", "Energy (kJ)", "Distance (m)", "Sum", "Time (s)")

_TEX_SPECIALS = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "<": r"\textless{}",
    ">": r"\textgreater{}",
    "|": r"\textbar{}",
    "\u2264": r"$\leq$",
    "\u2265": r"$\geq$",
    "\u00b1": r"$\pm$",
    "\u00d7": r"$\times$",
    "\u2212": r"$-$",
}
"""Every character that plain text cannot show as itself under pdflatex with OT1 fonts: the ten
specials, ``< > |`` (OT1 prints them as other glyphs) and the few non-ASCII signs the tables use."""

_STARRED_NAME = re.compile(r"\b([A-Za-z]+)\*")
"""``A*``, ``RRT*``: a name with a star, shown as math (``$A^*$``) wherever it stands."""


PARAM_SYMBOLS: dict[str, str] = {"weight": "w"}
"""Short names of parameters in a method's label (``A* (w=2)``); others are shown by their own name."""

_RUN_LABELS: dict[str, str] = {}
"""The labels of the run whose reports are being written (:func:`labelled_methods`)."""


def display_name(planner: str) -> str:
    """The paper's name of a planner (``astar`` -> ``A*``), with the parameters the run changed
    while :func:`labelled_methods` is in effect (``A* (w=2)``); unknown names are shown as they are."""
    return _RUN_LABELS.get(planner) or DISPLAY_NAMES.get(planner, planner)


def method_label(planner: str, changed: Mapping[str, Any]) -> str:
    """``planner``'s display name with the parameters in ``changed``: ``A* (w=2)``, ``RRT (range=0.1)``."""
    name = DISPLAY_NAMES.get(planner, planner)
    if not changed:
        return name
    shown = (
        f"{PARAM_SYMBOLS.get(key, key)}={value:g}" if isinstance(value, float) else f"{key}={value}"
        for key, value in changed.items()
    )
    return f"{name} ({', '.join(shown)})"


@contextmanager
def labelled_methods(params: Mapping[str, Mapping[str, Any]]) -> Iterator[None]:
    """Within the block, tables and figures name each planner with the parameters ``params``
    (planner -> non-default values) gives it, so a weighted A* is not shown as "A*"."""
    _RUN_LABELS.update({planner: method_label(planner, changed) for planner, changed in params.items()})
    try:
        yield
    finally:
        _RUN_LABELS.clear()


@dataclass(frozen=True)
class CaseRow:
    """One method's line of a case table; metrics are ``None`` when the planner failed."""

    planner: str
    energy_kj: float | None
    distance_m: float | None
    sum: float | None
    time_s: float | None
    time_low: float | None = None
    time_high: float | None = None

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
        timing = (
            (float(times.median()), float(times.min()), float(times.max())) if len(times) else (None,) * 3
        )
        if ok.empty:
            lines.append(CaseRow(planner, None, None, None, *timing))
            continue
        first = ok.iloc[0]
        lines.append(CaseRow(planner, first["energy_kj"], first["distance_m"], first["sum"], *timing))
    return lines


def clear_lowest(
    values: list[float | None], lows: list[float | None], highs: list[float | None]
) -> list[bool]:
    """Which entry is the lowest value with an interval wholly below the next best's: at most one.

    ``lows``/``highs`` bound each value (a timing's spread). No entry is marked when the lowest two
    values' intervals overlap (a win within the noise), when they tie, or when there is only one
    (a best among one is no finding), as :func:`best_mask` does.
    """
    order = sorted((v, i) for i, v in enumerate(values) if v is not None and math.isfinite(v))
    marks = [False] * len(values)
    if len(order) < 2:
        return marks
    best = order[0][1]
    runner_up = order[1][1]
    best_high = highs[best] if highs[best] is not None else values[best]
    next_low = lows[runner_up] if lows[runner_up] is not None else values[runner_up]
    marks[best] = best_high < next_low
    return marks


def best_mask(values: list[float | None], highest: bool = False) -> list[bool]:
    """Which entries equal the smallest (``highest``: largest) finite value, ties within a relative
    1e-9 all best; none where no finite value falls short of it (one value, or all tied), since
    bold marks a best among several, not every cell of a column."""
    finite = [v for v in values if v is not None and math.isfinite(v)]
    if not finite:
        return [False] * len(values)
    target = max(finite) if highest else min(finite)
    best = [v is not None and bool(np.isclose(v, target, rtol=1e-9, atol=0.0)) for v in values]
    return best if sum(best) < len(finite) else [False] * len(values)


def tex_escape(text: str) -> str:
    """``text`` as LaTeX that prints it: every special character escaped, and starred names
    (``A*``, ``RRT* (range=5)``) in math (``$A^*$``)."""
    parts = _STARRED_NAME.split(text)  # plain, name, plain, name, ..., plain
    return "".join(
        f"${part}^*$" if i % 2 else "".join(_TEX_SPECIALS.get(ch, ch) for ch in part)
        for i, part in enumerate(parts)
    )


def sentence(text: str) -> str:
    """``text`` ending with a full stop (or its own ``.``, ``?``, ``!``): a caption's first sentence."""
    text = text.strip()
    return text if not text or text[-1] in ".?!" else text + "."


def tex_label(stem: str) -> str:
    """The ``\\label`` key of a table written as ``<stem>.tex``: ``tab:<stem>``, letters, digits and ``-``."""
    return "tab:" + re.sub(r"[^A-Za-z0-9-]+", "-", stem).strip("-")


@dataclass(frozen=True)
class Table:
    """A table once, for all three formats: every table the harness writes goes through here.

    Arguments:
        columns: the displayed header (``.md`` and ``.tex``).
        cells: the displayed rows, already formatted.
        csv_columns, csv_rows: the ``.csv`` version: plain, full-precision numbers for machines.
        align: one ``l``/``r``/``c`` per column (markdown and booktabs alignment).
        bold: ``(row, column)`` cells shown in bold in ``.md`` and ``.tex``.
        title: the Markdown title line and the LaTeX caption (none: a bare tabular).
        note: a sentence under the title saying how to read the numbers.
        keys: how many leading columns name a row (the method; the case, map and method): a
            ``.tex`` too wide for the page repeats them in each of its panels (:func:`render_tex`).
    """

    columns: tuple[str, ...]
    cells: list[list[str]]
    csv_columns: tuple[str, ...]
    csv_rows: list[list[Any]]
    align: str
    bold: frozenset[tuple[int, int]] = frozenset()
    title: str = ""
    note: str = ""
    keys: int = 1


def render_markdown(table: Table) -> str:
    """The table as GitHub Markdown: title, note, header, rows (bold as ``**x**``)."""
    out = [f"**{table.title}**", ""] if table.title else []
    out += [table.note, ""] if table.note else []
    rule = {"l": "---", "r": "---:", "c": ":---:"}
    out.append("| " + " | ".join(table.columns) + " |")
    out.append("|" + "|".join(rule[a] for a in table.align) + "|")
    for i, row in enumerate(table.cells):
        cells = [f"**{c}**" if (i, j) in table.bold and c else c for j, c in enumerate(row)]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def render_tex(table: Table, label: str = "") -> str:
    """The table as booktabs LaTeX that fits the text width of an ``article`` (:mod:`bench.report.texfit`).

    With a title, inside a ``table`` float whose caption is the title and the note as sentences,
    with ``\\label{label}`` where one is given; one wider than a column of a two-column class is
    a ``table*`` and says so. It is set in ``\\small`` with headers wrapped over lines, long text
    in wrapped columns, and, where the columns are still too wide, in panels one under the other,
    each repeating the first :attr:`Table.keys` columns.
    """
    bold = set(table.bold)
    columns = texfit.layout(table.columns, table.cells, table.align, bold)
    groups = texfit.panels(columns, table.keys)
    wide = max(texfit.panel_width(columns, group) for group in groups) > texfit.COLUMN_WIDTH_PT
    float_env = "table*" if wide else "table"
    caption = " ".join(sentence(text) for text in (table.title, table.note) if text)
    out = [r"% requires \usepackage{booktabs}"]
    if wide:
        out.append(
            f"% table*: wider than one column of a two-column class ({texfit.COLUMN_WIDTH_PT:g} pt in "
            "IEEEtran), so it spans both there; a one-column class sets it as a table"
        )
    if len(groups) > 1:
        out.append(
            f"% {len(groups)} panels: its columns are wider than an article's text width "
            f"({texfit.TEXT_WIDTH_PT:g} pt) in one tabular"
        )
    if table.title:
        out += [rf"\begin{{{float_env}}}[htp]", r"\centering", rf"\caption{{{tex_escape(caption)}}}"]
        out += [rf"\label{{{label}}}"] if label else []
    else:
        out += [f"% {table.note}"] if table.note else []
        out.append(r"\begingroup")
    out += [r"\small", rf"\setlength{{\tabcolsep}}{{{texfit.TAB_COLSEP_PT:g}pt}}"]
    row_end = r" \tabularnewline" if any(c.align == "p" for c in columns) else r" \\"
    for k, group in enumerate(groups):
        out += ["", r"\medskip"] if k else []
        spec = "".join(
            f"p{{{texfit.LONG_TEXT_PT:g}pt}}" if columns[j].align == "p" else columns[j].align for j in group
        )
        out += [rf"\begin{{tabular}}{{{spec}}}", r"\toprule"]
        out.append(" & ".join(_tex_header(columns[j]) for j in group) + row_end)
        out.append(r"\midrule")
        for i, row in enumerate(table.cells):
            cells = [_tex_cell(row[j], (i, j) in bold, columns[j].align == "p") for j in group]
            out.append(" & ".join(cells) + row_end)
        out += [r"\bottomrule", r"\end{tabular}"]
    out.append(rf"\end{{{float_env}}}" if table.title else r"\endgroup")
    return "\n".join(out) + "\n"


def _tex_header(column: texfit.Column) -> str:
    """A header cell in bold, its lines stacked (a nested tabular, no package needed)."""
    lines = [rf"\textbf{{{tex_escape(line)}}}" for line in column.header]
    if len(lines) == 1:
        return lines[0]
    align = "l" if column.align == "p" else column.align
    return rf"\begin{{tabular}}[b]{{@{{}}{align}@{{}}}}" + r" \\ ".join(lines) + r"\end{tabular}"


def _tex_cell(text: str, bold: bool, wrapped: bool) -> str:
    """A body cell: escaped, bold where marked; in a wrapped column, ragged right and breakable
    after ``/`` and ``_`` (file names)."""
    cell = tex_escape(text)
    if wrapped:
        cell = cell.replace("/", r"/\allowbreak{}").replace(r"\_", r"\_\allowbreak{}")
    cell = rf"\textbf{{{cell}}}" if bold and text else cell
    return r"\raggedright " + cell if wrapped else cell


def _cell_text(value: Any, float_text: Callable[[float], str]) -> str:
    """A cell as text: None, NA and NaN empty, infinity ``inf``, other floats by ``float_text``.

    What makes a cell empty is decided here once, for the ``.csv`` and for the shown tables alike.
    """
    if value is None or value is pd.NA:
        return ""
    if isinstance(value, float | np.floating):
        return "" if math.isnan(value) else float_text(value)  # infinity prints as inf
    return str(value)


def csv_cell(value: Any) -> str:
    """A raw ``.csv`` cell: floats in full (``repr``), NaN/NA/None empty."""
    return _cell_text(value, lambda number: repr(float(number)))


def frame_rows(frame: pd.DataFrame) -> list[list[Any]]:
    """``frame``'s rows as the ``.csv`` of a :class:`Table` holds them: as objects, so that an
    integer column keeps its integers beside float columns (``frame.values`` would make them floats)."""
    return frame.astype(object).values.tolist()


def frame_table(
    frame: pd.DataFrame, title: str = "", note: str = "", digits: int = 3, keys: int = 1
) -> Table:
    """A data frame as a :class:`Table`: floats shown to ``digits`` places (NaN empty), numbers
    right-aligned, the ``.csv`` in full precision; ``keys``: :attr:`Table.keys`."""

    def shown(value: Any) -> str:
        return _cell_text(value, lambda number: f"{number:.{digits}f}")

    rows = frame_rows(frame)
    align = "".join("r" if pd.api.types.is_numeric_dtype(kind) else "l" for kind in frame.dtypes)
    columns = tuple(str(c) for c in frame.columns)
    return Table(
        columns,
        [[shown(v) for v in row] for row in rows],
        columns,
        rows,
        align,
        title=title,
        note=note,
        keys=keys,
    )


def formatted_frame_table(
    frame: pd.DataFrame,
    columns: tuple[str, ...],
    cells: list[list[str]],
    align: str,
    title: str = "",
    note: str = "",
    keys: int = 1,
) -> Table:
    """``frame`` as a :class:`Table` whose ``.md``/``.tex`` show ``cells`` (formatted by the caller)
    under ``columns``, and whose ``.csv`` is the frame itself: its column names and its values as
    pandas holds them. For a study whose numbers are a frame and whose display is its own.
    ``keys``: :attr:`Table.keys`."""
    return Table(
        columns, cells, tuple(frame.columns), frame_rows(frame), align, title=title, note=note, keys=keys
    )


def fixed(value: Any, digits: int) -> str:
    """A study's number shown with ``digits`` decimals: NaN, NA and None empty, infinity ``inf``."""
    return _cell_text(value, lambda number: f"{number:.{digits}f}")


def percent(value: Any, digits: int = 0) -> str:
    """A share (0..1) shown as a percentage with ``digits`` decimals (``83%``); empty where unknown."""
    return _cell_text(value, lambda number: f"{100 * number:.{digits}f}%")


@dataclass(frozen=True)
class Shown:
    """One shown column of a study's table: its header, its cell text from a row of the frame (a
    named tuple of :meth:`pandas.DataFrame.itertuples`) and its alignment."""

    header: str
    cell: Callable[[Any], str]
    align: str = "r"


def shown_frame_table(
    frame: pd.DataFrame, shown: Sequence[Shown], title: str = "", note: str = "", keys: int = 1
) -> Table:
    """``frame`` as a :class:`Table` showing the columns ``shown`` declares (the ``.csv``: the frame
    itself, :func:`formatted_frame_table`), so that a study declares its display once, column by
    column, instead of building its cells, headers and alignment in three parallel lists."""
    cells = [[column.cell(row) for column in shown] for row in frame.itertuples(index=False)]
    headers = tuple(column.header for column in shown)
    align = "".join(column.align for column in shown)
    return formatted_frame_table(frame, headers, cells, align, title=title, note=note, keys=keys)


def write_table(
    folder: str | Path, stem: str, table: Table, after: Sequence[tuple[str, Table]] = ()
) -> list[Path]:
    """Write ``<stem>.csv``, ``<stem>.tex`` (labelled ``tab:<stem>``) and ``<stem>.md`` into
    ``folder``; returns the files. ``after``: ``(key, table)`` pairs shown below ``table`` in the
    ``.md`` and ``.tex`` (labelled ``tab:<stem>-<key>``), whose numbers have a CSV file of their own."""
    folder = Path(folder)
    rows = [[csv_cell(v) for v in row] for row in table.csv_rows]
    tex = [render_tex(table, tex_label(stem))]
    tex += [render_tex(extra, tex_label(f"{stem}-{key}")) for key, extra in after]
    markdown = [render_markdown(table)] + [render_markdown(extra) for _, extra in after]
    return [
        atomic_write_text(folder / f"{stem}.csv", csv_text(table.csv_columns, rows)),
        atomic_write_text(folder / f"{stem}.tex", "\n".join(tex)),
        atomic_write_text(folder / f"{stem}.md", "\n".join(markdown)),
    ]


TIME_DIGITS = 3
"""Significant digits of a time in the case tables: 0.000487 s and 59.3 s both rank by their text."""


def significant(value: float, digits: int = TIME_DIGITS) -> str:
    """``value`` to ``digits`` significant digits in plain notation (``0.000487``, ``0.0593``,
    ``109``; ``0`` for zero), so that a column of times from microseconds to minutes ranks by its
    text, where a fixed number of decimals shows the fast ones as ``0.000``."""
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(value))))
    return f"{value:.{decimals}f}"


def case_table(lines: list[CaseRow], title: str) -> Table:
    """A case's table: best Sum and the clearly best Time (of planners that succeeded) in bold."""
    best_sum = best_mask([line.sum for line in lines])
    ok = [line.sum is not None for line in lines]
    best_time = clear_lowest(
        [line.time_s if good else None for line, good in zip(lines, ok, strict=True)],
        [line.time_low for line in lines],
        [line.time_high for line in lines],
    )
    cells, bold = [], set()
    for i, line in enumerate(lines):
        if line.sum is None:
            metrics = ["failed", "failed", "failed"]
        else:
            metrics = [f"{line.energy_kj:.2f}", f"{line.distance_m:.2f}", f"{line.sum:.2f}"]
        cells.append([line.method, *metrics, "" if line.time_s is None else significant(line.time_s)])
        bold |= {(i, 3)} if best_sum[i] else set()
        bold |= {(i, 4)} if best_time[i] else set()
    raw = [[line.method, line.energy_kj, line.distance_m, line.sum, line.time_s] for line in lines]
    raw = [[row[0], *(None if v is None else float(v) for v in row[1:])] for row in raw]
    return Table(TABLE_COLUMNS, cells, TABLE_COLUMNS, raw, "lrrrr", frozenset(bold), title)


def case_queries(runs: pd.DataFrame) -> list[tuple[str, str]]:
    """The ``(map, query)`` pairs whose query id is ``case1``..``case4``, in case order."""
    pairs = runs.loc[runs["query"].isin(CASE_QUERIES), ["map", "query"]].drop_duplicates()
    return sorted(((m, q) for m, q in pairs.itertuples(index=False)), key=lambda p: (p[1], p[0]))


def table_stem(map_name: str, query: str, pairs: list[tuple[str, str]]) -> str:
    """``case1``, or ``<map>_case1`` when several maps have a query named ``case1``."""
    return file_name(query) if sum(1 for _, q in pairs if q == query) == 1 else file_name(map_name, query)


def write_case_tables(runs: pd.DataFrame, planners: list[str], folder: str | Path) -> list[Path]:
    """Write ``<case>.csv/.tex/.md`` for every case query in ``runs``; returns the files written."""
    folder = Path(folder)
    pairs = case_queries(runs)
    written = []
    for map_name, query in pairs:
        title = f"Quantitative result of {query.replace('case', 'Case ')} (map {map_name})"
        table = case_table(case_rows(runs, map_name, query, planners), title)
        written += write_table(folder, table_stem(map_name, query, pairs), table)
    return written
