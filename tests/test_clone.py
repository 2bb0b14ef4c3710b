"""Behaviour cloning from the expert: the loss, a tiny run's files, val selection and resume."""

import dataclasses
import json

import numpy as np
import pytest
import torch
from conftest import TINY_CLONE as TINY
from conftest import read_csv

from lopa.evaluation.evaluate import evaluate_tensors
from lopa.evaluation.rollout import EvalResult, QueryEvaluator
from lopa.evaluation.scores import combined_score
from lopa.model.weights import load_weights, save_weights
from lopa.planner.agents import WEIGHTS_DIR, agent_spec
from lopa.planner.learned import LopaPlanner
from lopa.train.clone import CloneConfig, CloneError, CloneTrainer, clone_loss, main
from lopa.train.select import main as select_main
from planners.base import PlannerError, PlanOptions
from planners.registry import get_planner
from terrain.mapsets import load_map_set


def test_the_loss_ignores_impassable_moves():
    logits = torch.zeros(1, 8, requires_grad=True)
    passable = torch.tensor([[True, True, False, False, False, False, False, False]])
    targets = torch.tensor([[1.0, 0.0, 0, 0, 0, 0, 0, 0]])
    loss = clone_loss(logits, targets, passable)
    loss.backward()
    assert loss.item() == pytest.approx(np.log(2.0))  # a choice between the two passable moves
    assert (logits.grad[0, 2:] == 0).all() and logits.grad[0, 0] < 0 < logits.grad[0, 1]


def test_a_tiny_run_writes_its_files_keeps_the_best_weights_and_resumes(clone_sets, tmp_path):
    train, val = clone_sets
    out = tmp_path / "run"
    progress = CloneTrainer(TINY, train, val, out, seed=1, command="test").run()
    assert progress.step == TINY.max_steps
    for name in ("checkpoint.pt", "train.csv", "val.csv", "val_curve.png", "lopa.safetensors", "lopa.json"):
        assert (out / name).is_file(), name
    assert [int(r["step"]) for r in read_csv(out / "train.csv")] == [2, 4, 6, 8]
    assert any(r["dagger_success"] != "nan" for r in read_csv(out / "train.csv"))
    evals = read_csv(out / "val.csv")
    assert [int(r["step"]) for r in evals] == [4, 8]
    best = min(evals, key=lambda r: float(r["score"]))
    sidecar = json.loads((out / "lopa.json").read_text())
    assert sidecar["val_score"] == pytest.approx(float(best["score"]), rel=1e-5)
    assert sidecar["train_sets"] == train and sidecar["command"] == "test" and sidecar["levers"]
    assert sidecar["view_encoding"] == {"nogo": "wall", "terrain": "relative"}  # what the planner reads back
    assert set(sidecar["val"]) == set(val)
    assert sidecar["val"][val[0]]["success_rate"] == float(best[f"{val[0]}.success_rate"])
    planner = LopaPlanner(weights=str(out / "lopa.safetensors"))  # the weights load as LOPA's
    tensors, _ = load_weights(out / "lopa.safetensors")
    assert all(torch.equal(v, tensors[k]) for k, v in planner.network.state_dict().items())
    # the planner plans as the evaluation rolls out: same success, same path on the val query
    val_set = load_map_set(val[0])
    (query,) = val_set.queries
    result = planner.run(val_set.load(query.map), query.start, query.goal, PlanOptions())
    (row,) = evaluate_tensors(planner.spec, tensors, {"val": QueryEvaluator(val_set)})["val"].rows
    assert (result.path is not None) == row["success"]
    if result.path is not None:
        assert result.path[0] == tuple(query.start) and result.path[-1] == tuple(query.goal)
        assert len(result.path) - 1 == row["steps"]
    else:
        assert result.error == row["error"]

    chosen, table, queries = tmp_path / "chosen.safetensors", tmp_path / "selection.csv", tmp_path / "q.csv"
    assert sorted(p.name for p in (out / "evals").glob("*.safetensors")) == [
        "step_4.safetensors",
        "step_8.safetensors",
    ]
    candidates = [str(out / "checkpoint.pt"), str(out / "evals" / "step_4.safetensors")]
    assert (
        select_main(
            [
                *candidates,
                "--run",
                str(out),
                "--val",
                val[0],
                "--out",
                str(chosen),
                "--table",
                str(table),
                "--queries",
                str(queries),
                "--max-steps",
                "20",
            ]
        )
        == 0
    )
    assert [r["candidate"] for r in read_csv(table)] == candidates
    per_query = read_csv(queries)  # one row per candidate and val query, the same queries for each
    assert [(r["candidate"], r["query"]) for r in per_query] == [(c, "q0") for c in candidates]
    assert all((r["success"] == "True") == (r["ratio"] != "") for r in per_query)
    chosen_sidecar = json.loads(chosen.with_suffix(".json").read_text())
    assert chosen_sidecar["selected_from"]["chosen"] in candidates and set(chosen_sidecar["val"]) == set(val)
    assert chosen_sidecar["command"] == "test"  # the run's own sidecar travels with the chosen weights

    with pytest.raises(CloneError, match="learning_rate"):
        CloneTrainer(CloneConfig(**{**TINY.__dict__, "learning_rate": 0.1}), train, val, out).run(resume=True)
    longer = CloneConfig(**{**TINY.__dict__, "max_steps": 12})
    assert CloneTrainer(longer, train, val, out, seed=1).run(resume=True).step == 12
    assert [int(r["step"]) for r in read_csv(out / "val.csv")] == [4, 8, 12]
    assert torch.load(out / "checkpoint.pt", weights_only=True)["step"] == 12


def test_overrides_reach_the_sampler_and_bad_ones_are_one_line_errors(clone_sets, tmp_path, capsys):
    config = TINY.with_overrides(
        {"sampler.temperature": "0.1", "max_steps": "5", "keep_eval_weights": "false"}
    )
    assert config.sampler.temperature == 0.1 and config.max_steps == 5 and config.keep_eval_weights is False
    with pytest.raises(CloneError, match="keep_eval_weights"):
        TINY.with_overrides({"keep_eval_weights": "maybe"})
    with pytest.raises(CloneError, match="sampler.nosuch"):
        TINY.with_overrides({"sampler.nosuch": "1"})
    with pytest.raises(CloneError, match="max_steps.x"):  # a field that is not a section
        TINY.with_overrides({"max_steps.x": "1"})
    assert main(["--maps", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")]) == 2
    assert "nowhere" in capsys.readouterr().err


def test_the_learning_rate_warms_up_then_decays_to_its_floor():
    config = CloneConfig(learning_rate=1e-3, lr_final=1e-5, warmup_steps=10)
    assert config.learning_rate_at(0, 0.0) == pytest.approx(1e-4)
    assert config.learning_rate_at(10, 0.0) == pytest.approx(1e-3)
    assert config.learning_rate_at(500, 0.5) == pytest.approx((1e-3 + 1e-5) / 2)
    assert config.learning_rate_at(900, 1.0) == pytest.approx(1e-5)


@pytest.mark.parametrize("agent", ["ldqn", "dqn"])
def test_the_baselines_train_the_same_way_and_load_as_their_planners(clone_sets, tmp_path, agent):
    train, val = clone_sets
    out = tmp_path / agent
    trainer = CloneTrainer(dataclasses.replace(TINY, agent=agent), train, val, out, seed=1)
    trainer.run()
    sidecar = json.loads((out / f"{agent}.json").read_text())
    assert sidecar["planner"] == agent
    if agent == "dqn":
        assert sidecar["network_kwargs"]["map_size"] == 30  # the train maps' side
    chosen = tmp_path / f"chosen_{agent}.safetensors"
    assert select_main(["--agent", agent, "--run", str(out), "--val", val[0], "--out", str(chosen),
                        *map(str, sorted((out / "evals").glob("*.safetensors")))]) == 0  # fmt: skip
    assert json.loads(chosen.with_suffix(".json").read_text())["planner"] == agent
    planner = get_planner(agent, {"weights": str(chosen)})
    tensors, _ = load_weights(chosen)
    assert all(torch.equal(v, tensors[k]) for k, v in planner.network.state_dict().items())


def test_init_weights_start_the_network_from_a_file_that_fits(clone_sets, tiny_clone_run, tmp_path):
    train, val = clone_sets
    start = str(tiny_clone_run / "lopa.safetensors")
    wide = CloneTrainer(
        dataclasses.replace(TINY, agent="lopa-wide", init_weights=start), train, val, tmp_path / "w"
    )
    tensors, _ = load_weights(start)
    for name, value in wide.network.state_dict().items():
        assert torch.equal(value, tensors[name]), name
    with pytest.raises(PlannerError, match="lopa.safetensors: weights do not fit"):
        CloneTrainer(dataclasses.replace(TINY, agent="ldqn", init_weights=start), train, val, tmp_path / "x")
    with pytest.raises(CloneError, match="'nosuch' is not a learned agent"):
        CloneTrainer(dataclasses.replace(TINY, agent="nosuch"), train, val, tmp_path / "y")
    with pytest.raises(CloneError, match="nothere.safetensors: init_weights file not found"):
        CloneTrainer(
            dataclasses.replace(TINY, init_weights=str(tmp_path / "nothere.safetensors")),
            train,
            val,
            tmp_path,
        )


def test_select_refuses_candidates_and_runs_of_another_agent(clone_sets, tiny_clone_run, tmp_path, capsys):
    _, val = clone_sets
    run = tiny_clone_run
    tensors, sidecar = load_weights(run / "lopa.safetensors")
    wide = save_weights(tmp_path / "wide.safetensors", tensors, {**sidecar, "planner": "lopa-wide"})
    base = ["--run", str(run), "--val", val[0], "--out", str(tmp_path / "chosen.safetensors")]
    assert select_main([*base, "--agent", "lopa", str(run / "lopa.safetensors"), str(wide)]) == 2
    assert "wide.safetensors: a candidate for agent 'lopa-wide', not 'lopa'" in capsys.readouterr().err
    assert select_main([*base, "--agent", "lopa-wide", str(wide)]) == 2  # the run's sidecar is lopa's
    assert not (tmp_path / "chosen.safetensors").exists()


def test_init_weights_of_other_views_are_refused(clone_sets, tiny_clone_run, tmp_path):
    train, val = clone_sets
    tensors, sidecar = load_weights(tiny_clone_run / "lopa.safetensors")
    legacy = {k: v for k, v in sidecar.items() if k != "view_encoding"}  # no-go at 0, as shipped
    start = save_weights(tmp_path / "level.safetensors", tensors, legacy)
    with pytest.raises(CloneError, match=r"level.safetensors: init_weights trained on views .*'level'"):
        CloneTrainer(dataclasses.replace(TINY, agent="lopa-wide", init_weights=str(start)), train, val,
                     tmp_path / "w")  # fmt: skip


def test_select_refuses_candidates_trained_on_other_views(clone_sets, tiny_clone_run, tmp_path, capsys):
    _, val = clone_sets
    run = tiny_clone_run
    tensors, sidecar = load_weights(run / "lopa.safetensors")
    tanh = {**sidecar, "view_encoding": {**sidecar["view_encoding"], "terrain": "tanh"}}
    other = save_weights(tmp_path / "tanh.safetensors", tensors, tanh)
    base = ["--run", str(run), "--val", val[0], "--out", str(tmp_path / "chosen.safetensors")]
    assert select_main([*base, "--agent", "lopa", str(run / "lopa.safetensors"), str(other)]) == 2
    assert "tanh.safetensors: a candidate trained on views" in capsys.readouterr().err
    assert not (tmp_path / "chosen.safetensors").exists()


def test_a_checkpoint_from_before_the_agent_fields_resumes(clone_sets, tmp_path):
    train, val = clone_sets
    out = tmp_path / "run"
    CloneTrainer(dataclasses.replace(TINY, max_steps=4), train, val, out, seed=1).run()
    state = torch.load(out / "checkpoint.pt", weights_only=True)
    config = dict(state["config"])
    for name in (
        "agent",
        "init_weights",
        "loss",
        "q_scale",
        "margin_cap",
        "td_weight",
        "gamma",
        "target_sync_steps",
    ):
        del config[name]  # as a checkpoint written before these fields existed,
    # in the format of then: config and best val results as JSON strings
    state["config"] = json.dumps(config, sort_keys=True)
    state["best_val"] = json.dumps(state["best_val"])
    torch.save(state, out / "checkpoint.pt")
    assert CloneTrainer(TINY, train, val, out, seed=1).run(resume=True).step == TINY.max_steps


def test_select_ships_the_candidate_with_the_lowest_score_under_the_runs_own_config(clone_sets, tmp_path):
    _, val = clone_sets
    trained, shipped_sidecar = load_weights(WEIGHTS_DIR / "ldqn.safetensors")  # solves the val query
    spec = agent_spec("ldqn", **shipped_sidecar["network_kwargs"])
    torch.manual_seed(0)
    untrained = save_weights(tmp_path / "untrained.safetensors", spec.build_network().state_dict(),
                             {"planner": "ldqn"})  # fmt: skip
    good = save_weights(tmp_path / "trained.safetensors", trained, {"planner": "ldqn"})
    chosen = {}
    calls = ((3.0, 0.1, [good, untrained]), (5.0, 0.5, [untrained, good]))
    for fail_ratio, worst_weight, candidates in calls:
        run = tmp_path / f"run_{fail_ratio}"
        config = {**shipped_sidecar["config"], "fail_ratio": fail_ratio, "worst_weight": worst_weight}
        save_weights(run / "ldqn.safetensors", trained, {**shipped_sidecar, "config": config})
        out, table, queries = (tmp_path / f"{name}_{fail_ratio}" for name in ("out.safetensors", "t", "q"))
        assert select_main([*map(str, candidates), "--agent", "ldqn", "--run", str(run), "--val", val[0],
                            "--out", str(out), "--table", str(table), "--queries", str(queries),
                            "--max-steps", "40"]) == 0  # fmt: skip
        scores = {r["candidate"]: float(r["score"]) for r in read_csv(table)}
        for candidate, score in scores.items():  # the score of the run's fail_ratio and worst_weight
            rows = [
                {"success": r["success"] == "True", **({"ratio": float(r["ratio"])} if r["ratio"] else {})}
                for r in read_csv(queries)
                if r["candidate"] == candidate
            ]
            result = EvalResult(len(rows), 0.0, np.inf, rows)
            assert score == pytest.approx(combined_score({val[0]: result}, fail_ratio, worst_weight))
        assert len(set(scores.values())) == 2  # the trained weights solve the val query, the untrained not
        best = min(scores, key=scores.get)
        sidecar = json.loads(out.with_suffix(".json").read_text())
        assert sidecar["selected_from"]["chosen"] == best and sidecar["val_score"] == scores[best]
        assert sidecar["config"] == config  # the run's sidecar travels with the chosen weights
        tensors, _ = load_weights(out)
        assert all(torch.equal(tensors[k], v) for k, v in load_weights(best)[0].items())
        chosen[fail_ratio] = best
    assert chosen == {3.0: str(good), 5.0: str(good)}  # first in one call, last in the other
