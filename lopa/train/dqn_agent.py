"""The Double-DQN learner of :mod:`lopa.train.dqn`, the paper's training method: online and target
networks, Adam. (The shipped weights come from :mod:`lopa.train.clone` instead; see its docstring.)

Learning rule: Double DQN (the online net picks ``argmax_a Q(s', a)``, the target net values it),
Huber loss weighted by the prioritized-replay importance weights, Adam, gradient-norm clipping,
and a target network that moves toward the online one every ``target_update_interval`` steps by
``tau`` (``tau = 1``: hard copy). Transitions cut by the step limit are not terminal: their
target bootstraps from ``s'``. The network and its encoder come from an
:class:`~lopa.model.spec.AgentSpec`, so every learned agent trains with this one learner.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from lopa.model.spec import AgentSpec, MapTable
from lopa.train import common
from lopa.train.config import TrainConfig
from lopa.train.replay import ReplaySample


def double_dqn_targets(
    q_next_online: torch.Tensor,
    q_next_target: torch.Tensor,
    rewards: torch.Tensor,
    terminated: torch.Tensor,
    gamma: float,
) -> torch.Tensor:
    """``r + gamma * (1 - terminated) * Q_target(s', argmax_a Q_online(s', a))``, shape (B,)."""
    best = q_next_online.argmax(dim=1, keepdim=True)
    value = q_next_target.gather(1, best).squeeze(1)
    return rewards + gamma * (1.0 - terminated.float()) * value


@dataclass(frozen=True)
class UpdateStats:
    """One gradient step: the weighted Huber loss and the per-sample |TD error| (for priorities)."""

    loss: float
    td_errors: np.ndarray


class DQNAgent:
    """Online and target networks, Adam, and the Double-DQN update."""

    def __init__(self, spec: AgentSpec, config: TrainConfig, device: str = "cpu") -> None:
        self.spec = spec
        self.config = config
        self.device = torch.device(device)
        self.online = spec.build_network().to(self.device)
        self.target = copy.deepcopy(self.online).requires_grad_(False)
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=config.learning_rate)
        self.updates = 0

    def _inputs(self, table: MapTable, states: np.ndarray) -> tuple[torch.Tensor, ...]:
        return tuple(t.to(self.device) for t in self.spec.encoder(table, states))

    @torch.inference_mode()
    def q_values(self, table: MapTable, states: np.ndarray) -> np.ndarray:
        """Online Q values of compact states, (B, 8) numpy."""
        self.online.eval()
        return self.online(*self._inputs(table, states)).cpu().numpy()

    def greedy_actions(self, table: MapTable, states: np.ndarray) -> np.ndarray:
        """``argmax_a Q(s, a)`` per state, (B,) int64."""
        return self.q_values(table, states).argmax(axis=1).astype(np.int64)

    def update(self, table: MapTable, batch: ReplaySample) -> UpdateStats:
        """One Double-DQN gradient step on a replay ``batch`` (its importance weights scale the loss);
        moves the target net when it is due."""
        self.online.train()
        actions_t = torch.as_tensor(batch.actions, dtype=torch.int64, device=self.device)
        rewards_t = torch.as_tensor(batch.rewards, dtype=torch.float32, device=self.device)
        done_t = torch.as_tensor(batch.terminated, dtype=torch.float32, device=self.device)
        weights_t = torch.as_tensor(batch.weights, dtype=torch.float32, device=self.device)
        with torch.no_grad():
            next_inputs = self._inputs(table, batch.next_states)
            targets = double_dqn_targets(
                self.online(*next_inputs), self.target(*next_inputs), rewards_t, done_t, self.config.gamma
            )
        q = self.online(*self._inputs(table, batch.states)).gather(1, actions_t[:, None]).squeeze(1)
        per_sample = nn.functional.smooth_l1_loss(q, targets, reduction="none")
        loss = (weights_t * per_sample).mean()
        common.gradient_step(self.optimizer, loss, self.online.parameters(), self.config.max_grad_norm)
        self.updates += 1
        if self.updates % self.config.target_update_interval == 0:
            self.sync_target(self.config.tau)
        return UpdateStats(float(loss.item()), (q - targets).detach().abs().cpu().numpy())

    def set_learning_rate(self, learning_rate: float) -> None:
        """Set Adam's step size (the training loop follows the config's schedule)."""
        common.set_learning_rate(self.optimizer, learning_rate)

    @torch.no_grad()
    def sync_target(self, tau: float = 1.0) -> None:
        """``target = tau * online + (1 - tau) * target``, parameter by parameter."""
        for target_p, online_p in zip(self.target.parameters(), self.online.parameters(), strict=True):
            target_p.lerp_(online_p, tau)
        for target_b, online_b in zip(self.target.buffers(), self.online.buffers(), strict=True):
            target_b.copy_(online_b)

    def state_dict(self) -> dict[str, Any]:
        """Networks, optimizer and update counter (tensors and plain types only)."""
        return {
            "online": self.online.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.online.load_state_dict(state["online"])
        self.target.load_state_dict(state["target"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.updates = int(state["updates"])
