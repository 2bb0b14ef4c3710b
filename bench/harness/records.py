"""``runs.csv``, ``paths.jsonl``, ``inputs.jsonl``: the benchmark's rows on disk, written so a run can resume.

``inputs.jsonl`` holds, for every row, the fingerprint of everything the row was computed from
(:mod:`bench.harness.fingerprint`): a resume compares it with the present inputs before it keeps a row.

Why appending plus a final rewrite: a long run must keep every row it has computed when it
is interrupted, so each row is appended (one ``write`` of a whole line, flushed) the moment it
exists: its inputs record first, then its path, then its ``runs.csv`` line, so a row on disk
always has the other two. A crash can at worst leave a last line without its newline, or side
records of a row whose ``runs.csv`` line never came; :class:`RunStore` drops those when it reopens
the files (rewriting them in their order; a folder with neither is only read). At the end all
three files are rewritten atomically, in a canonical order, so that two runs of the same work
give the same files whatever order the workers finished in.

Each row's ``inputs.jsonl`` record also holds ``row_sha256``, the checksum of the row as written
(its ``runs.csv`` cells, its path and its inputs): a reopened folder whose rows do not match
their checksums (edited by hand), or whose ``runs.csv`` holds one row twice, is refused with the
rows named. A row's ``error`` is capped at :data:`ERROR_MAX_CHARS`, so no message can make
``runs.csv`` unreadable; what a planner printed goes, capped too, into ``output.jsonl``.

Every other file the harness writes goes through :mod:`terrain.plumbing.files`' atomic writer, so a
Ctrl-C never leaves a half-written table.
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from terrain.plumbing.errors import LopaBenchError
from terrain.plumbing.files import atomic_write_text, csv_text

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
    "network_s",
    "expanded",
    "steps",
    "peak_rss_mb",
    "error",
)
"""contract section 5's ``runs.csv`` columns, in order."""

NUMERIC_COLUMNS: tuple[str, ...] = RUN_COLUMNS[RUN_COLUMNS.index("energy_kj") : RUN_COLUMNS.index("error")]
"""The numeric columns, ``energy_kj`` .. ``peak_rss_mb``."""

NETWORK_COLUMN = "network_s"
"""The part of ``time_s`` a planner's network took (``PlanResult.network_s``)."""

MEMORY_COLUMN = "peak_rss_mb"
"""The worker's peak resident memory (:mod:`bench.harness.memory`)."""

ADDED_COLUMNS: tuple[str, ...] = (NETWORK_COLUMN, MEMORY_COLUMN)
"""The columns added to ``runs.csv`` since ``setup_s``: a ``runs.csv`` written before any of them
is read with their cells empty, keeps its rows' checksums, and is rewritten with them on resume."""


def columns_without(*dropped: str) -> tuple[str, ...]:
    """:data:`RUN_COLUMNS` less ``dropped``: the header of a ``runs.csv`` written before those columns."""
    return tuple(column for column in RUN_COLUMNS if column not in dropped)


OLDER_HEADERS: frozenset[tuple[str, ...]] = frozenset(
    columns_without(*lacking)
    for count in range(1, len(ADDED_COLUMNS) + 1)
    for lacking in itertools.combinations(ADDED_COLUMNS, count)
)
"""The headers of the ``runs.csv`` files written before one or more of :data:`ADDED_COLUMNS`."""

INT_COLUMNS: tuple[str, ...] = ("expanded", "steps")
"""The numeric columns that hold whole numbers (the others are floats)."""

UNSPLIT_COLUMNS: tuple[str, ...] = columns_without("setup_s", *ADDED_COLUMNS)
"""The columns of a ``runs.csv`` written before ``setup_s``, whose ``time_s`` included pricing the map."""

RowKey = tuple[str, str, str, int]
"""``(map, query, planner, repeat)``: what identifies a row, and what resuming skips."""


ERROR_MAX_CHARS = 2000
"""The most of a failure's message a row keeps (its start, which names the failure)."""


def capped(text: str, limit: int = ERROR_MAX_CHARS) -> str:
    """``text`` on one line and at most ``limit`` characters: its start and how much more there was.

    A capped text is within the limit, so capping again (when a row is read back) changes nothing.
    """
    text = " ".join(str(text).split())
    if len(text) <= limit:
        return text
    suffix = f"... ({len(text)} characters in all)"
    return text[: limit - len(suffix)] + suffix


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
    network_s: float | None = None
    """The part of ``time_s`` the planner's network took (``None``: the planner reports none)."""
    output: str = field(default="", repr=False)
    """The tail of what the planner printed on this row, in ``output.jsonl``."""
    peak_rss_mb: float | None = None
    """The peak resident memory of the worker that computed the row, up to and including it, MB
    (:func:`bench.harness.memory.peak_rss_mb`); ``None`` where nothing measured it."""

    def __post_init__(self) -> None:
        self.error = capped(self.error)

    @property
    def key(self) -> RowKey:
        return (self.map, self.query, self.planner, self.repeat)

    def csv_values(self, columns: tuple[str, ...] = RUN_COLUMNS) -> list[str]:
        """The row's cells as ``runs.csv`` writes them (floats round-trip exactly)."""
        return [_format_cell(getattr(self, column)) for column in columns]

    def path_record(self) -> dict[str, Any]:
        """The row's ``paths.jsonl`` object."""
        return self._keyed("path", self.path)

    def inputs_record(self) -> dict[str, Any]:
        """The row's ``inputs.jsonl`` object, with the row's checksum."""
        return {**self._keyed("inputs", self.inputs), "row_sha256": self.checksum()}

    def output_record(self) -> dict[str, Any]:
        """The row's ``output.jsonl`` object."""
        return self._keyed("output", self.output)

    def checksum(self) -> str:
        """sha256 of the row as the files hold it: its ``runs.csv`` cells, path and inputs. A row
        without one of :data:`ADDED_COLUMNS` is summed without that cell, as a harness before the
        column summed it, so that the rows of an older folder keep their checksums (filling the cell
        or emptying it changes the sum)."""
        missing = [c for c in ADDED_COLUMNS if getattr(self, c) is None]
        text = json.dumps(
            [self.csv_values(columns_without(*missing)), self.path, self.inputs],
            separators=(",", ":"),
            sort_keys=True,
        )
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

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
        return capped(value)  # one line and not too long, whatever the planner's message looked like
    return str(value)


def _parse_row(record: dict[str, str], where: str) -> RunRow:
    def number(column: str, kind: Callable[[str], Any]) -> Any:
        text = record.get(column, "") if column in ADDED_COLUMNS else record[column]  # older files lack them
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
            **{column: number(column, int if column in INT_COLUMNS else float) for column in NUMERIC_COLUMNS},
            error=record["error"],
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordsError(f"{where}: unreadable row {record!r}: {exc}") from exc


def _csv_records(path: Path, lines: list[str]) -> list[tuple[int, dict[str, str]]]:
    """``runs.csv``'s rows with their line numbers; RecordsError (one line) where it is not CSV.

    The field limit is lifted while reading: an over-long cell (an older harness wrote messages
    whole) is read, and capped, rather than ending the run with ``field larger than field limit``.
    """
    limit = csv.field_size_limit(sys.maxsize)
    reader = csv.DictReader(lines)
    try:
        return [(reader.line_num, record) for record in reader]
    except csv.Error as exc:
        raise RecordsError(f"{path}: line {reader.line_num} is not CSV: {exc}") from exc
    finally:
        csv.field_size_limit(limit)


def _is_torn(path: Path) -> bool:
    """Whether ``path`` ends in a line without its newline (a crash mid-append)."""
    if not path.exists() or path.stat().st_size == 0:
        return False
    with path.open("rb") as handle:
        handle.seek(-1, os.SEEK_END)
        return handle.read(1) != b"\n"


def _complete_lines(path: Path) -> list[str]:
    """The file's lines that end in a newline; a torn last line (a crash mid-write) is dropped."""
    if not path.exists():
        return []
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    return lines[:-1]  # the piece after the last newline is empty or torn


INPUTS_FILE = "inputs.jsonl"
OUTPUT_FILE = "output.jsonl"


class RunStore:
    """The rows of one output folder: read what exists, append new rows, rewrite canonically.

    A folder whose files disagree (a successful row without its path, any row without its
    inputs record or checksum: an older harness's folder, or a file deleted by hand), whose rows
    do not match their checksums, or whose ``runs.csv`` holds a row twice, is refused with a
    :class:`RecordsError`, since nothing could vouch for those rows.

    Arguments:
        out: the output folder (created if missing).
        read_only: read and check the rows, never write (an export of a finished run): a folder
            that would need mending (a torn last line, side records without their row) is refused.
    """

    def __init__(self, out: str | Path, read_only: bool = False) -> None:
        self.out = Path(out)
        self.read_only = read_only
        if not read_only:
            self.out.mkdir(parents=True, exist_ok=True)
        self.runs_path = self.out / "runs.csv"
        self.paths_path = self.out / "paths.jsonl"
        self.inputs_path = self.out / INPUTS_FILE
        self.output_path = self.out / OUTPUT_FILE
        self.rows: dict[RowKey, RunRow] = {}
        self._read()

    def _read(self) -> None:
        lines = _complete_lines(self.runs_path)
        header: list[str] = []
        if lines:
            header = next(csv.reader([lines[0]]))
            if tuple(header) == UNSPLIT_COLUMNS:
                raise RecordsError(
                    f"{self.runs_path}: written before setup_s (its time_s includes pricing the map), "
                    "so its times cannot be resumed with the split clocks; use another --out or delete it"
                )
            if tuple(header) != RUN_COLUMNS and tuple(header) not in OLDER_HEADERS:
                raise RecordsError(
                    f"{self.runs_path}: columns {header} are not runs.csv's {list(RUN_COLUMNS)}; "
                    "use another --out"
                )
            line_of: dict[RowKey, int] = {}
            for line, record in _csv_records(self.runs_path, lines):
                row = _parse_row(record, f"{self.runs_path}, line {line}")
                if row.key in line_of:
                    raise RecordsError(
                        f"{self.runs_path}: lines {line_of[row.key]} and {line} hold the same row "
                        f"({_key_text(row.key)}); keep one of them, or delete {self.out} to start afresh"
                    )
                line_of[row.key] = line
                self.rows[row.key] = row
        orphans = False  # a side record of a row that runs.csv lacks (its line was torn)
        for key, record in _keyed_records(self.paths_path):
            orphans |= key not in self.rows
            if key in self.rows:
                self.rows[key].path = record.get("path")
        checksums = {}
        for key, record in _keyed_records(self.inputs_path):
            orphans |= key not in self.rows
            if key in self.rows:
                self.rows[key].inputs = record.get("inputs")
                checksums[key] = record.get("row_sha256")
        for key, record in _keyed_records(self.output_path):
            orphans |= key not in self.rows
            if key in self.rows:
                self.rows[key].output = str(record.get("output") or "")
        self._check_complete()
        self._check_checksums(checksums)
        files = (self.runs_path, self.paths_path, self.inputs_path, self.output_path)
        older = tuple(header) in OLDER_HEADERS  # rewritten with the present header before appending
        if orphans or any(_is_torn(path) for path in files) or (older and not self.read_only):
            if self.read_only:
                raise RecordsError(
                    f"{self.out}: its row files end part-way (a run stopped while writing?); "
                    "rerun the run to finish it"
                )
            # before anything is appended after a torn line; the rows keep their order
            self._write(list(self.rows.values()))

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

    def _check_checksums(self, checksums: dict[RowKey, Any]) -> None:
        """RecordsError naming the rows whose files no longer hold what the harness wrote."""
        unsigned = [key for key in self.rows if not checksums.get(key)]
        if unsigned:
            raise RecordsError(
                f"{self.out}: {len(unsigned)} of {len(self.rows)} rows have no row_sha256 in {INPUTS_FILE} "
                f"(first: {_key_text(unsigned[0])}; an older harness's folder?), so they cannot be resumed; "
                f"delete {self.out} (or use another --out) to start afresh"
            )
        edited = [key for key, row in self.rows.items() if row.checksum() != checksums[key]]
        if edited:
            shown = "; ".join(_key_text(key) for key in edited[:5]) + ("; ..." if len(edited) > 5 else "")
            raise RecordsError(
                f"{self.out}: {len(edited)} of {len(self.rows)} rows differ from what the harness wrote "
                f"(runs.csv, paths.jsonl or inputs.jsonl edited by hand?): {shown}; restore them, "
                f"or delete {self.out} to start afresh"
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
        if row.output:
            _append_line(self.output_path, _json_line(row.output_record()))
        if not self.runs_path.exists() or self.runs_path.stat().st_size == 0:
            _append_line(self.runs_path, csv_text(RUN_COLUMNS, []))
        _append_line(self.runs_path, csv_line)

    def discard(self, keys: Iterable[RowKey]) -> int:
        """Forget the rows of ``keys`` and rewrite the files without them, the others in their order,
        so that the run computes them again; returns how many were stored."""
        dropped = [key for key in keys if self.rows.pop(key, None) is not None]
        if dropped:
            self._write(list(self.rows.values()))
        return len(dropped)

    def rewrite(self, order: Callable[[RunRow], Any] | None = None) -> None:
        """Rewrite the three files atomically, rows sorted by ``order`` (default: the row key)."""
        self._write(sorted(self.rows.values(), key=order or (lambda row: row.key)))

    def _write(self, rows: list[RunRow]) -> None:
        """``runs.csv`` first: a crash between the files leaves side records without a row, which
        the next open drops, never a row without its records (which could not be resumed)."""
        atomic_write_text(self.runs_path, csv_text(RUN_COLUMNS, [row.csv_values() for row in rows]))
        atomic_write_text(self.inputs_path, "".join(_json_line(row.inputs_record()) for row in rows))
        atomic_write_text(self.paths_path, "".join(_json_line(row.path_record()) for row in rows))
        printed = [row for row in rows if row.output]
        if printed or self.output_path.exists():
            atomic_write_text(self.output_path, "".join(_json_line(row.output_record()) for row in printed))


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
    must not mend a folder that a benchmark may still be appending to, as :class:`RunStore` mends
    a half-written last line)."""
    return {
        key: record["path"] for key, record in _keyed_records(Path(out) / "paths.jsonl") if record.get("path")
    }


def read_rows(out: str | Path) -> pd.DataFrame:
    """The rows of a finished output folder's ``runs.csv`` as :meth:`RunStore.frame` gives them,
    read only (for a report on a run; :class:`RunStore` may mend files as it opens them)."""
    path = Path(out) / "runs.csv"
    if not path.is_file():
        raise RecordsError(f"{path}: no such file, so {out} holds no run")
    lines = _complete_lines(path)
    rows = [_parse_row(record, f"{path}, line {line}") for line, record in _csv_records(path, lines)]
    return rows_frame(rows)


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
_HELD_LOCKS: set[FolderLock] = set()


def _drop_locks_in_child() -> None:
    """In a forked child, close the inherited lock files (closing is not unlocking: the parent keeps
    its lock), so that nothing the run forks (a worker, a planner's helper) can hold a folder's lock."""
    for lock in _HELD_LOCKS:
        lock._handle.close()
    _HELD_LOCKS.clear()


os.register_at_fork(after_in_child=_drop_locks_in_child)


class FolderLock:
    """An exclusive lock on an output folder for as long as a run writes there.

    ``fcntl.flock`` on ``<folder>/.bench.lock``: the kernel releases it when the process ends,
    however it ends, so a killed run never leaves a stale lock, and no forked child inherits it.
    The file holds the owner's pid, for the message a second run gets. Should the lock be held
    all the same while that pid is dead (a process an older harness forked, still running), the
    lock is taken over, with a one-line notice on stderr: the file is replaced by a fresh one.
    """

    def __init__(self, folder: str | Path) -> None:
        self.path = Path(folder) / LOCK_FILE
        handle = _try_lock(self.path)
        if handle is None:
            handle = self._take_over(Path(folder))
        handle.seek(0)
        handle.truncate()
        handle.write(str(os.getpid()))
        handle.flush()
        self._handle = handle
        _HELD_LOCKS.add(self)

    def _take_over(self, folder: Path) -> io.TextIOWrapper:
        """The lock of a dead owner, made anew; RecordsError while its owner runs.

        A second lock, held for the few calls this takes, keeps two runs from taking over at once.
        """
        guard = _try_lock(folder / f"{LOCK_FILE}.takeover")
        try:
            owner = _owner(self.path)
            if guard is None or owner is None or _alive(owner):
                raise RecordsError(
                    f"{folder}: another bench.run (pid {owner or 'unknown'}) is writing there; "
                    "wait for it to finish, or use another --out"
                )
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=f"{LOCK_FILE}.", suffix=".tmp")
            handle = open(fd, "a+", encoding="utf-8")  # noqa: SIM115 (held until release)
            try:
                _flock(handle)
                os.replace(tmp, self.path)
            except OSError:
                handle.close()
                Path(tmp).unlink(missing_ok=True)  # no stray temporary file beside the lock
                raise
            print(
                f"note: {folder}: taking over the lock of bench.run pid {owner}, which is no longer running "
                "(a process it started still held the lock)",
                file=sys.stderr,
            )
            return handle
        finally:
            if guard is not None:
                guard.close()

    def release(self) -> None:
        """Give the lock up (the file stays: removing it could let two runs lock different files)."""
        _HELD_LOCKS.discard(self)
        if not self._handle.closed:
            self._handle.close()


def _flock(handle: io.TextIOWrapper) -> None:
    import fcntl

    fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)


def _try_lock(path: Path) -> io.TextIOWrapper | None:
    """``path`` opened and exclusively locked, or None while someone else holds it."""
    handle = open(path, "a+", encoding="utf-8")  # noqa: SIM115 (held until release)
    try:
        _flock(handle)
    except OSError:
        handle.close()
        return None
    return handle


def _owner(path: Path) -> int | None:
    """The pid a lock file names, or None."""
    try:
        text = path.read_text(encoding="utf-8").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True
