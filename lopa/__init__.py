"""LOPA, "Learn Once Plan Arbitrarily": the attention-enhanced dueling DQN planner and its training.

Modules: :mod:`lopa.agents` (the learned agents, listed once, and where their weights are),
:mod:`lopa.attention` (global/local views), :mod:`lopa.network` (the network blocks and LOPA's
dual-channel Q network), :mod:`lopa.baselines` (``dqn`` and ``ldqn``), :mod:`lopa.replay`
(prioritized replay), :mod:`lopa.config` (DQN presets ``paper`` and ``cpu``),
:mod:`lopa.exploration` (hybrid exploration), :mod:`lopa.agent` (Double DQN), :mod:`lopa.train`
(``python -m lopa.train``, DQN training), :mod:`lopa.demonstrations` and :mod:`lopa.clone`
(``python -m lopa.clone``, training from the exact expert), :mod:`lopa.runlog` (CSV logs,
checkpoints, curves), :mod:`lopa.evaluate` (greedy rollouts on queries), :mod:`lopa.weights`
(safetensors + JSON sidecar) and :mod:`lopa.planner` (the learned planners).

Importing :mod:`lopa` registers the learned planners lazily (no torch import until one is built).
"""

from lopa.agents import LEARNED_AGENTS
from planners.registry import register_lazy_planner

for _agent in LEARNED_AGENTS:
    register_lazy_planner(_agent.name, _agent.planner)
