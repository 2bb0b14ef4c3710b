"""The one evaluation path of learned weights: the planner's own greedy rollout on val queries
(or, for experiment 1's second reading of claim C1, the paper's rollout without loop protection).

Training (both trainers' periodic evaluations, DAgger's rollouts), the choice of the shipped
weights (:mod:`lopa.train.select`), the studies (:mod:`bench.studies.ablation`) and the
benchmark's learned planners all roll a network out through :func:`lopa.model.inference.q_function`
and :func:`lopa.evaluation.rollout.greedy_rollouts`, so a score on val is the score of the planner
a user runs.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch

from lopa.evaluation.rollout import EvalResult, QueryEvaluator
from lopa.model.inference import q_function
from lopa.model.spec import AgentSpec
from lopa.model.weights import load_tensors


def evaluate_network(
    spec: AgentSpec,
    network: torch.nn.Module,
    evaluators: Mapping[str, QueryEvaluator],
    max_steps: int | None = None,
    loop_protection: bool = True,
) -> dict[str, EvalResult]:
    """The planner's rollouts of ``network`` (an agent of ``spec``) on each evaluator's queries, by
    name (``loop_protection=False``: the paper's plain greedy policy instead, see
    :func:`lopa.evaluation.rollout.greedy_rollouts`); the network is left in the training mode it
    was in."""
    training = network.training
    try:
        q_values = q_function(spec, network)
        return {
            name: ev.evaluate(q_values, max_steps=max_steps, loop_protection=loop_protection)
            for name, ev in evaluators.items()
        }
    finally:
        network.train(training)


def evaluate_tensors(
    spec: AgentSpec,
    tensors: dict[str, torch.Tensor],
    evaluators: Mapping[str, QueryEvaluator],
    max_steps: int | None = None,
    where: str = "weights",
) -> dict[str, EvalResult]:
    """:func:`evaluate_network` of a fresh ``spec`` network holding ``tensors`` (a one-line error
    naming ``where``, the file they came from, when they do not fit)."""
    network = spec.build_network()
    load_tensors(network, tensors, where)
    return evaluate_network(spec, network, evaluators, max_steps)
