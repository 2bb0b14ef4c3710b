"""``runs.csv`` and ``paths.jsonl``: the benchmark's results on disk, written so a run can resume.

Why appending plus a final rewrite: a long run must keep every row it has computed when it
is interrupted, so each row is appended (one ``write`` of a whole line, flushed) the moment it
exists. A crash can at worst leave a last line without its newline; :class:`RunStore` drops
such a line when it reopens the files. At the end (and on reopening) both files are rewritten
atomically, in a canonical order, so that two runs of the same work give the same files
whatever order the workers finished in.

Every other file the harness writes goes through :func:`atomic_write_text` /
:func:`atomic_write_bytes`: a temporary file in the same folder, then ``os.replace``, so a
Ctrl-C never leaves a half-written table.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from terrain.errors import LopaBenchError

RUN_COLUMNS: tuple[str, ...] = (
    "map",
    "query",
    "planner",
    "repeat",
    "success",
    "energy_kj",
    "distance_m",
    "sum",
    "cost",
    "optimum",
    "ratio",
    "time_s",
    "expanded",
    "steps",
    "error",
)
"""contract section 5's ``runs.csv`` columns, in order."""

NUMERIC_COLUMNS: tuple[str, ...] = RUN_COLUMNS[5:14]
"""The numeric columns, ``energy_kj`` .. ``steps``."""

RowKey = tuple[str, str, str, int]
"""``(map, query, planner, repeat)``: what identifies a row, and what resuming skips."""


class RecordsError(LopaBenchError):
    """``runs.csv`` / ``paths.jsonl`` in an output folder cannot be read back."""


@dataclass
class RunRow:
    """One row of ``runs.csv`` with its path; ``None`` is written as an empty cell."""

    map: str
    query: str
    planner: str
    repeat: int
    success: bool
    energy_kj: float | None = None
    distance_m: float | None = None
    sum: float | None = None
    cost: float | None = None
    optimum: float | None = None
    ratio: float | None = None
    time_s: float | None = None
    expanded: int | None = None
    steps: int | None = None
    error: str = ""
    path: list[list[int]] | None = field(default=None, repr=False)

    @property
    def key(self) -> RowKey:
        return (self.map, self.query, self.planner, self.repeat)

    def csv_values(self) -> list[str]:
        """The row's cells as ``runs.csv`` writes them (floats round-trip exactly)."""
        return [_format_cell(getattr(self, column)) for column in RUN_COLUMNS]

    def path_record(self) -> dict[str, Any]:
        """The row's ``paths.jsonl`` object."""
        return {
            "map": self.map,
            "query": self.query,
            "planner": self.planner,
            "repeat": self.repeat,
            "path": self.path,
        }


def _format_cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "True" if value else "False"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    if isinstance(value, str):
        return " ".join(value.split())  # one line, whatever the planner's message looked like
    return str(value)


def _parse_row(record: dict[str, str], where: str) -> RunRow:
    def number(column: str, kind: Callable[[str], Any]) -> Any:
        text = record[column]
        return kind(text) if text != "" else None

    try:
        if record["success"] not in ("True", "False"):
            raise ValueError(f"success is {record['success']!r}, not True/False")
        return RunRow(
            map=record["map"],
            query=record["query"],
            planner=record["planner"],
            repeat=int(record["repeat"]),
            success=record["success"] == "True",
            energy_kj=number("energy_kj", float),
            distance_m=number("distance_m", float),
            sum=number("sum", float),
            cost=number("cost", float),
            optimum=number("optimum", float),
            ratio=number("ratio", float),
            time_s=number("time_s", float),
            expanded=number("expanded", int),
            steps=number("steps", int),
            error=record["error"],
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordsError(f"{where}: unreadable row {record!r}: {exc}") from exc


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same folder and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; results are meant to be read by others
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write_bytes` for UTF-8 text."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def csv_text(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A CSV document (``\\n`` line ends) from a header and rows of cells."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def _complete_lines(path: Path) -> list[str]:
    """The file's lines that end in a newline; a torn last line (a crash mid-write) is dropped."""
    if not path.exists():
        return []
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    return lines[:-1]  # the piece after the last newline is empty or torn


class RunStore:
    """The rows of one output folder: read what exists, append new rows, rewrite canonically.

    Arguments:
        out: the output folder (created if missing).
    """

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.runs_path = self.out / "runs.csv"
        self.paths_path = self.out / "paths.jsonl"
        self.rows: dict[RowKey, RunRow] = {}
        self._read()

    def _read(self) -> None:
        lines = _complete_lines(self.runs_path)
        if lines:
            header = next(csv.reader([lines[0]]))
            if tuple(header) != RUN_COLUMNS:
                raise RecordsError(
                    f"{self.runs_path}: columns {header} are not runs.csv's {list(RUN_COLUMNS)}; "
                    "use another --out"
                )
            for record in csv.DictReader(lines):
                row = _parse_row(record, str(self.runs_path))
                self.rows[row.key] = row
        for number, line in enumerate(_complete_lines(self.paths_path), start=1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
                key = (record["map"], record["query"], record["planner"], int(record["repeat"]))
            except (ValueError, KeyError, TypeError) as exc:
                raise RecordsError(f"{self.paths_path}: line {number} is not a path record: {exc}") from exc
            if key in self.rows:
                self.rows[key].path = record["path"]
        if self.runs_path.exists() or self.paths_path.exists():
            self.rewrite()  # drops a torn last line before anything is appended after it

    def frame(self) -> pd.DataFrame:
        """The rows as a DataFrame with ``runs.csv``'s columns (empty cells as NaN / None)."""
        return rows_frame(self.rows.values())

    def __contains__(self, key: RowKey) -> bool:
        return key in self.rows

    def __len__(self) -> int:
        return len(self.rows)

    def append(self, row: RunRow) -> None:
        """Record ``row`` and append it to both files at once (path first, so a row always has one)."""
        self.rows[row.key] = row
        path_line = json.dumps(row.path_record(), separators=(",", ":")) + "\n"
        csv_line = csv_text(RUN_COLUMNS, [row.csv_values()]).split("\n", 1)[1]
        _append_line(self.paths_path, path_line)
        if not self.runs_path.exists() or self.runs_path.stat().st_size == 0:
            _append_line(self.runs_path, csv_text(RUN_COLUMNS, []))
        _append_line(self.runs_path, csv_line)

    def rewrite(self, order: Callable[[RunRow], Any] | None = None) -> None:
        """Rewrite both files atomically, rows sorted by ``order`` (default: the row key)."""
        rows = sorted(self.rows.values(), key=order or (lambda row: row.key))
        atomic_write_text(self.runs_path, csv_text(RUN_COLUMNS, [row.csv_values() for row in rows]))
        atomic_write_text(
            self.paths_path,
            "".join(json.dumps(row.path_record(), separators=(",", ":")) + "\n" for row in rows),
        )


def rows_frame(rows: Iterable[RunRow]) -> pd.DataFrame:
    """Rows as a DataFrame with exactly :data:`RUN_COLUMNS`, typed as the reports need them."""
    records = [{column: getattr(row, column) for column in RUN_COLUMNS} for row in rows]
    frame = pd.DataFrame.from_records(records, columns=list(RUN_COLUMNS))
    for column in NUMERIC_COLUMNS:
        frame[column] = pd.to_numeric(frame[column], errors="coerce").astype(float)
    frame["success"] = frame["success"].astype(bool)
    frame["repeat"] = frame["repeat"].astype(int)
    return frame


def _append_line(path: Path, text: str) -> None:
    """Append ``text`` with a single ``write`` call and flush it to disk."""
    with open(path, "a", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
