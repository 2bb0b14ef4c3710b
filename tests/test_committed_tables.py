"""The committed run tables are what the report code makes of the committed rows, byte for byte:
every number of ``summary`` (success, ratio intervals, median times and their intervals, the
repeats' spread, set-up, expansions) and of the case tables (Sum, Time over the repeats, bold)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.harness.records import read_rows
from bench.report.summary import write_summary
from bench.report.tables import labelled_methods, write_case_tables
from planners.registry import changed_params

RESULTS = Path(__file__).resolve().parents[1] / "results"
RUNS = ["families/test", "families/rugged-test", "families/canyon-test", "families/real-test", "test_all"]


@pytest.mark.parametrize("run", RUNS)
def test_the_committed_tables_are_the_report_of_the_committed_rows(run, tmp_path) -> None:
    folder = RESULTS / run
    meta = json.loads((folder / "meta.json").read_text())
    rows = read_rows(folder)
    named = list(meta["options"]["planners"])
    planners = named + sorted(set(rows["planner"]) - set(named))
    params = {name: planned["params"] for name, planned in meta["planners"].items()}
    with labelled_methods({name: changed_params(name, given) for name, given in params.items()}):
        written = write_case_tables(rows, planners, tmp_path) + write_summary(
            rows, planners, tmp_path, seed=int(meta["options"]["seed"])
        )
    assert len(written) >= 3 and any(path.name == "summary.csv" for path in written)
    for path in written:
        committed = folder / "tables" / path.name
        assert path.read_bytes() == committed.read_bytes(), f"{committed} is not the report of its rows"
