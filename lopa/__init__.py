"""LOPA, "Learn Once Plan Arbitrarily": the attention-enhanced dueling DQN planner and its training.

Modules: :mod:`lopa.planner.agents` (the learned agents, listed once, and where their weights are),
:mod:`lopa.model.attention` (global/local views), :mod:`lopa.model.network` (the network blocks and LOPA's
dual-channel Q network), :mod:`lopa.model.baselines` (``dqn`` and ``ldqn``), :mod:`lopa.train.replay`
(prioritized replay), :mod:`lopa.train.config` (DQN presets ``paper`` and ``cpu``),
:mod:`lopa.train.exploration` (hybrid exploration), :mod:`lopa.model.spec` (Double DQN), :mod:`lopa.train.dqn`
(``python -m lopa.train.dqn``, DQN training), :mod:`lopa.train.demonstrations` and :mod:`lopa.train.clone`
(``python -m lopa.train.clone``, training from the exact expert), :mod:`lopa.train.runlog` (CSV logs,
checkpoints, curves), :mod:`lopa.evaluation.rollout` (greedy rollouts on queries), :mod:`lopa.model.weights`
(safetensors + JSON sidecar) and :mod:`lopa.planner.learned` (the learned planners).

Importing :mod:`lopa` registers the learned planners lazily (no torch import until one is built).
"""

from lopa.planner.agents import LEARNED_AGENTS
from planners.registry import register_lazy_planner

for _agent in LEARNED_AGENTS:
    register_lazy_planner(_agent.name, _agent.planner)
