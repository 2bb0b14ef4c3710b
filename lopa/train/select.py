"""Pick the weights to ship: every candidate rolled out as the planner rolls out, scored on the val sets.

``python -m lopa.train.select --run runs/lopa_clone --val val,rugged-val,canyon-val
--out lopa/weights/lopa.safetensors CANDIDATE ...`` (``--agent`` names any other learned
agent; ``lopa`` by default)

A candidate is a training checkpoint (``checkpoint.pt``, its ``network`` entry) or a weights file
(``.safetensors``). Each is evaluated on all queries of every val set with the agent's planner
rollout (:func:`lopa.evaluation.rollout.greedy_rollouts`, loop protection that steps back out of dead ends)
and scored with :func:`lopa.evaluation.scores.combined_score`; the best is written to ``--out`` with a sidecar
made of the run's own sidecar (``RUN/<agent>.json``: config, command, levers) plus the selection:
candidate, per-set val results and score. ``--table`` writes one row per candidate and val set,
``--queries`` one row per candidate and val query (success, Cost/optimum, steps), for paired
comparisons of candidates on the same queries.
The test sets are never read.
"""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import Any

import torch

from lopa.evaluation.evaluate import evaluate_tensors
from lopa.evaluation.rollout import QueryEvaluator
from lopa.evaluation.scores import combined_score
from lopa.model.attention import ViewEncoding
from lopa.model.weights import load_weights, save_weights
from lopa.planner.agents import LEARNED_NAMES, agent_spec
from lopa.train.common import checkpoint_config
from lopa.train.runlog import LOG_LINE_END, load_checkpoint
from terrain.mapsets import load_map_set
from terrain.plumbing.command import OneLineParser, exit_status, parse_command
from terrain.plumbing.errors import LopaBenchError
from terrain.plumbing.files import atomic_write_text, csv_text
from terrain.plumbing.text import split_commas

QUERY_FIELDS = ("map", "query", "success", "ratio", "steps", "error")
"""The columns of ``--queries`` after the candidate and the val set (ratio and steps empty on a failure)."""


class SelectError(LopaBenchError):
    """A candidate that was trained for another agent, or on other views, than the run selected."""


def candidate_state(
    path: Path, agent: str, encoding: ViewEncoding | None = None
) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """The network tensors of a ``lopa.train.clone`` checkpoint or a weights file, and what is known of
    its training; :class:`SelectError` when it was trained for another agent than ``agent``
    (``lopa`` and ``lopa-wide`` share a network, so only the record tells them apart) or on other
    views than ``encoding`` (every candidate is scored with the run's views, so one trained on
    others would be scored on inputs it never saw)."""
    if path.suffix == ".pt":
        state = load_checkpoint(path)
        trained_for = checkpoint_config(state).get("agent", "lopa")
        tensors, info = state["network"], {"step": int(state["step"]), "train_s": float(state["train_s"])}
        views = state.get("view_encoding")  # checkpoints before 2026-12-22 do not name their views
    else:
        tensors, sidecar = load_weights(path)
        trained_for = sidecar.get("planner", "lopa")
        info = {"step": sidecar.get("steps"), "train_s": sidecar.get("wall_time_s")}
        views = ViewEncoding.from_sidecar(sidecar).to_dict()
    if trained_for != agent:
        raise SelectError(f"{path}: a candidate for agent {trained_for!r}, not {agent!r}")
    if encoding is not None and views is not None and dict(views) != encoding.to_dict():
        raise SelectError(
            f"{path}: a candidate trained on views {dict(views)}, not the run's {encoding.to_dict()}"
        )
    return tensors, info


@exit_status
def main(argv: list[str] | None = None) -> None:
    parser = OneLineParser(prog="python -m lopa.train.select", description=__doc__.splitlines()[0])
    parser.add_argument(
        "candidates", nargs="+", type=Path, help="checkpoints (.pt) or weights (.safetensors)"
    )
    parser.add_argument(
        "--run", type=Path, required=True, help="the training run's folder (for its <agent>.json)"
    )
    parser.add_argument("--agent", default="lopa", choices=LEARNED_NAMES, help="the run's agent")
    parser.add_argument("--val", default="val,rugged-val,canyon-val", help="val sets, comma-separated")
    parser.add_argument("--out", type=Path, required=True, help="where to write the chosen weights")
    parser.add_argument("--table", type=Path, help="CSV of every candidate's val results")
    parser.add_argument("--queries", type=Path, help="CSV of every candidate's result on every val query")
    parser.add_argument("--max-steps", type=int, help="rollout step limit (default: the planner's)")
    parser.add_argument("--threads", type=int, default=1)
    args, command = parse_command(parser, "lopa.train.select", argv)
    torch.set_num_threads(args.threads)
    run_weights = args.run / f"{args.agent}.safetensors"
    _, run_sidecar = load_weights(run_weights)
    if run_sidecar.get("planner", "lopa") != args.agent:
        raise SelectError(
            f"{run_weights}: the run trained {run_sidecar.get('planner')!r}, not {args.agent!r}"
        )
    encoding = ViewEncoding.from_sidecar(run_sidecar)  # the views the run trained on
    spec = agent_spec(args.agent, encoding, **run_sidecar.get("network_kwargs", {}))
    config = run_sidecar["config"]
    names = split_commas(args.val)
    evaluators = {name: QueryEvaluator(load_map_set(name)) for name in names}
    rows, query_rows, best = [], [], None
    for path in args.candidates:
        tensors, info = candidate_state(path, args.agent, encoding)
        results = evaluate_tensors(spec, tensors, evaluators, args.max_steps, where=str(path))
        score = combined_score(results, config["fail_ratio"], config["worst_weight"])
        for name, result in results.items():
            rows.append({"candidate": str(path), **info, "val_set": name, **result.summary(), "score": score})
            query_rows += [
                {"candidate": str(path), "val_set": name, **{k: row.get(k) for k in QUERY_FIELDS}}
                for row in result.rows
            ]
        print(f"{path}: score {score:.4f} " + " ".join(
            f"{n} {r.success_rate:.2f}/{r.mean_ratio:.4f}/{r.worst_ratio:.3f}" for n, r in results.items()
        ), flush=True)  # fmt: skip
        if best is None or score < best[0]:
            best = (score, path, tensors, info, results)
    for path, table in ((args.table, rows), (args.queries, query_rows)):
        if path:
            _write_csv(path, table)
    score, path, tensors, info, results = best
    sidecar = {
        **run_sidecar,
        "steps": info["step"],
        "wall_time_s": info["train_s"],
        "val": {name: r.summary() for name, r in results.items()},
        "val_score": score,
        "val_rollout": f"{args.agent} planner (loop protection steps back out of dead ends, loops erased)",
        "selected_from": {
            "candidates": [str(p) for p in args.candidates],
            "chosen": str(path),
            "command": shlex.join(command),
        },
    }
    save_weights(args.out, tensors, sidecar)
    print(f"chose {path} (score {score:.4f}) -> {args.out}")


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write dict ``rows`` (the first row's keys are the header) to ``path`` atomically."""
    cells = [list(row.values()) for row in rows]
    atomic_write_text(path, csv_text(list(rows[0]), cells, line_end=LOG_LINE_END))


if __name__ == "__main__":
    raise SystemExit(main())
