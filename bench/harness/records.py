"""``runs.csv``, ``paths.jsonl``, ``inputs.jsonl``: the benchmark's rows on disk, written so a run can resume.

``inputs.jsonl`` holds, for every row, the fingerprint of everything the row was computed from
(:mod:`bench.harness.fingerprint`): a resume compares it with the present inputs before it keeps a row.

Why appending plus a final rewrite: a long run must keep every row it has computed when it
is interrupted, so each row is appended (one ``write`` of a whole line, flushed) the moment it
exists: its inputs record first, then its path, then its ``runs.csv`` line, so a row on disk
always has the other two. A crash can at worst leave a last line without its newline; :class:`RunStore` drops
such a line when it reopens the files. At the end (and on reopening) all three files are rewritten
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
    "setup_s",
    "expanded",
    "steps",
    "error",
)
"""contract section 5's ``runs.csv`` columns, in order."""

NUMERIC_COLUMNS: tuple[str, ...] = RUN_COLUMNS[5:15]
"""The numeric columns, ``energy_kj`` .. ``steps``."""

UNSPLIT_COLUMNS: tuple[str, ...] = tuple(column for column in RUN_COLUMNS if column != "setup_s")
"""The columns of a ``runs.csv`` written before ``setup_s``, whose ``time_s`` included pricing the map."""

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
    inputs: dict[str, Any] | None = field(default=None, repr=False)
    """The row's input fingerprint (:func:`bench.harness.fingerprint.row_inputs`), in ``inputs.jsonl``."""
    setup_s: float | None = None
    """The planner's per-map set-up, seconds (``runs.csv`` writes it after ``time_s``)."""

    @property
    def key(self) -> RowKey:
        return (self.map, self.query, self.planner, self.repeat)

    def csv_values(self) -> list[str]:
        """The row's cells as ``runs.csv`` writes them (floats round-trip exactly)."""
        return [_format_cell(getattr(self, column)) for column in RUN_COLUMNS]

    def path_record(self) -> dict[str, Any]:
        """The row's ``paths.jsonl`` object."""
        return self._keyed("path", self.path)

    def inputs_record(self) -> dict[str, Any]:
        """The row's ``inputs.jsonl`` object."""
        return self._keyed("inputs", self.inputs)

    def _keyed(self, name: str, value: Any) -> dict[str, Any]:
        return {
            "map": self.map,
            "query": self.query,
            "planner": self.planner,
            "repeat": self.repeat,
            name: value,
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
            setup_s=number("setup_s", float),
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


INPUTS_FILE = "inputs.jsonl"


class RunStore:
    """The rows of one output folder: read what exists, append new rows, rewrite canonically.

    A folder whose files disagree (a successful row without its path, any row without its
    inputs record: an older harness's folder, or a file deleted by hand) is refused with a
    :class:`RecordsError`, since nothing could vouch for those rows.

    Arguments:
        out: the output folder (created if missing).
    """

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.runs_path = self.out / "runs.csv"
        self.paths_path = self.out / "paths.jsonl"
        self.inputs_path = self.out / INPUTS_FILE
        self.rows: dict[RowKey, RunRow] = {}
        self._read()

    def _read(self) -> None:
        lines = _complete_lines(self.runs_path)
        if lines:
            header = next(csv.reader([lines[0]]))
            if tuple(header) == UNSPLIT_COLUMNS:
                raise RecordsError(
                    f"{self.runs_path}: written before setup_s (its time_s includes pricing the map), "
                    "so its times cannot be resumed with the split clocks; use another --out or delete it"
                )
            if tuple(header) != RUN_COLUMNS:
                raise RecordsError(
                    f"{self.runs_path}: columns {header} are not runs.csv's {list(RUN_COLUMNS)}; "
                    "use another --out"
                )
            for record in csv.DictReader(lines):
                row = _parse_row(record, str(self.runs_path))
                self.rows[row.key] = row
        for key, record in _keyed_records(self.paths_path):
            if key in self.rows:
                self.rows[key].path = record.get("path")
        for key, record in _keyed_records(self.inputs_path):
            if key in self.rows:
                self.rows[key].inputs = record.get("inputs")
        self._check_complete()
        if self.runs_path.exists() or self.paths_path.exists() or self.inputs_path.exists():
            self.rewrite()  # drops a torn last line before anything is appended after it

    def _check_complete(self) -> None:
        for what, path, missing in (
            ("inputs record", self.inputs_path, [r for r in self.rows.values() if not r.inputs]),
            ("path", self.paths_path, [r for r in self.rows.values() if r.success and r.path is None]),
        ):
            if missing:
                raise RecordsError(
                    f"{self.out}: {len(missing)} of {len(self.rows)} rows have no {what} in {path.name} "
                    f"(first: {_key_text(missing[0].key)}), so they cannot be resumed; "
                    f"delete {self.out} (or use another --out) to start afresh"
                )

    def frame(self) -> pd.DataFrame:
        """The rows as a DataFrame with ``runs.csv``'s columns (empty cells as NaN / None)."""
        return rows_frame(self.rows.values())

    def __contains__(self, key: RowKey) -> bool:
        return key in self.rows

    def __len__(self) -> int:
        return len(self.rows)

    def append(self, row: RunRow) -> None:
        """Record ``row`` and append it to the three files (inputs, path, then ``runs.csv``)."""
        if not row.inputs:
            raise RecordsError(f"{self.out}: row {_key_text(row.key)} has no inputs fingerprint")
        self.rows[row.key] = row
        csv_line = csv_text(RUN_COLUMNS, [row.csv_values()]).split("\n", 1)[1]
        _append_line(self.inputs_path, _json_line(row.inputs_record()))
        _append_line(self.paths_path, _json_line(row.path_record()))
        if not self.runs_path.exists() or self.runs_path.stat().st_size == 0:
            _append_line(self.runs_path, csv_text(RUN_COLUMNS, []))
        _append_line(self.runs_path, csv_line)

    def rewrite(self, order: Callable[[RunRow], Any] | None = None) -> None:
        """Rewrite the three files atomically, rows sorted by ``order`` (default: the row key)."""
        rows = sorted(self.rows.values(), key=order or (lambda row: row.key))
        atomic_write_text(self.inputs_path, "".join(_json_line(row.inputs_record()) for row in rows))
        atomic_write_text(self.paths_path, "".join(_json_line(row.path_record()) for row in rows))
        atomic_write_text(self.runs_path, csv_text(RUN_COLUMNS, [row.csv_values() for row in rows]))


def _json_line(record: dict[str, Any]) -> str:
    return json.dumps(record, separators=(",", ":"), sort_keys=False) + "\n"


def _key_text(key: RowKey) -> str:
    return "map {}, query {}, planner {}, repeat {}".format(*key)


def _keyed_records(path: Path) -> Iterable[tuple[RowKey, dict[str, Any]]]:
    """The JSON records of a ``.jsonl`` side file with their row keys; RecordsError on a bad line."""
    for number, line in enumerate(_complete_lines(path), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            key = (record["map"], record["query"], record["planner"], int(record["repeat"]))
        except (ValueError, KeyError, TypeError) as exc:
            raise RecordsError(f"{path}: line {number} is not a row record: {exc}") from exc
        yield key, record


def read_paths(out: str | Path) -> dict[RowKey, list[list[int]]]:
    """The paths of a finished output folder's ``paths.jsonl`` by row key, read only (a report
    must not rewrite a folder that a benchmark may still be appending to, as :class:`RunStore` does)."""
    return {
        key: record["path"] for key, record in _keyed_records(Path(out) / "paths.jsonl") if record.get("path")
    }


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


LOCK_FILE = ".bench.lock"


class FolderLock:
    """An exclusive lock on an output folder for as long as a run writes there.

    ``fcntl.flock`` on ``<folder>/.bench.lock``: the kernel releases it when the process ends,
    however it ends, so a killed run never leaves a stale lock. The file holds the owner's pid,
    for the message a second run gets.
    """

    def __init__(self, folder: str | Path) -> None:
        import fcntl

        self.path = Path(folder) / LOCK_FILE
        self._handle = open(self.path, "a+", encoding="utf-8")  # noqa: SIM115 (held until release)
        try:
            fcntl.flock(self._handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._handle.seek(0)
            owner = self._handle.read().strip() or "unknown"
            self._handle.close()
            raise RecordsError(
                f"{Path(folder)}: another bench.run (pid {owner}) is writing there; "
                "wait for it to finish, or use another --out"
            ) from None
        self._handle.seek(0)
        self._handle.truncate()
        self._handle.write(str(os.getpid()))
        self._handle.flush()

    def release(self) -> None:
        """Give the lock up (the file stays: removing it could let two runs lock different files)."""
        if not self._handle.closed:
            self._handle.close()
