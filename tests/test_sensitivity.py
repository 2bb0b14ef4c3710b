"""The cost-model sensitivity study: ranks, their stability, and a whole run on a tiny set."""

from __future__ import annotations

import numpy as np
import pandas as pd
from conftest import one_query_set

from bench.studies.sensitivity import main, stability, study_models, with_ranks
from terrain.cost_models import model_label
from terrain.mapsets import Query


def lines(model: str, success: list[float], ratio: list[float]) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "family": "f",
            "model": model,
            "planner": ["a", "b", "c"],
            "success_rate": success,
            "mean_ratio": ratio,
        }
    )


def test_ranks_put_success_first_then_the_mean_ratio_and_ties_share_a_rank():
    ranked = with_ranks(lines("paper", [1.0, 0.5, 1.0], [1.2, 1.0, 1.2]))
    assert ranked["rank"].tolist() == [1, 3, 1]
    ranked = with_ranks(lines("paper", [1.0, 0.0, 1.0], [1.3, np.nan, 1.1]))
    assert ranked["rank"].tolist() == [2, 3, 1]


def test_stability_compares_each_model_with_the_paper_ranking():
    table = with_ranks(
        pd.concat(
            [
                lines("paper", [1, 1, 1], [1.0, 1.1, 1.2]),
                lines("x", [1, 1, 1], [1.0, 1.1, 1.2]),
                lines("y", [1, 1, 1], [1.2, 1.1, 1.0]),
            ],
            ignore_index=True,
        )  # fmt: skip
    )
    frame = stability(table).set_index("model")
    assert frame.loc["x", "kendall_tau"] == 1.0 and frame.loc["x", "same_order"]
    assert frame.loc["y", "kendall_tau"] == -1.0 and not frame.loc["y", "same_order"]
    assert frame.loc["y", "best"] == "c" and frame.loc["y", "worst_ratio"] == 1.2


def test_the_study_sweeps_each_paper_parameter_once_each_way():
    labels = [model_label(m) for m in study_models()]
    assert labels[:4] == ["paper", "distance", "energy", "passage-energy"]
    assert "paper mu=0.3" in labels and "paper max_slope_deg=20" in labels and len(set(labels)) == len(labels)


def test_a_run_on_a_tiny_set_writes_its_tables_and_figure(tmp_path):
    sets = one_query_set(tmp_path / "tiny", 5, 30.0, 12, Query("m", "q0", (1, 1), (10, 9)))
    out = tmp_path / "out"
    argv = ["--families", str(sets), "--planners", "astar,straight", "--queries", "q0"]
    argv += ["--models", "paper,energy,paper max_slope_deg=20"]
    assert main([*argv, "--out", str(out), "--runs", str(tmp_path / "runs"), "--no-progress"]) == 0
    table = pd.read_csv(out / "sensitivity.csv")
    assert len(table) == 2 * 3 and set(table["model"]) == {"paper", "energy", "paper max_slope_deg=20"}
    assert (table[table["planner"] == "astar"]["rank"] == 1).all()  # exact under every model
    assert np.allclose(table[table["planner"] == "astar"]["mean_ratio"], 1.0, rtol=1e-9)
    assert {"stability.md", "rank_stability.png", "meta.json"} <= {p.name for p in out.iterdir()}


def test_models_are_chosen_by_label_and_an_unknown_label_is_one_line(capsys):
    from bench.studies.sensitivity import chosen_models

    assert [model_label(m) for m in chosen_models("distance, paper mu=0.3")] == ["distance", "paper mu=0.3"]
    assert main(["--models", "paper mu=9"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --models 'paper mu=9': not a model of the study") and err.count("\n") == 1
