"""``runs.csv``'s ``network_s``: a learned heuristic's network time apart from its search, empty for
the other planners, and older ``runs.csv`` files without the column (docs/contract.md section 5.1)."""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import pytest
from conftest import query_job
from test_learned_astar import stub_weights, walled_map

import lopa  # noqa: F401  (registers learned-astar)
from bench.harness.records import RUN_COLUMNS, RecordsError, RunStore, columns_without, read_rows
from bench.harness.runner import PlannerSpec, malformed, query_events
from bench.report.summary import DISPLAY_COLUMNS, display_cells, summarize
from planners.base import PlanResult


def harness_rows(tmp_path) -> list:
    """The harness's rows of two queries on a small walled map: ``learned-astar`` (stub weights), A*."""
    weights, _ = stub_weights(tmp_path, cf_one=False)
    terrain = walled_map()
    job = query_job(terrain, "q0", (3, 2), (20, 25), ("learned-astar", "astar"))
    learned = PlannerSpec("learned-astar", (("weights", str(weights)),))
    job = replace(job, planners=(learned, PlannerSpec("astar")))
    rows = []
    for query, start, goal in (("q0", (3, 2), (20, 25)), ("q1", (22, 28), (0, 0))):
        events = query_events(replace(job, query=query, start=start, goal=goal))
        rows += [event[2].row for event in events if event[0] == "row"]
    return rows


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    return harness_rows(tmp_path_factory.mktemp("weights"))


def test_only_learned_astar_rows_carry_network_s_and_it_is_part_of_time_s(rows, tmp_path):
    assert {r.planner for r in rows} == {"learned-astar", "astar"} and all(r.success for r in rows)
    for row in rows:
        if row.planner == "learned-astar":
            assert 0 < row.network_s < row.time_s
        else:
            assert row.network_s is None
    store = RunStore(tmp_path / "run")
    for row in rows:
        store.append(replace(row, inputs={"k": 1}))
    with open(tmp_path / "run" / "runs.csv", newline="") as handle:
        cells = list(csv.DictReader(handle))
    assert list(cells[0]) == list(RUN_COLUMNS)
    by_planner = {c["planner"]: c["network_s"] for c in cells}
    assert by_planner["astar"] == "" and float(by_planner["learned-astar"]) > 0
    frame = read_rows(tmp_path / "run")
    assert frame.loc[frame["planner"] == "astar", "network_s"].isna().all()


def test_a_malformed_network_s_fails_the_row():
    assert "network_s" in malformed(PlanResult(path=None, network_s=-1.0))
    assert "network_s" in malformed(PlanResult(path=None, network_s=math.nan))
    assert malformed(PlanResult(path=None, network_s=0.0)) is None


def write_legacy(folder, rows) -> None:
    """``rows`` stored by the run store, then ``runs.csv`` rewritten without ``network_s``, as a
    harness before that column wrote it (the rows have no network time, as none had then)."""
    store = RunStore(folder)
    for row in rows:
        store.append(replace(row, inputs={"k": 1}, network_s=None))
    with open(folder / "runs.csv", newline="") as handle:
        records = list(csv.DictReader(handle))
    with open(folder / "runs.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, columns_without("network_s"), lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: v for k, v in r.items() if k != "network_s"} for r in records)


def test_a_runs_csv_written_before_network_s_loads_resumes_and_gains_the_column(rows, tmp_path):
    folder = tmp_path / "old"
    write_legacy(folder, rows[:3])
    assert (folder / "runs.csv").read_text().splitlines()[0] == ",".join(columns_without("network_s"))
    assert read_rows(folder)["network_s"].isna().all()  # a report reads it as it is
    store = RunStore(folder)  # its checksums hold: nothing is refused
    assert len(store) == 3 and all(r.network_s is None for r in store.rows.values())
    assert (folder / "runs.csv").read_text().splitlines()[0] == ",".join(RUN_COLUMNS)
    store.append(replace(rows[3], inputs={"k": 1}))  # the resumed run adds a row with its network time
    again = RunStore(folder)
    assert len(again) == 4 and again.rows[rows[3].key].network_s == rows[3].network_s


def test_emptying_a_network_s_cell_is_an_edit_the_store_refuses(rows, tmp_path):
    folder = tmp_path / "run"
    store = RunStore(folder)
    learned = next(r for r in rows if r.planner == "learned-astar")
    store.append(replace(learned, inputs={"k": 1}))
    text = (folder / "runs.csv").read_text()
    cell = repr(learned.network_s)
    assert text.count(cell) == 1
    (folder / "runs.csv").write_text(text.replace(cell, ""))
    with pytest.raises(RecordsError, match="differ from what the harness wrote"):
        RunStore(folder)


def test_the_summary_shows_the_median_network_time_for_learned_astar_only(rows, tmp_path):
    store = RunStore(tmp_path / "run")
    for row in rows:
        store.append(replace(row, inputs={"k": 1}))
    frame = store.frame()
    lines = {line.planner: line for line in summarize(frame, ["learned-astar", "astar"])}
    mine = frame.loc[frame["planner"] == "learned-astar", "network_s"]
    assert lines["learned-astar"].median_network_s == pytest.approx(mine.median())
    assert math.isnan(lines["astar"].median_network_s)
    column = DISPLAY_COLUMNS.index("Network (s)")
    assert display_cells(lines["astar"])[column] == ""
    assert float(display_cells(lines["learned-astar"])[column]) == pytest.approx(mine.median(), abs=5e-5)
