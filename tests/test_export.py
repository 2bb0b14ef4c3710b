"""``python -m bench.export``: OMPL's benchmark database (read back by Planner Arena's own loader)
and MovingAI ``.map`` / ``.scen`` files whose last column is the run's exact optimum."""

from __future__ import annotations

import csv
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bench.export.__main__ import main as export_main
from bench.harness.records import INT_COLUMNS, RUN_COLUMNS, RunRow, RunStore
from bench.run import main as run_main
from terrain.maps import TerrainMap
from terrain.mapsets import Query, write_map_set


def tiny_set(root: Path, name: str, seed: int) -> Path:
    """Two 12x12 maps, two queries each; the first map walls off its last column (no-go)."""
    rng = np.random.default_rng(seed)
    nogo = np.zeros((12, 12), dtype=bool)
    nogo[:, 11] = True
    maps = [
        TerrainMap(rng.uniform(0, 20, (12, 12)), 100.0, name=f"{name}_0", nogo=nogo),
        TerrainMap(rng.uniform(0, 20, (12, 12)), 100.0, name=f"{name}_1"),
    ]
    queries = [Query(m.name, f"q{k}", (0, k), (10, 10 - k)) for m in maps for k in range(2)]
    return write_map_set(root / name, maps, queries)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("export")
    sets = ",".join(str(tiny_set(root, name, seed)) for name, seed in (("flat", 1), ("hill", 2)))
    out = root / "run"
    argv = ["--maps", sets, "--planners", "astar,straight", "--param", "astar.weight=2", "--out", str(out)]
    assert run_main([*argv, "--no-figures", "--no-progress"]) == 0
    return out


def runs_of(folder: Path) -> list[dict[str, str]]:
    with open(folder / "runs.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_ompl_database_loads_in_planner_arena(run_dir, tmp_path):
    database = pytest.importorskip("plannerarena.database")
    assert export_main(["ompl-db", str(run_dir), str(tmp_path / "out.db")]) == 0
    data = database.load_database(tmp_path / "out.db")
    assert sorted(data["problem_names"]) == ["flat", "hill"]  # one experiment per map set
    assert sorted(data["planner_configs"]["planner"].cast(str).to_list()) == ["A* (w=2)", "straight"]
    assert {"time", "solved", "status", "cost", "ratio", "expanded"} <= set(data["attributes"])
    rows = runs_of(run_dir / "flat") + runs_of(run_dir / "hill")
    assert data["runs"].height == len(rows) == 16
    solved = sorted(data["runs"]["solved"].to_list())
    assert solved == sorted(int(r["success"] == "True") for r in rows)
    with sqlite3.connect(tmp_path / "out.db") as db:
        times = sorted(t for (t,) in db.execute("SELECT time FROM runs"))
    assert times == pytest.approx(sorted(float(r["time_s"]) for r in rows))


def stored_rows(folder: Path, frame: pd.DataFrame) -> int:
    """Write ``frame``'s rows (``runs.csv``'s columns) into ``folder`` through the run store, as a run
    would (each with an inputs record and checksum, a path for a solved row); returns how many."""
    store = RunStore(folder)
    for record in frame.to_dict("records"):
        cells = {c: None if pd.isna(record.get(c)) else record[c] for c in RUN_COLUMNS}  # older: lack some
        for column in ("repeat", *INT_COLUMNS):
            cells[column] = None if cells[column] is None else int(cells[column])
        cells["success"] = bool(cells["success"])
        cells["error"] = cells["error"] or ""
        path = [[0, 0]] if cells["success"] else None
        store.append(RunRow(**cells, path=path, inputs={"made_by": "test_export"}))
    return len(store)


def test_ompl_db_refuses_a_folder_that_is_not_a_run(tmp_path, capsys):
    assert export_main(["ompl-db", str(tmp_path), str(tmp_path / "x.db")]) == 2
    assert "no runs.csv" in capsys.readouterr().err


def test_a_failed_export_leaves_neither_a_database_nor_a_partial_file(run_dir, tmp_path, monkeypatch):
    from bench.export import ompl_db

    def broken(*args: object) -> None:
        raise RuntimeError("disk full")

    monkeypatch.setattr(ompl_db, "_fill", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        ompl_db.export_ompl_db(run_dir, tmp_path / "out.db")
    assert list(tmp_path.iterdir()) == []


def test_scen_files_carry_the_exact_optimum_and_the_no_go_cells(run_dir, tmp_path):
    folder = run_dir.parent / "flat"
    assert export_main(["scen", str(folder), "--out", str(tmp_path)]) == 0
    grid = (tmp_path / "flat_0.map").read_text().splitlines()
    assert grid[:4] == ["type octile", "height 12", "width 12", "map"]
    assert all(line == "." * 11 + "@" for line in grid[4:]) and len(grid) == 16
    measured = {(r["map"], r["query"]): float(r["optimum"]) for r in runs_of(run_dir / "flat")}
    scen = (tmp_path / "flat_0.map.scen").read_text().splitlines()
    assert scen[0] == "version 1" and len(scen) == 3
    for line in scen[1:]:
        bucket, map_file, width, height, sx, sy, gx, gy, length = line.split("\t")
        assert (bucket, map_file, width, height, sy) == ("0", "flat_0.map", "12", "12", "0")
        query = f"q{sx}"  # tiny_set's query qk runs from (row 0, col k) to (row 10, col 10 - k)
        assert float(length) == pytest.approx(measured[("flat_0", query)], rel=1e-12)
        assert (int(gx), int(gy)) == (10 - int(sx), 10)


def test_ompl_db_of_a_fresh_process_names_lopa_s_planners_and_an_unregistered_plug_in(tmp_path):
    """The command alone (no bench.run in the process) knows lopa's learned planners, and a plug-in
    planner that is not importable here is labelled with its parameters instead of failing."""
    import json
    import subprocess
    import sys

    source = Path(__file__).resolve().parents[1] / "results" / "families" / "test"
    runs = pd.read_csv(source / "runs.csv").groupby("planner", sort=False).head(2)
    meta = json.loads((source / "meta.json").read_text())
    plugin = runs[runs["planner"] == "astar"].assign(planner="my_plugin_planner")
    meta["planners"]["my_plugin_planner"] = {"params": {"k": 3}, "model_files": {}, "rows": len(plugin)}
    meta["options"]["plugins"] = ["no_such_plugin_module"]
    folder = tmp_path / "run"
    stored = stored_rows(folder, pd.concat([runs, plugin]))
    (folder / "meta.json").write_text(json.dumps({**meta, "complete": True, "rows_total": stored}))
    command = [sys.executable, "-m", "bench.export", "ompl-db", str(folder), str(tmp_path / "out.db")]
    done = subprocess.run(command, capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == 0, done.stderr
    with sqlite3.connect(tmp_path / "out.db") as db:
        names = [name for (name,) in db.execute("SELECT name FROM plannerConfigs ORDER BY id")]
    assert names == [
        "LOPA", "LOPA-wide", "A*", "H3DM", "RRT", "LDQN", "DQN", "LOPA-DRL", "LDQN-DRL", "learned-astar",
        "straight",
        "my_plugin_planner (k=3)",
    ]  # fmt: skip
