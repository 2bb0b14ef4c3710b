"""Comparing training runs on their val logs: the best evaluation of each, the figure, bad runs."""

import pandas as pd
import pytest

from lopa.compare import CompareError, compare, main


def write_val(folder, scores, sets=("val", "canyon-val")):
    folder.mkdir(parents=True)
    rows = []
    for k, score in enumerate(scores):
        row = {
            "step": 1000 * (k + 1),
            "train_s": 300.0 * (k + 1),
            "samples": 0,
            "score": score,
            "best": False,
        }
        for s in sets:
            row |= {
                f"{s}.success_rate": 1.0 - score / 10,
                f"{s}.mean_ratio": 1.0 + score,
                f"{s}.worst_ratio": 2.0,
            }
        rows.append(row)
    pd.DataFrame(rows).to_csv(folder / "val.csv", index=False)
    return folder


def test_each_run_is_represented_by_its_lowest_scoring_evaluation(tmp_path):
    runs = {"a": write_val(tmp_path / "a", [0.5, 0.2, 0.3]), "b": write_val(tmp_path / "b", [0.4])}
    best = compare(runs, tmp_path / "out")
    assert best[["run", "step", "minutes", "evaluations"]].values.tolist() == [
        ["a", 2000, 10.0, 3],
        ["b", 1000, 5.0, 1],
    ]
    assert best["canyon-val.mean_ratio"].tolist() == pytest.approx([1.2, 1.4])
    table = (tmp_path / "out" / "val_compare.md").read_text()
    assert "| a | 2000 | 10.0 | 0.200 | 0.98 / 1.2000 / 2.00 | 0.98 / 1.2000 / 2.00 |" in table
    assert (tmp_path / "out" / "val_compare.png").stat().st_size > 0
    assert pd.read_csv(tmp_path / "out" / "val_compare.csv")["run"].tolist() == ["a", "b"]


def test_runs_on_other_val_sets_or_without_a_log_are_one_line_errors(tmp_path, capsys):
    a = write_val(tmp_path / "a", [0.5])
    b = write_val(tmp_path / "b", [0.5], sets=("val",))
    with pytest.raises(CompareError, match="b/val.csv: validated on val, not on val, canyon-val"):
        compare({"a": a, "b": b}, tmp_path / "out")
    assert main(["--run", f"a={a}", "--run", f"c={tmp_path / 'c'}", "--out", str(tmp_path / "out")]) == 2
    assert "c/val.csv: no val.csv (run 'c' has not been evaluated)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--run", "no-equals-sign", "--out", str(tmp_path / "out")])
