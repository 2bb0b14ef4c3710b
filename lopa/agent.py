"""The Double-DQN agent that trains LOPA, with a pluggable observation encoder and network.

The replay buffer stores *compact* states, ``[map_id, agent_row, agent_col, target_row,
target_col]`` (int64), not views: a 100x100x3 view per transition would need ~6 GB for
50 000 transitions. An :class:`ObservationEncoder` turns a batch of compact states into
the network's input tensors when a batch is sampled; a :class:`AgentSpec` pairs an encoder
with a network factory. LOPA's spec (:func:`lopa_spec`) uses the attention model's global
and local views and the dual-channel network; the dueling-DQN-on-full-map and LDQN
baselines reuse this agent and the training loop with their own spec.

Learning rule: Double DQN (the online net picks ``argmax_a Q(s', a)``, the target net
values it), Huber loss weighted by the prioritized-replay importance weights, Adam,
gradient-norm clipping, and a target network that moves toward the online one every
``target_update_interval`` steps by ``tau`` (``tau = 1``: hard copy). Transitions cut by
the step limit are not terminal: their target bootstraps from ``s'``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch
from torch import nn

from lopa.attention import GLOBAL_SIZE, LOCAL_SIZE, MARGIN, batch_views
from lopa.config import TrainConfig
from lopa.network import DualChannelQNetwork
from lopa.replay import ReplaySample
from terrain.maps import TerrainMap
from terrain.moves import N_ACTIONS

STATE_DIM = 5
"""Length of a compact state: map id, agent (row, col), target (row, col)."""


@dataclass(frozen=True)
class MapTable:
    """The maps that compact states' ``map_id`` refers to (index into these lists).

    ``nogo[m]`` is map ``m``'s no-go mask, or ``None`` where it has none.
    """

    elevations: list[np.ndarray]
    cell_sizes: list[float]
    nogo: list[np.ndarray | None] | None = None

    @classmethod
    def from_maps(cls, maps: Sequence[TerrainMap]) -> MapTable:
        return cls([m.elevation for m in maps], [m.cell_size for m in maps], [m.nogo for m in maps])


def compact_states(map_ids: np.ndarray, agents: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Stack ids (B,), agents (B, 2) and targets (B, 2) into (B, 5) int64 compact states."""
    return np.column_stack([map_ids, agents, targets]).astype(np.int64)


class ObservationEncoder(Protocol):
    """Compact states -> the network's input tensors (float32, batch first)."""

    def __call__(self, table: MapTable, states: np.ndarray) -> tuple[torch.Tensor, ...]: ...


class LopaEncoder:
    """LOPA's attention model: the (3, G, G) global and (1, L, L) local dynamic views (paper: 100, 20),
    the global window ``margin`` cells wider than the agent-target rectangle (paper: 10)."""

    def __init__(
        self, global_size: int = GLOBAL_SIZE, local_size: int = LOCAL_SIZE, margin: int = MARGIN
    ) -> None:
        self.global_size = global_size
        self.local_size = local_size
        self.margin = margin

    def __call__(self, table: MapTable, states: np.ndarray) -> tuple[torch.Tensor, ...]:
        states = np.asarray(states, dtype=np.int64).reshape(-1, STATE_DIM)
        global_views, local_views = batch_views(
            table.elevations,
            table.cell_sizes,
            states[:, 0],
            states[:, 1:3],
            states[:, 3:5],
            global_size=self.global_size,
            local_size=self.local_size,
            margin=self.margin,
            nogo=table.nogo,
        )
        return torch.as_tensor(global_views), torch.as_tensor(local_views)


@dataclass(frozen=True)
class AgentSpec:
    """What a learned planner is made of: a name, an encoder and a network.

    ``network_kwargs`` are passed to ``network_class`` and written to the weights' sidecar,
    so a planner can rebuild the network from the sidecar alone.
    """

    name: str
    encoder: ObservationEncoder
    network_class: Callable[..., nn.Module]
    network_kwargs: dict[str, Any] = field(default_factory=dict)

    def build_network(self) -> nn.Module:
        return self.network_class(**self.network_kwargs)


WIDE_MARGIN = 30
"""The global-view margin of the ``lopa-wide`` variant: on canyon-val, 8 of 50 optimal paths
leave the paper's 10-cell window, by up to 26 cells."""


def lopa_spec(
    global_size: int = GLOBAL_SIZE, local_size: int = LOCAL_SIZE, n_actions: int = N_ACTIONS
) -> AgentSpec:
    """LOPA: attention-model views into the dual-channel dueling network (paper sizes by default)."""
    return _attention_spec("lopa", MARGIN, global_size, local_size, n_actions)


def lopa_wide_spec(
    global_size: int = GLOBAL_SIZE, local_size: int = LOCAL_SIZE, n_actions: int = N_ACTIONS
) -> AgentSpec:
    """``lopa-wide``, an ablation of the view's reach: LOPA with a :data:`WIDE_MARGIN`-cell margin.

    The network and the canvas are LOPA's; only the global window is wider, so a pass up to 30
    cells beside the agent-target rectangle is in view (the canvas is then downsampled sooner:
    from a 40-cell rectangle instead of a 80-cell one)."""
    return _attention_spec("lopa-wide", WIDE_MARGIN, global_size, local_size, n_actions)


def _attention_spec(name: str, margin: int, global_size: int, local_size: int, n_actions: int) -> AgentSpec:
    return AgentSpec(
        name=name,
        encoder=LopaEncoder(global_size, local_size, margin),
        network_class=DualChannelQNetwork,
        network_kwargs={"global_size": global_size, "local_size": local_size, "n_actions": n_actions},
    )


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
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.online.parameters(), self.config.max_grad_norm)
        self.optimizer.step()
        self.updates += 1
        if self.updates % self.config.target_update_interval == 0:
            self.sync_target(self.config.tau)
        return UpdateStats(float(loss.item()), (q - targets).detach().abs().cpu().numpy())

    def set_learning_rate(self, learning_rate: float) -> None:
        """Set Adam's step size (the training loop follows the config's schedule)."""
        for group in self.optimizer.param_groups:
            group["lr"] = learning_rate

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
