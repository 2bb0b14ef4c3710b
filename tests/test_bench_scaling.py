"""bench.studies.scaling on a tiny generated set of growing sides: the csv, the fit and the figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import read_csv

from bench.studies.scaling import SCALING_COLUMNS, Growth, crossing_side, fit_growth, main
from terrain.maps import TerrainMap
from terrain.mapsets import Query, write_map_set


def growing_set(root: Path) -> Path:
    rng = np.random.default_rng(5)
    maps, queries = [], []
    for side in (8, 12, 18):
        terrain = TerrainMap(rng.uniform(0.0, 10.0, size=(side, side)), 100.0, name=f"s{side}")
        maps.append(terrain)
        queries += [
            Query(terrain.name, "q0", (0, 0), (side - 1, side - 1)),
            Query(terrain.name, "q1", (side - 1, 0), (0, side - 2)),
        ]
    return write_map_set(root / "growing", maps, queries)


def test_scaling_writes_rows_with_sides_a_fit_and_a_figure(tmp_path, capsys):
    maps = growing_set(tmp_path)
    out, runs = tmp_path / "scaling", tmp_path / "runs"
    argv = ["--maps", str(maps), "--planners", "dijkstra,astar", "--out", str(out), "--runs", str(runs)]
    assert main([*argv, "--repeat", "2", "--no-progress"]) == 0
    rows = read_csv(out / "scaling.csv")
    assert tuple(rows[0]) == SCALING_COLUMNS
    assert len(rows) == 2 * 3 * 2  # one line per planner and query: the repeats' median
    assert {float(r["side"]) for r in rows} == {8.0, 12.0, 18.0}
    assert all(r["success"] == "True" and float(r["ratio"]) == pytest.approx(1.0) for r in rows)
    assert all(0 <= float(r["setup_s"]) < 1e-3 for r in rows)  # lazy: no per-map set-up to speak of
    fits = {(r["planner"], r["clock"]): r for r in read_csv(out / "scaling_fit.csv")}
    # under the paper model neither prices the map ahead: no set-up is fitted, only query and total
    assert set(fits) == {(p, c) for p in ("dijkstra", "astar") for c in ("query", "total")}
    for fit in fits.values():
        low, k, high = (float(fit[c]) for c in ("exponent_ci_low", "exponent", "exponent_ci_high"))
        assert low <= k <= high and fit["sides"] == "3"
    assert (out / "scaling.png").stat().st_size > 0 and (out / "meta.json").exists()
    assert "Growth exponent" in capsys.readouterr().out
    assert main([*argv, "--repeat", "2", "--no-progress"]) == 0  # a rerun resumes the rows
    assert json.loads((runs / "meta.json").read_text())["rows_resumed"] == 24


def test_scaling_generates_its_maps_on_first_use_and_reuses_them(tmp_path):
    out, runs, where = tmp_path / "scaling", tmp_path / "runs", tmp_path / "maps"
    argv = ["--sides", "16,24", "--queries", "2", "--map-dir", str(where), "--planners", "astar"]
    argv += ["--out", str(out), "--runs", str(runs), "--no-progress"]
    assert main([*argv, "--repeat", "1"]) == 0
    made = (where / "large_24" / "large_24.npz").stat().st_mtime_ns
    rows = read_csv(out / "scaling.csv")
    assert sorted((r["map"], r["query"]) for r in rows) == [
        (f"large_{side}", f"q{i}") for side in (16, 24) for i in range(2)
    ]
    assert all(float(r["peak_rss_mb"]) > 10 for r in rows)  # one pass per side: its worker's peak
    memory = read_csv(out / "scaling_memory.csv")
    assert [r["planner"] for r in memory] == ["astar"] and set(memory[0]) == {"planner", "side_16", "side_24"}
    meta = json.loads((out / "meta.json").read_text())
    assert [(p["maps"].rsplit("/", 1)[1], p["planner"]) for p in meta["scaling_passes"]] == [
        ("large_16", "astar"),
        ("large_24", "astar"),
    ]
    assert meta["options"]["planners"] == ["astar"] and meta["scaling_baseline_rss_mb"] > 10
    assert meta["scaling_skipped"] == {}  # no limited planner among them
    assert main([*argv, "--repeat", "1"]) == 0
    assert (where / "large_24" / "large_24.npz").stat().st_mtime_ns == made  # not made again


def test_the_study_skips_a_planner_above_its_side_limit_and_repeats_less_on_large_sides(tmp_path):
    from bench.studies.scaling import FEW_REPEATS_ABOVE, study_passes

    sets = {250: tmp_path / "large_250", 8000: tmp_path / "large_8000"}
    limits = {"rrt": (4000, "too dear")}
    passes = study_passes(sets, ["astar", "rrt"], limits, 3, 1, tmp_path / "runs")
    assert [(p.maps.name, p.planner, p.repeat) for p in passes] == [
        ("large_250", "astar", 3),
        ("large_250", "rrt", 3),
        ("large_8000", "astar", 1),  # above FEW_REPEATS_ABOVE
    ]
    assert 250 <= FEW_REPEATS_ABOVE < 8000
    assert {p.runs for p in passes} == {tmp_path / "runs" / "large_250", tmp_path / "runs" / "large_8000"}


def test_the_memory_table_marks_sides_a_planner_was_not_run_on_and_says_why():
    from bench.studies.scaling import memory_table

    table = pd.DataFrame(
        {
            "planner": ["astar", "astar", "rrt"],
            "side": [250.0, 8000.0, 250.0],
            "peak_rss_mb": [300.0, 1800.0, 900.0],
        }
    )
    shown = memory_table(table, ["astar", "rrt"], {"rrt": (4000, "its set-up prices the map")})
    assert shown.columns == ("Method", "250", "8000")
    assert shown.cells == [["A*", "300", "1800"], ["RRT", "900", "-"]]
    assert "not run above 4000 cells a side: its set-up prices the map" in shown.note


def test_bad_sides_are_refused_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["--sides", "250,big", "--out", str(tmp_path)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "--sides" in err and err.count("\n") == 1


def test_the_fit_recovers_a_known_exponent_and_crossing():
    sides = np.array([100.0, 200.0, 400.0, 800.0])
    table = pd.DataFrame(
        {
            "planner": ["quad"] * 4 + ["lin"] * 4,
            "side": np.concatenate([sides, sides]),
            "success": [True] * 8,
            "time_s": np.concatenate([1e-6 * sides**2, 1e-3 * sides]),
        }
    )
    quad, lin = fit_growth(table, "quad"), fit_growth(table, "lin")
    assert quad.exponent == pytest.approx(2.0) and lin.exponent == pytest.approx(1.0)
    assert quad.low == pytest.approx(2.0) and quad.high == pytest.approx(2.0)  # exact data: no spread
    assert crossing_side(quad, lin) == pytest.approx(1000.0)  # 1e-6 s^2 = 1e-3 s at s = 1000
    assert crossing_side(lin, Growth("other", 1.0, 0.0, 4, 4)) is None
    one_side = table.assign(side=100.0)
    assert fit_growth(one_side, "quad") is None


def test_a_planner_over_its_side_limit_is_not_run_there_and_the_outputs_say_why(tmp_path, monkeypatch):
    import bench.studies.scaling as scaling

    monkeypatch.setattr(scaling, "SIDE_LIMITS", {"dijkstra": (16, "too dear for the test")})
    out, runs, where = tmp_path / "scaling", tmp_path / "runs", tmp_path / "maps"
    argv = ["--sides", "16,24", "--queries", "1", "--map-dir", str(where), "--planners", "astar,dijkstra"]
    assert main([*argv, "--repeat", "1", "--out", str(out), "--runs", str(runs), "--no-progress"]) == 0
    rows = read_csv(out / "scaling.csv")
    assert sorted((r["planner"], r["map"]) for r in rows) == [
        ("astar", "large_16"),
        ("astar", "large_24"),
        ("dijkstra", "large_16"),
    ]
    meta = json.loads((out / "meta.json").read_text())
    assert meta["scaling_skipped"] == {"dijkstra": {"above_side": 16, "why": "too dear for the test"}}
    memory = (out / "scaling_memory.md").read_text()
    assert "Dijkstra is not run above 16 cells a side: too dear for the test" in memory
    dijkstra_line = next(line for line in memory.splitlines() if line.startswith("| Dijkstra |"))
    assert dijkstra_line.endswith("| - |")  # not run on the 24-cell side


def test_a_study_in_which_no_planner_runs_is_one_line(tmp_path, monkeypatch, capsys):
    import bench.studies.scaling as scaling

    monkeypatch.setattr(scaling, "SIDE_LIMITS", {"dijkstra": (8, "too dear for the test")})
    argv = ["--sides", "16", "--queries", "1", "--map-dir", str(tmp_path / "maps"), "--planners", "dijkstra"]
    with pytest.raises(SystemExit) as info:
        main([*argv, "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs"), "--no-progress"])
    err = capsys.readouterr().err
    assert info.value.code == 2 and "no planner of 'dijkstra' runs" in err and err.count("\n") == 1


def test_a_sides_map_does_not_depend_on_the_other_sides_asked():
    from bench.studies.scaling import SIDES, side_index

    assert [side_index(side) for side in SIDES] == list(range(len(SIDES)))  # the default study's maps
    assert side_index(300) == 300 and side_index(SIDES[-1]) == len(SIDES) - 1
