"""DQfD-style losses for :mod:`lopa.train.clone`: a large margin toward the expert's move plus 1-step TD.

Deep Q-learning from Demonstrations (Hester et al. 2018) trains a Q-network on two losses: a
supervised *large-margin* loss, ``max_a [Q(s, a) + l(a_E, a)] - Q(s, a_E)``, which is zero once
the expert's move ``a_E`` beats every other move by its margin, and the TD loss of DQN. Here the
expert is exact, so the margin of a move is its own regret (in flat moves, capped at
``margin_cap``): the loss asks the network's advantages to rank moves by what they really cost.

The network's outputs are read as Q-values in flat moves times ``1 / q_scale``. With ``q_scale``
equal to the soft-label temperature of :mod:`lopa.train.demonstrations`, the logits of a cloned network
are already advantages in those units (cross-entropy with ``softmax(-regret / T)`` labels fits
logit differences of ``regret / T``), so a fine-tune starts where cloning ended.

The TD loss is on the move each labelled state takes, the expert's and the network's own
greedy one: reward ``-cost(s, a)`` in flat moves, discount ``gamma`` (1: the benchmark's Cost is
undiscounted), target ``r + gamma * max_a' Q_target(s', a')`` over the passable moves of ``s'``,
just ``r`` when ``s'`` is the goal. With ``gamma = 1`` only differences of the value between
neighbours enter the error, so the untrained value stream of a cloned dueling network (cross-
entropy is blind to it) need not learn the size of the cost-to-go first.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch.nn import functional

from terrain.cost import EdgeCosts
from terrain.moves import MOVE_ARRAY


@dataclass(frozen=True)
class Transitions:
    """One move from each of N compact states ``[map, r, c, goal_r, goal_c]``.

    ``actions`` (N,) the move; ``rewards`` (N,) float32, minus its Cost in flat moves;
    ``next_states`` (N, 5) where it leads; ``terminal`` (N,) bool, the move reaches the goal;
    ``next_passable`` (N, 8) bool, the passable moves of the next state.
    """

    actions: np.ndarray
    rewards: np.ndarray
    next_states: np.ndarray
    terminal: np.ndarray
    next_passable: np.ndarray


def expert_actions(regret: np.ndarray) -> np.ndarray:
    """The expert's move of each row of ``regret`` (N, 8): the first move of zero regret."""
    return np.argmin(regret, axis=1)


def transitions(
    states: np.ndarray,
    actions: np.ndarray,
    edges: Sequence[EdgeCosts],
    units: Sequence[float],
) -> Transitions:
    """The moves ``actions`` (all passable) taken from ``states``, priced by each map's ``edges``."""
    maps, rows, cols = states[:, 0], states[:, 1], states[:, 2]
    next_states = states.copy()
    next_states[:, 1:3] += MOVE_ARRAY[actions]
    rewards = np.empty(len(states), np.float32)
    for m in np.unique(maps):
        sel = np.flatnonzero(maps == m)
        rewards[sel] = -edges[m].cost[actions[sel], rows[sel], cols[sel]] / units[m]
    if not np.all(np.isfinite(rewards)):  # before the next cells are read: one may be off the map
        raise ValueError("transitions: an impassable move was taken")
    next_passable = np.empty((len(states), 8), bool)
    for m in np.unique(maps):
        sel = np.flatnonzero(maps == m)
        next_passable[sel] = edges[m].passable[:, next_states[sel, 1], next_states[sel, 2]].T
    terminal = np.all(next_states[:, 1:3] == states[:, 3:5], axis=1)
    return Transitions(actions, rewards, next_states, terminal, next_passable)


def margin_loss(q: torch.Tensor, regret: torch.Tensor, passable: torch.Tensor, cap: float) -> torch.Tensor:
    """DQfD's large-margin loss with each move's regret (capped at ``cap``) as its margin.

    ``q`` (N, 8) Q-values in flat moves, ``regret`` (N, 8) in flat moves (``inf`` where
    impassable), ``passable`` (N, 8) bool. Zero when the expert's move leads every passable move
    ``a`` by at least ``min(regret(a), cap)``. The expert's move is :func:`expert_actions`' (the
    first optimal one), so where optimal moves tie the loss asks it to be at least level with
    the others: an order among equals that cross-entropy's soft labels do not impose."""
    margins = torch.where(passable, regret.clamp(max=cap), torch.zeros_like(regret))
    scored = (q + margins).masked_fill(~passable, -torch.inf)
    expert = regret.masked_fill(~passable, torch.inf).argmin(dim=1, keepdim=True)
    return (scored.max(dim=1).values - q.gather(1, expert).squeeze(1)).mean()


def td_loss(
    q: torch.Tensor,
    batch: Transitions,
    next_q: torch.Tensor,
    gamma: float,
) -> torch.Tensor:
    """Huber loss of ``Q(s, a)`` against ``r + gamma * max_a' next_q(s', a')`` (``r`` at the goal).

    ``q`` (N, 8) the online network's Q-values, ``next_q`` (N, 8) the target network's at the
    next states (no gradient), both in flat moves. A next state with no passable move (a dead
    end that is not the goal) has no target and is left out."""
    actions = torch.as_tensor(batch.actions).unsqueeze(1)
    next_passable = torch.as_tensor(batch.next_passable)
    terminal = torch.as_tensor(batch.terminal)
    best_next = next_q.masked_fill(~next_passable, -torch.inf).max(dim=1).values
    bootstrap = torch.where(terminal | ~next_passable.any(dim=1), 0.0, best_next)
    target = torch.as_tensor(batch.rewards) + gamma * bootstrap
    kept = terminal | next_passable.any(dim=1)
    if not kept.any():
        return q.sum() * 0.0  # nothing to fit: a zero that keeps the graph
    return functional.smooth_l1_loss(q.gather(1, actions).squeeze(1)[kept], target[kept])
