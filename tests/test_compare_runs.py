"""Comparing training runs on their val logs: the best evaluation of each, the figure, bad runs."""

import pandas as pd
import pytest

from bench.report.tables import render_markdown
from bench.studies.compare_runs import CompareError, compare, main, paired_table, paired_val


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


def test_candidates_are_paired_with_the_baseline_on_the_same_val_queries(tmp_path):
    def rows(candidate, outcomes):
        return [
            {"candidate": candidate, "val_set": s, "map": "m", "query": q, "success": ok, "ratio": r}
            for (s, q), (ok, r) in outcomes.items()
        ]

    base = {("val", "a"): (True, 1.1), ("val", "b"): (True, 1.2), ("canyon-val", "c"): (False, None)}
    better = {("val", "a"): (True, 1.0), ("val", "b"): (True, 1.0), ("canyon-val", "c"): (True, 5.0)}
    queries = pd.DataFrame(rows("shipped", base) + rows("new", better))
    paired = paired_val(queries, "shipped", fail_ratio=3.0).set_index("val_set")
    assert paired.loc["val", "mean_difference"] == pytest.approx(-0.15)
    assert paired.loc["canyon-val", "mean_difference"] == pytest.approx(
        0.0
    )  # 5.0 is capped at the failure's 3
    assert paired.loc["all", "queries"] == 3 and paired.loc["all", "mean_difference"] == pytest.approx(-0.1)
    assert paired.loc["val", "ci_low"] <= -0.15 <= paired.loc["val", "ci_high"]
    assert "| new | -0.1500 [" in render_markdown(paired_table(paired.reset_index(), "shipped"))
    with pytest.raises(CompareError, match="'nosuch' is not a candidate"):
        paired_val(queries, "nosuch")
    with pytest.raises(CompareError, match="'new' was not evaluated on the baseline's val queries"):
        paired_val(queries.iloc[:-1], "shipped")


def test_the_command_writes_the_paired_tables_beside_the_curves(tmp_path):
    run = write_val(tmp_path / "a", [0.3])
    rows = [
        {"candidate": c, "val_set": "val", "map": "m", "query": q, "success": True, "ratio": r}
        for c, q, r in [("old", "a", 1.2), ("old", "b", 1.1), ("new", "a", 1.1), ("new", "b", 1.1)]
    ]
    queries = tmp_path / "queries.csv"
    pd.DataFrame(rows).to_csv(queries, index=False)
    out = tmp_path / "out"
    assert main(["--run", f"a={run}", "--out", str(out), "--queries", str(queries), "--baseline", "old"]) == 0
    paired = pd.read_csv(out / "val_paired.csv")
    assert paired[["candidate", "val_set"]].values.tolist() == [["new", "val"], ["new", "all"]]
    assert paired["mean_difference"].tolist() == pytest.approx([-0.05, -0.05])
    assert "| new | -0.0500 [" in (out / "val_paired.md").read_text()
    extra = pd.DataFrame([*rows, {**rows[-1], "query": "c"}])
    with pytest.raises(CompareError, match="'new' was not evaluated on the baseline's val queries"):
        paired_val(extra, "old")
