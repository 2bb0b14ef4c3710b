"""bench.run on a map set whose files are made on first use (like large-test's big maps)."""

from __future__ import annotations

import json

from conftest import made_on_first_use_set, read_csv

from bench.run import main


def test_a_run_on_generated_maps_scores_every_query_and_records_the_manifest_hash(tmp_path, monkeypatch):
    monkeypatch.setenv("LOPA_BENCH_CACHE", str(tmp_path / "cache"))
    root, _, queries = made_on_first_use_set(tmp_path / "gen", 30, 18)
    out = tmp_path / "out"
    assert (
        main(["--maps", str(root), "--planners", "astar", "--out", str(out), "--no-figures", "--no-progress"])
        == 0
    )
    rows = read_csv(out / "runs.csv")
    assert len(rows) == len(queries) and all(row["success"] == "True" for row in rows)
    manifest = {row["file"]: row["sha256"] for row in read_csv(root / "manifest.csv")}
    assert json.loads((out / "meta.json").read_text())["map_files"] == manifest
