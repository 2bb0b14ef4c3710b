"""``bench.studies.learned_search``: the learned heuristic against weighted A* at matched expansions."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from test_learned_astar import stub_weights, walled_map

from bench.studies import learned_search
from bench.studies.learned_search import LEARNED, equal_expansions, matched_weight, point_summary, query_lines
from terrain.mapsets import write_map_set
from terrain.query import Query


def test_the_matched_weight_is_interpolated_in_log_expansions_inside_the_sweep():
    curve = pd.DataFrame({"weight": [1.5, 1.0, 1.1], "median_expanded": [100.0, 400.0, 200.0]})
    assert matched_weight(curve, 400 / np.sqrt(2)) == pytest.approx(1.05)  # halfway in log between 1 and 1.1
    assert matched_weight(curve, 200.0) == pytest.approx(1.1)
    assert matched_weight(curve, 50.0) is None and matched_weight(curve, 800.0) is None


def test_a_points_summary_has_neural_astars_metrics_and_the_time_split():
    keys = {"map": ["m", "m"], "query": ["q0", "q1"], "repeat": [0, 0], "optimum": [10.0, 20.0]}
    astar = pd.DataFrame({**keys, "expanded": [100, 200]})
    mine = pd.DataFrame({**keys, "success": [True, True], "ratio": [1.0, 1.1], "expanded": [50, 100],
                         "time_s": [0.010, 0.030], "network_s": [0.008, 0.020]})  # fmt: skip
    summary = point_summary(query_lines(mine, astar))
    assert summary["median_share"] == 0.5 and summary["opt"] == 0.5 and summary["exp"] == 0.5
    assert summary["hmean"] == pytest.approx(0.5) and summary["mean_ratio"] == pytest.approx(1.05)
    assert summary["network_ms"] == pytest.approx(14.0) and summary["search_ms"] == pytest.approx(6.0)
    classical = point_summary(query_lines(mine.assign(network_s=np.nan), astar))
    assert np.isnan(classical["network_ms"]) and np.isnan(classical["search_ms"])


def test_equal_expansions_pairs_the_learned_heuristic_with_the_matched_point():
    table = pd.DataFrame(
        {"family": ["f"] * 4, "planner": ["astar", "wastar", "wastar", LEARNED],
         "weight": [1.0, 1.1, 1.3, 1.0],
         "matched": [False, False, True, False], "median_expanded": [400.0, 250.0, 210.0, 200.0],
         "mean_ratio": [1.0, 1.01, 1.02, 1.03], "opt": [1.0, 0.5, 0.2, 0.1], "success_rate": [1.0] * 4,
         "network_ms": [np.nan, np.nan, np.nan, 8.0], "search_ms": [np.nan, np.nan, np.nan, 1.0],
         "median_time_ms": [2.0, 1.5, 1.2, 9.0]}
    )  # fmt: skip
    (line,) = equal_expansions(table).itertuples(index=False)
    assert line.wastar_weight == 1.3 and line.wastar_ratio == 1.02 and line.learned_ratio == 1.03
    assert (line.learned_expanded, line.wastar_expanded) == (200.0, 210.0)
    assert line.learned_network_ms == 8.0 and line.wastar_time_ms == 1.2


def test_the_study_runs_end_to_end_on_a_tiny_set(tmp_path, monkeypatch):
    weights, _ = stub_weights(tmp_path, cf_one=False)
    monkeypatch.setenv("LEARNED_ASTAR_WEIGHTS", str(weights))
    maps = [walled_map(seed) for seed in (3, 4)]
    pairs = [((3, 2), (20, 25)), ((22, 28), (0, 0)), ((0, 29), (23, 1))]
    queries = [Query(m.name, f"q{i}", start, goal) for m in maps for i, (start, goal) in enumerate(pairs)]
    family = str(write_map_set(tmp_path / "tiny", maps, queries))
    out = tmp_path / "out"
    learned_search.main(["--families", family, "--wastar-weights", "1.2,3", "--learned-weights", "1",
                         "--out", str(out), "--runs", str(tmp_path / "runs"), "--no-progress"])  # fmt: skip
    for name in ("learned_search.csv", "learned_search.tex", "equal_expansions.md", "learned_search.png",
                 "learned_search.pdf", "meta.json"):  # fmt: skip
        assert (out / name).is_file(), name
    table = pd.read_csv(out / "learned_search.csv")
    learned = table[table["planner"] == LEARNED].iloc[0]
    assert learned["success_rate"] == 1.0 and 0 < learned["network_ms"] < learned["median_time_ms"]
    weighted = table[table["planner"].isin(["astar", "wastar"])]
    assert weighted["network_ms"].isna().all() and table["matched"].sum() == 1
    matched = table[table["matched"]].iloc[0]
    gaps = np.abs(np.log(weighted["median_expanded"] / learned["median_expanded"]))
    assert abs(np.log(matched["median_expanded"] / learned["median_expanded"])) == pytest.approx(gaps.min())
    meta = json.loads((out / "meta.json").read_text())
    assert list(meta["matched_weights"].values()) == [matched["weight"]]
    (pair,) = pd.read_csv(out / "equal_expansions.csv").itertuples(index=False)
    assert pair.wastar_weight == matched["weight"] and pair.learned_ratio == learned["mean_ratio"]
