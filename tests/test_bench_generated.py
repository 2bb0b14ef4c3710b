"""bench.run on a map set whose files are made on first use (like large-test's big maps)."""

from __future__ import annotations

import csv
import json

import numpy as np

from bench.run import main
from terrain.families import large_params, long_queries
from terrain.generator import generate_map
from terrain.mapsets import write_map_set


def test_a_run_on_generated_maps_scores_every_query_and_records_the_manifest_hash(tmp_path, monkeypatch):
    monkeypatch.setenv("LOPA_BENCH_CACHE", str(tmp_path / "cache"))
    maps = [generate_map(s, large_params(30), name=f"g{s}") for s in (1, 2)]
    queries = [q for t in maps for q in long_queries(t, 2, np.random.default_rng(0), 18)]
    root = write_map_set(tmp_path / "gen", maps, queries, generate_above=0)
    out = tmp_path / "out"
    assert (
        main(["--maps", str(root), "--planners", "astar", "--out", str(out), "--no-figures", "--no-progress"])
        == 0
    )
    with open(out / "runs.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == len(queries) and all(row["success"] == "True" for row in rows)
    with open(root / "manifest.csv", newline="") as handle:
        manifest = {row["file"]: row["sha256"] for row in csv.DictReader(handle)}
    assert json.loads((out / "meta.json").read_text())["map_files"] == manifest
