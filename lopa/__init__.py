"""LOPA, "Learn Once Plan Arbitrarily": the attention-enhanced dueling DQN planner and its training.

Modules: :mod:`lopa.attention` (global/local views), :mod:`lopa.network` (dual-channel Q network),
:mod:`lopa.replay` (prioritized replay), :mod:`lopa.config` (presets ``paper`` and ``cpu``),
:mod:`lopa.exploration` (hybrid exploration), :mod:`lopa.agent` (Double DQN), :mod:`lopa.train`
(``python -m lopa.train``), :mod:`lopa.evaluate` (greedy rollouts on queries),
:mod:`lopa.weights` (safetensors + JSON sidecar) and :mod:`lopa.planner` (the ``lopa`` planner).
"""

from planners.registry import register_lazy_planner

register_lazy_planner("lopa", "lopa.planner:LopaPlanner")
register_lazy_planner("dqn", "lopa.baselines:DuelingDQNPlanner")
register_lazy_planner("ldqn", "lopa.baselines:LDQNPlanner")
