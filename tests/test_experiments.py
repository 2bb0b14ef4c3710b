"""Smoke tests of ``python -m bench.studies.experiments`` on tiny maps; its table and figure helpers."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from conftest import small_map_set

from bench.report.tables import frame_table
from bench.studies.experiments import (
    EXP1_MAP_SEED,
    c2_sentence,
    experiment1_map,
    globality_table,
    main,
    paired_ratio_difference,
    reach_table,
    window_excursion,
)
from bench.studies.training_curves import windowed
from lopa.model.baselines import ldqn_spec
from lopa.model.weights import save_weights
from lopa.train.dqn import EPISODE_FIELDS
from lopa.train.runlog import episodes_done, sustained_success_episode
from terrain.generator import GeneratorParams, generate_map
from terrain.mapsets import load_map_set, write_map_set
from terrain.sampling import sample_query


@pytest.fixture
def tiny_set(tmp_path):
    """Two 12 x 12 maps with a ``case1`` and two random queries."""
    maps, queries = [], []
    for i in range(2):
        terrain = generate_map(900 + i, GeneratorParams(rows=12, cols=12), name=f"tiny_{i}")
        rng = np.random.default_rng(i)
        taken: set = set()
        ids = ["case1", "q0"] if i == 0 else ["q0", "q1"]
        queries += [sample_query(terrain, q, rng, 500.0, taken=taken) for q in ids]
        maps.append(terrain)
    return write_map_set(tmp_path / "tiny", maps, queries)


@pytest.fixture
def random_ldqn(tmp_path, monkeypatch):
    spec = ldqn_spec()
    sidecar = {"planner": "ldqn", "network_kwargs": spec.network_kwargs}
    path = save_weights(tmp_path / "ldqn.safetensors", spec.build_network().state_dict(), sidecar)
    monkeypatch.setenv("LDQN_WEIGHTS", str(path))
    monkeypatch.setenv("LOPA_WEIGHTS", str(tmp_path / "no_lopa.safetensors"))
    return path


def test_experiment1_map_is_seeded_and_sized():
    a, b = experiment1_map(50), experiment1_map(50)
    assert a.elevation.shape == (50, 50) and a.metadata["seed"] == EXP1_MAP_SEED
    np.testing.assert_array_equal(a.elevation, b.elevation)


def test_exp1_two_episodes_writes_logs_and_figure(tmp_path):
    out = tmp_path / "exp1"
    code = main(["exp1", "--episodes", "2", "--seeds", "0", "--out", str(out), "--map-size", "12",
                 "--max-steps", "5", "--set", "n_envs=2", "--set", "eval_max_queries=2",
                 "--set", "num_threads=1"])  # fmt: skip
    assert code == 0
    assert (out / "fig4_training.png").stat().st_size > 10_000
    episodes = pd.read_csv(out / "episodes.csv")
    assert set(episodes["method"]) == {"lopa", "dqn"}
    assert (episodes.groupby("method").size() >= 2).all()
    assert (episodes["steps"] <= 5).all()
    assert (out / "runs" / "dqn_seed0" / "dqn.safetensors").is_file()
    assert load_map_set(out / "map").map_names() == ["exp1_12x12_s5050"]
    assert "| lopa_seed0 | 2 |" in (out / "progress.md").read_text()


def test_exp1_report_only_trains_nothing_and_lists_the_runs_not_started(tmp_path, capsys):
    out = tmp_path / "exp1"
    small = ["--map-size", "12", "--max-steps", "5", "--set", "n_envs=2", "--set", "eval_max_queries=2"]
    report = ["exp1", "--report-only", "--episodes", "4", "--seeds", "0,1", "--out", str(out), *small]
    assert main(report) == 2 and "no run of ['lopa', 'dqn'] has started" in capsys.readouterr().err
    run = out / "runs" / "lopa_seed0"  # the logs of a run two episodes in, as the trainer writes them
    run.mkdir(parents=True)
    episodes = pd.DataFrame({field: [0, 0] for field in EPISODE_FIELDS}).assign(episode=[0, 1], success=False)
    episodes.to_csv(run / "episodes.csv", index=False)
    assert main(report) == 0
    progress = (out / "progress.md").read_text()
    assert "| lopa_seed0 | 2 |" in progress and "(so far)" in progress
    assert "| lopa_seed1 | 0 | not started |" in progress and "| dqn_seed1 | 0 | not started |" in progress
    assert not (out / "runs" / "dqn_seed0").exists()  # nothing was trained


def test_exp1_rejects_unknown_methods_and_bad_seeds(tmp_path, capsys):
    assert main(["exp1", "--episodes", "2", "--out", str(tmp_path), "--methods", "ppo"]) == 2
    assert main(["exp1", "--episodes", "2", "--out", str(tmp_path), "--seeds", "a,b"]) == 2
    assert "--seeds" in capsys.readouterr().err


def test_windowed_counts_failures_per_window():
    success = [True, False, False, True, "False"]
    frame = pd.DataFrame(
        {
            "episode": range(5),
            "return": [1.0, 3.0, 5.0, 7.0, 9.0],
            "steps": [10, 20, 30, 40, 50],
            "success": success,
        }
    )
    w = windowed(frame, 2)
    assert w["episode"].tolist() == [2, 4, 5]
    assert w["reward"].tolist() == [2.0, 6.0, 9.0]
    assert w["failed"].tolist() == [1, 1, 1]


def test_exp2_runs_ldqn_and_dijkstra_and_leaves_out_missing_lopa(tmp_path, tiny_set, random_ldqn):
    out = tmp_path / "exp2"
    assert main(["exp2", "--maps", str(tiny_set), "--out", str(out), "--no-progress"]) == 0
    record = json.loads((out / "experiment.json").read_text())
    assert record["run"] == ["ldqn", "dijkstra"] and "no_lopa.safetensors" in record["left_out"]["lopa"]
    runs = pd.read_csv(out / "runs.csv")
    assert set(runs["planner"]) == {"ldqn", "dijkstra"} and len(runs) == 8
    table = pd.read_csv(out / "exp2_table.csv").set_index("Method")
    assert table.loc["Dijkstra", "Success rate"] == 1.0
    assert table.loc["Dijkstra", "Mean ratio"] == pytest.approx(1.0)
    assert "| Method |" in (out / "exp2_table.md").read_text()
    reach = pd.read_csv(out / "exp2_reach.csv").set_index("Optimal path vs start window")
    paths = [json.loads(line) for line in (out / "paths.jsonl").read_text().splitlines()]
    optimal = [p["path"] for p in paths if p["planner"] == "dijkstra"]
    outside = sum(window_excursion(path) > 0 for path in optimal)
    assert list(reach["Queries"]) == [4 - outside, outside]
    solved = runs[(runs["planner"] == "ldqn") & runs["success"]]
    assert reach["LDQN solved"].sum() == len(solved)
    assert (out / "figures" / "paths_case1.png").is_file()
    assert (out / "figures" / "profile_case1.png").is_file()


def test_exp3_runs_the_classical_planners(tmp_path, tiny_set, random_ldqn):
    out = tmp_path / "exp3"
    argv = ["exp3", "--maps", str(tiny_set), "--out", str(out), "--planners", "lopa,astar,dijkstra",
            "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    runs = pd.read_csv(out / "runs.csv")
    assert set(runs["planner"]) == {"astar", "dijkstra"}
    assert runs["success"].all()
    assert np.allclose(runs["ratio"], 1.0)
    assert (out / "tables" / "case1.md").is_file()


def test_exp3_with_only_missing_learned_planners_fails_cleanly(tmp_path, tiny_set, random_ldqn, capsys):
    assert main(["exp3", "--maps", str(tiny_set), "--out", str(tmp_path / "x"), "--planners", "lopa"]) == 2
    assert "none of the planners" in capsys.readouterr().err


def test_globality_table_compares_on_commonly_solved_queries():
    runs = pd.DataFrame(
        {
            "map": ["m"] * 4,
            "query": ["a", "a", "b", "b"],
            "planner": ["x", "y", "x", "y"],
            "repeat": [0] * 4,
            "success": [True, True, True, False],
            "ratio": [1.5, 1.1, 3.0, np.nan],
        }
    )
    table = globality_table(runs, ["x", "y"]).set_index("Method")
    assert table.loc["x", "Success rate"] == 1.0 and table.loc["y", "Success rate"] == 0.5
    assert table.loc["x", "Mean ratio"] == pytest.approx(2.25)
    assert table.loc["x", "Mean ratio (common)"] == pytest.approx(1.5)
    assert table.loc["x", "Common queries"] == 1


def c2_runs(lopa_ratios, ldqn_ratios):
    """runs.csv rows of lopa and ldqn on the same queries (NaN: a failure)."""
    n = len(lopa_ratios)
    ratios = [*lopa_ratios, *ldqn_ratios]
    return pd.DataFrame(
        {
            "map": ["m"] * 2 * n,
            "query": [f"q{k}" for k in range(n)] * 2,
            "planner": ["lopa"] * n + ["ldqn"] * n,
            "repeat": [0] * 2 * n,
            "optimum": [1000.0] * 2 * n,
            "success": [not np.isnan(r) for r in ratios],
            "ratio": ratios,
        }
    )


def test_c2_pairs_the_queries_both_solved_and_says_what_the_interval_decides():
    row = paired_ratio_difference(c2_runs([1.0, 1.1, 1.2, np.nan], [1.5, 1.4, np.nan, 1.3]), "lopa")
    assert (row["queries"], row["planner_successes"], row["baseline_successes"], row["both_solved"]) == (
        4,
        3,
        3,
        2,
    )
    assert row["mean_difference"] == pytest.approx(0.4)  # (0.5 + 0.3) / 2, on q0 and q1 only
    assert 0 < row["ci_low"] <= row["mean_difference"] <= row["ci_high"]
    assert "fewer than 10 queries and does not decide C2" in c2_sentence(row)  # 2 queries decide nothing
    better = paired_ratio_difference(c2_runs([1.0] * 12, [1.2, 1.3] * 6), "lopa")
    assert better["ci_low"] > 0 and "supports C2" in c2_sentence(better)
    mixed = paired_ratio_difference(c2_runs([1.0, 1.5] * 6, [1.5, 1.0] * 6), "lopa")
    assert mixed["mean_difference"] == pytest.approx(0.0) and "does not decide C2" in c2_sentence(mixed)
    worse = paired_ratio_difference(c2_runs([1.5, 1.6, 1.7] * 4, [1.0, 1.1, 1.0] * 4), "lopa")
    assert worse["ci_high"] < 0 and "contradicts C2" in c2_sentence(worse)


def test_reach_table_splits_queries_by_their_optimal_paths_excursion(tmp_path):
    rows, paths = [], []
    for q, optimal in (("a", [[10, 10], [10, 20]]), ("b", [[10, 10], [40, 15], [10, 20]])):  # b: 30 rows out
        for planner, success in (("dijkstra", True), ("lopa", q == "a"), ("ldqn", True)):
            rows.append({"map": "m", "query": q, "planner": planner, "repeat": 0, "success": success})
            paths.append({"map": "m", "query": q, "planner": planner, "repeat": 0, "path": optimal})
    pd.DataFrame(rows).to_csv(tmp_path / "runs.csv", index=False)
    (tmp_path / "paths.jsonl").write_text("".join(json.dumps(p) + "\n" for p in paths))
    table = reach_table(tmp_path, ["lopa", "ldqn", "dijkstra"])
    assert table["Queries"].tolist() == [1, 1] and table["Most cells outside"].tolist() == [0, 20]
    assert table["LOPA solved"].tolist() == [1, 0] and table["LDQN solved"].tolist() == [1, 1]


def test_window_excursion_counts_the_cells_a_path_leaves_the_widened_rectangle_by():
    path = [(10, 10), (10, 11), (3, 15), (10, 20)]  # ends on row 10; one detour 7 rows up
    assert window_excursion(path, margin=10) == 0
    assert window_excursion(path, margin=5) == 2
    assert window_excursion([(0, 0), (0, 1)], margin=0) == 0


def test_sustained_success_is_the_first_episode_from_which_success_holds():

    evals = pd.DataFrame({"episode": [100, 200, 300, 400, 500], "success_rate": [0.95, 0.5, 0.9, 1.0, 0.95]})
    assert sustained_success_episode(evals) == 300
    assert sustained_success_episode(evals, threshold=0.99) is None  # the last one is below
    assert sustained_success_episode(evals.iloc[:1]) == 100
    assert sustained_success_episode(evals.iloc[:0]) is None


def test_the_ablation_trains_both_variants_and_reports_val_and_test(tmp_path, capsys):
    train = small_map_set(tmp_path / "train", "t", [1])
    val, test = small_map_set(tmp_path / "val", "v", [2]), small_map_set(tmp_path / "test", "s", [3])
    out = tmp_path / "ablation"
    small = [
        "--set",
        "n_envs=2",
        "--set",
        "max_steps=5",
        "--set",
        "eval_max_queries=1",
        "--set",
        "num_threads=1",
    ]
    argv = [
        "ablation",
        "--episodes",
        "2",
        "--seeds",
        "0",
        "--out",
        str(out),
        "--sets",
        f"{train},{val},{test}",
        *small,
    ]
    assert main(argv) == 0
    report = pd.read_csv(out / "ablation.csv")
    assert list(report["Variant"]) == ["greedy", "expert"]
    assert {"val success", "val mean ratio", "test success", "test mean ratio", "test worst ratio"} <= set(
        report.columns
    )
    queries = pd.read_csv(out / "ablation_queries.csv")  # one row per variant, seed, set and query
    assert len(queries) == 2 * (len(load_map_set(val).queries) + len(load_map_set(test).queries))
    assert set(queries["variant"]) == {"greedy", "expert"} and set(queries["set"]) == {str(val), str(test)}
    assert (out / "ablation_training.png").is_file() and (out / "ablation_val.png").is_file()
    sidecar = json.loads((out / "runs" / "greedy_seed0" / "lopa.json").read_text())
    assert sidecar["config"]["heuristic"] == "greedy"
    assert (
        json.loads((out / "runs" / "expert_seed0" / "lopa.json").read_text())["config"]["heuristic"]
        == "expert"
    )
    assert main([*argv, "--variants", "ppo"]) == 2 and "--variants must be of" in capsys.readouterr().err
    other = ["--sets", f"{train},{test},{val}"]  # the same runs resumed on other sets would mix inputs
    assert main([*argv, *other]) == 2 and "this study was run with other sets" in capsys.readouterr().err
    assert main([*argv, "--set", "episodes=9"]) == 2 and "--episodes" in capsys.readouterr().err


def test_frame_tables_keep_integers_and_leave_missing_cells_empty():
    frame = pd.DataFrame(
        {"n": [3, 4], "ratio": [1.23456, np.nan], "episode": pd.array([200, None], dtype="Int64")}
    )
    table = frame_table(frame)
    assert table.cells == [["3", "1.235", "200"], ["4", "", ""]]


def test_a_log_with_only_its_header_counts_no_episodes(tmp_path):
    (tmp_path / "episodes.csv").write_text("episode,return\n")
    assert episodes_done(tmp_path / "episodes.csv") == 0 and episodes_done(tmp_path / "none.csv") == 0
    (tmp_path / "episodes.csv").write_text("episode,return\n0,1.0\n1,2.0\n")
    assert episodes_done(tmp_path / "episodes.csv") == 2


def test_paired_differences_keep_the_queries_both_solved_in_the_first_ones_order():
    from bench.report.summary import paired_differences

    first = pd.Series([1.2, np.nan, 1.5, 1.1], index=["b", "a", "c", "d"])
    second = pd.Series([1.0, 1.0, np.nan, 1.0], index=["a", "b", "c", "e"])
    differences = paired_differences(first, second)
    assert list(differences.index) == ["b"] and differences["b"] == pytest.approx(0.2)
