"""bench.studies.same_paths and bench.studies.lopa_profile on a few queries, and the studies' check
of a choice option (:func:`bench.studies.cli.is_choice_of`)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from conftest import one_query_set

from bench.studies.cli import is_choice_of
from bench.studies.lopa_profile import profile
from bench.studies.same_paths import compare_folder, main


def recorded_run(tmp_path, planner: str = "astar"):
    """A run folder named after the paper test set, with the committed row of its first query
    (repeat 0: the committed run has three timing repeats of each row)."""
    folder = tmp_path / "test"
    folder.mkdir()
    source = Path(__file__).parents[1] / "results" / "families" / "test"
    runs = pd.read_csv(source / "runs.csv")
    wanted = (runs["planner"] == planner) & (runs["map"] == "test_000") & (runs["query"] == "case1")
    runs = runs[wanted & (runs["repeat"] == 0)]
    runs.to_csv(folder / "runs.csv", index=False)
    lines = [
        line
        for line in (source / "paths.jsonl").read_text().splitlines()
        if f'"planner":"{planner}","repeat":0,' in line and '"map":"test_000","query":"case1"' in line
    ]
    (folder / "paths.jsonl").write_text("\n".join(lines) + "\n")
    (folder / "meta.json").write_text((source / "meta.json").read_text())
    return folder


def test_same_paths_finds_none_on_a_committed_row_and_names_a_changed_one(tmp_path, capsys):
    folder = recorded_run(tmp_path)
    assert compare_folder(folder, ["astar"]) == []
    record = json.loads((folder / "paths.jsonl").read_text())
    record["path"][1] = [record["path"][1][0] + 1, record["path"][1][1]]  # another cell
    (folder / "paths.jsonl").write_text(json.dumps(record) + "\n")
    (difference,) = compare_folder(folder, ["astar"])
    assert "test_000 case1 astar" in difference
    assert main([str(folder), "--planners", "astar"]) == 1
    assert "1 of 1 rows differ" in capsys.readouterr().out


def test_same_paths_replans_with_the_runs_parameters_seed_and_cost_model(tmp_path):
    from bench.run import main as run_main
    from terrain.mapsets import Query

    sets = one_query_set(tmp_path / "hilly", 2, 40.0, 20, Query("m", "q1", (0, 0), (19, 17)))
    out = tmp_path / "run"
    params = ["--param", "astar.weight=3", "--param", "rrt.range=300"]
    options = [*params, "--cost-model", "distance", "--seed", "5"]
    argv = ["--maps", str(sets), "--planners", "astar,rrt", *options, "--out", str(out)]
    assert run_main([*argv, "--no-figures", "--no-progress"]) == 0
    assert compare_folder(out, ["astar", "rrt"], str(sets)) == []
    meta = json.loads((out / "meta.json").read_text())
    meta["planners"]["astar"]["params"]["weight"] = 1.0  # as if the run had used plain A*
    (out / "meta.json").write_text(json.dumps(meta))
    assert compare_folder(out, ["astar"], str(sets)) != []  # weight 3 is not optimal here


def test_lopa_profile_splits_each_query_into_its_parts():
    frame = profile("test", 2)
    assert len(frame) == 2 and (frame["steps"] > 0).all()
    parts = frame[["views_s", "network_s", "python_s"]]
    assert (parts > 0).all().all()
    assert parts.sum(axis=1).to_numpy() == pytest.approx(frame["total_s"].to_numpy())


def test_is_choice_of_wants_some_known_names_and_no_other() -> None:
    assert is_choice_of(["greedy"], {"greedy": {}, "expert": {}})
    assert is_choice_of(("lopa", "ldqn"), ("lopa", "ldqn", "dqn"))
    assert not is_choice_of([], ("lopa",))
    assert not is_choice_of(["lopa", "ppo"], ("lopa", "ldqn"))
