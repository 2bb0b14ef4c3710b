"""LOPA's hybrid exploration: each step takes a random, a heuristic or the network's action.

The three probabilities anneal linearly from the config's ``p_*_start`` to ``p_*_end``
over the first ``anneal_fraction`` of the episodes (then stay at the end values). Early on
the heuristic drags the agent toward the target so that successful episodes, and with them
useful rewards, exist at all; later the network's own actions dominate.

Heuristics:

- ``greedy`` (the paper): the passable move whose next cell is nearest, in straight-line
  distance, to the target; ties go to the cheaper move.
- ``expert`` (expert-guided variant): the exact planner's optimal next move, from
  :func:`terrain.graph.best_moves` on the episode goal's cost-to-go.

Random actions are drawn among the passable moves: an impassable move teaches nothing
the network's own mistakes do not already teach, and wastes a step of the episode.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lopa.train.config import TrainConfig
from terrain.moves import MOVE_ARRAY, N_ACTIONS, Cell

RANDOM, HEURISTIC, NETWORK = 0, 1, 2
"""Which source chose an action."""


@dataclass(frozen=True)
class ExplorationProbs:
    """Probabilities of a random, a heuristic and a network action at one point of training."""

    random: float
    heuristic: float
    network: float


def exploration_probs(config: TrainConfig, episode: int) -> ExplorationProbs:
    """The annealed probabilities at ``episode`` (0-based) of a run of ``config.episodes``."""
    span = max(1.0, config.anneal_fraction * config.episodes)
    t = min(1.0, max(0.0, episode / span))

    def lerp(start: float, end: float) -> float:
        return start + t * (end - start)

    return ExplorationProbs(
        random=lerp(config.p_random_start, config.p_random_end),
        heuristic=lerp(config.p_heuristic_start, config.p_heuristic_end),
        network=lerp(config.p_network_start, config.p_network_end),
    )


def greedy_action(passable: np.ndarray, cost: np.ndarray, agent: Cell, target: Cell) -> int:
    """The paper's heuristic: the passable move nearest the target after it; ties by cost.

    ``passable`` (8,) bool and ``cost`` (8,) are the moves out of ``agent``. Returns -1 when
    no move is passable.
    """
    options = np.flatnonzero(passable)
    if len(options) == 0:
        return -1
    nxt = np.asarray(agent) + MOVE_ARRAY[options]
    distance = np.round(np.hypot(*(np.asarray(target) - nxt).T), 9)
    order = np.lexsort((cost[options], distance))
    return int(options[order[0]])


def expert_action(best: np.ndarray, agent: Cell) -> int:
    """The optimal next move from ``best`` (:func:`terrain.graph.best_moves`); -1 if none."""
    return int(best[agent[0], agent[1]])


def hybrid_actions(
    probs: ExplorationProbs,
    rng: np.random.Generator,
    passable: np.ndarray,
    heuristic: np.ndarray,
    network_actions: Callable[[np.ndarray], np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Choose one action per agent and say which source chose it.

    Arguments:
        probs: the current probabilities.
        rng: the run's generator (the only randomness here).
        passable: (N, 8) bool, the passable moves of each agent.
        heuristic: (N,) the heuristic's action per agent (-1: none; a random one replaces it).
        network_actions: given the indices of the agents the network serves, their greedy
            actions; called once, with one batch, so one forward pass serves them all.

    Returns ``(actions, sources)``, both (N,) int, sources in {RANDOM, HEURISTIC, NETWORK}.
    """
    n = len(heuristic)
    draw = rng.random(n)
    sources = np.where(
        draw < probs.random, RANDOM, np.where(draw < probs.random + probs.heuristic, HEURISTIC, NETWORK)
    )
    sources = np.where((sources == HEURISTIC) & (heuristic < 0), RANDOM, sources)
    actions = np.empty(n, dtype=np.int64)
    for i in np.flatnonzero(sources == RANDOM):
        choices = np.flatnonzero(passable[i])
        actions[i] = rng.choice(choices) if len(choices) else rng.integers(N_ACTIONS)
    actions[sources == HEURISTIC] = heuristic[sources == HEURISTIC]
    served = np.flatnonzero(sources == NETWORK)
    if len(served):
        actions[served] = network_actions(served)
    return actions, sources
