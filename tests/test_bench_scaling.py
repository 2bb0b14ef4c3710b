"""bench.studies.scaling on a tiny generated set of growing sides: the csv, the fit and the figure."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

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
    assert main([*argv, "--no-progress"]) == 0
    with open(out / "scaling.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == SCALING_COLUMNS
    assert len(rows) == 2 * 3 * 2
    assert {float(r["side"]) for r in rows} == {8.0, 12.0, 18.0}
    assert all(r["success"] == "True" and float(r["ratio"]) == pytest.approx(1.0) for r in rows)
    with open(out / "scaling_fit.csv", newline="") as handle:
        fits = {r["planner"]: r for r in csv.DictReader(handle)}
    assert set(fits) == {"dijkstra", "astar"}
    assert all(math.isfinite(float(f["exponent"])) and f["sides"] == "3" for f in fits.values())
    assert (out / "scaling.png").stat().st_size > 0 and (out / "meta.json").exists()
    assert "Growth exponent" in capsys.readouterr().out
    assert main([*argv, "--no-progress"]) == 0  # a rerun resumes the rows
    assert json.loads((runs / "meta.json").read_text())["rows_resumed"] == 12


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
    assert crossing_side(quad, lin) == pytest.approx(1000.0)  # 1e-6 s^2 = 1e-3 s at s = 1000
    assert crossing_side(lin, Growth("other", 1.0, 0.0, 4, 4)) is None
    one_side = table.assign(side=100.0)
    assert fit_growth(one_side, "quad") is None
