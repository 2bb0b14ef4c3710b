"""bench.studies.before_after: two weights of one planner paired on the same queries."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from bench.studies.before_after import BeforeAfterError, family_rows, main, paired_values
from lopa.planner.agents import WEIGHTS_DIR


def _rows(solved: list[bool], ratios: list[float], family: str = "f") -> pd.DataFrame:
    return pd.DataFrame(
        {
            "planner": "lopa", "family": family, "map": "m", "query": [f"q{i}" for i in range(len(solved))],
            "repeat": 0, "optimum": 1.0, "success": solved, "ratio": ratios,
        }
    )  # fmt: skip


def test_after_minus_before_counts_failures_at_the_penalty_and_pairs_by_query() -> None:
    before = _rows([True, True, False, True], [1.2, 1.1, float("nan"), 1.0])
    after = _rows([True, True, True, True], [1.1, 1.1, 1.4, 1.0])
    table = family_rows(paired_values(before, after)).set_index("family")
    row = table.loc["f"]
    assert row["success_before"] == 0.75 and row["success_after"] == 1.0
    # penalised: before (1.2 + 1.1 + 3 + 1.0) / 4, after (1.1 + 1.1 + 1.4 + 1.0) / 4
    assert row["difference"] == pytest.approx((4.6 - 6.3) / 4)
    assert row["both_solved"] == 3 and row["ratio_difference"] == pytest.approx(-0.1 / 3)
    assert row["mcnemar_p"] == 1.0  # one discordant query cannot tell
    assert list(table.index) == ["f", "all"]


def test_runs_of_different_queries_are_refused() -> None:
    before = _rows([True, True], [1.0, 1.0])
    with pytest.raises(BeforeAfterError, match="1 queries are in one run only .first: f m q1"):
        paired_values(before, before.iloc[:1])


def test_the_study_runs_both_weights_and_names_their_encodings(tmp_path: Path) -> None:
    walls = tmp_path / "walls"
    walls.mkdir()
    shutil.copy(WEIGHTS_DIR / "lopa.safetensors", walls / "lopa.safetensors")
    sidecar = json.loads((WEIGHTS_DIR / "lopa.json").read_text())
    walled = {**sidecar, "view_encoding": {"nogo": "wall", "terrain": "relative"}}
    (walls / "lopa.json").write_text(json.dumps(walled))
    out = tmp_path / "out"
    argv = ["--planner", "lopa", "--before", str(WEIGHTS_DIR / "lopa.safetensors"), "--maps", "test",
            "--queries", "case1,case2", "--out", str(out)]  # fmt: skip
    assert main([*argv, "--after", str(walls / "lopa.safetensors")]) == 0
    table = pd.read_csv(out / "before_after.csv")
    assert list(table["family"]) == ["test", "all"] and (table["queries"] == 2).all()
    # the paper test maps have no no-go cells, so walls change nothing there: equal, to the last bit
    assert (table["difference"] == 0).all() and table["verdict"].str.startswith("equal").all()
    text = (out / "before_after.md").read_text()
    assert "Before: nogo=level, terrain=relative; after: nogo=wall, terrain=relative" in text
    assert main([*argv, "--after", str(tmp_path / "none.safetensors")]) == 2
