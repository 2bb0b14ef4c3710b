"""Proportional prioritized experience replay (Schaul et al. 2016, "Prioritized Experience Replay").

LOPA trains with prioritized replay (paper section III.B.2; memory 50,000, batch 128, Table II).
Transition ``i`` is sampled with probability ``P(i) = p_i / sum_k p_k`` where its priority is
``p_i = (|delta_i| + eps) ** alpha`` for its last TD error ``delta_i``; a new transition gets the
largest priority given so far (1.0 before any update), so it is replayed at least once soon.

Sampling is stratified: the total mass is cut into ``batch_size`` equal segments and one
transition is drawn uniformly by mass inside each, which lowers the variance of a batch.

Importance-sampling weights correct the bias of non-uniform sampling:
``w_i = (N * P(i)) ** -beta``, divided by the largest weight any stored transition could get
(the one of the least probable transition, as in Schaul et al.'s implementation), so weights
lie in ``(0, 1]`` and do not depend on which other transitions happen to share the batch.
``beta`` is annealed by the caller (:class:`lopa.train.dqn.Trainer`: linearly from ``per_beta_start`` to 1).

States are compact integer vectors (the trainer stores e.g. ``[map_id, agent_r, agent_c,
target_r, target_c]`` and rebuilds the views with :func:`lopa.model.attention.batch_views`), so a
full 50,000-transition buffer costs about 2.6 MB, small enough to travel in every checkpoint.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import torch


class SumTree:
    """A binary tree over ``capacity`` non-negative leaf values whose internal nodes hold sums.

    Array-backed: leaves sit at ``[size, size + capacity)`` of an array of ``2 * size`` floats, where
    ``size`` is the smallest power of two >= capacity (unused leaves stay 0), and node ``k``'s
    children are ``2k`` and ``2k + 1``; the root is node 1. Updating leaves and finding the leaf
    where a prefix sum falls are O(log capacity), and both are vectorized over a batch. Parents
    are recomputed from their children (never by adding deltas), so no rounding drift builds up.
    """

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"SumTree capacity must be >= 1, got {capacity}")
        self.capacity = int(capacity)
        self._size = 1 << (self.capacity - 1).bit_length()
        self._depth = self._size.bit_length() - 1
        self._nodes = np.zeros(2 * self._size, dtype=np.float64)

    @property
    def total(self) -> float:
        """Sum of all leaves."""
        return float(self._nodes[1])

    @property
    def leaves(self) -> np.ndarray:
        """The leaf values, a read-only view of length ``capacity``."""
        view = self._nodes[self._size : self._size + self.capacity]
        view.flags.writeable = False
        return view

    def get(self, indices: np.ndarray | int) -> np.ndarray:
        """Leaf values at ``indices``."""
        return self._nodes[self._size + np.asarray(indices, dtype=np.int64)]

    def update(self, indices: np.ndarray | int, values: np.ndarray | float) -> None:
        """Set leaves ``indices`` to ``values`` (>= 0, finite); the last write wins on repeats."""
        idx = np.atleast_1d(np.asarray(indices, dtype=np.int64))
        vals = np.broadcast_to(np.asarray(values, dtype=np.float64), idx.shape)
        if idx.size == 0:
            return
        if idx.min() < 0 or idx.max() >= self.capacity:
            raise IndexError(f"SumTree index out of range 0..{self.capacity - 1}")
        if not np.isfinite(vals).all() or (vals < 0).any():
            raise ValueError("SumTree values must be finite and >= 0")
        if idx.size == 1:  # the per-transition path of ``add``: plain ints, no array temporaries
            self._update_one(int(idx[0]), float(vals[0]))
            return
        nodes = idx + self._size
        self._nodes[nodes] = vals
        for _ in range(self._depth):
            nodes = np.unique(nodes >> 1)
            self._nodes[nodes] = self._nodes[2 * nodes] + self._nodes[2 * nodes + 1]

    def _update_one(self, index: int, value: float) -> None:
        nodes = self._nodes
        node = index + self._size
        nodes[node] = value
        while node > 1:
            node >>= 1
            nodes[node] = nodes[2 * node] + nodes[2 * node + 1]

    def find(self, prefix: np.ndarray | float) -> np.ndarray:
        """For each ``prefix`` in ``[0, total)``, the leaf ``i`` with ``cum[i-1] <= prefix < cum[i]``.

        ``cum`` is the cumulative sum of the leaves in index order. A zero leaf is never returned
        while the tree has mass; values at or beyond ``total`` (rounding) give the last non-zero leaf.
        """
        value = np.atleast_1d(np.asarray(prefix, dtype=np.float64)).copy()
        node = np.ones(value.shape, dtype=np.int64)
        for _ in range(self._depth):
            left = 2 * node
            left_mass = self._nodes[left]
            go_right = (value >= left_mass) & (self._nodes[left + 1] > 0)
            value = np.where(go_right, value - left_mass, value)
            node = np.where(go_right, left + 1, left)
        return node - self._size


class RingCursor:
    """Where a ring buffer of ``capacity`` rows writes next (:attr:`next`) and how many rows it holds
    (:attr:`count`, in slots ``0 .. count - 1``): new rows go to the slots after the last ones
    written, wrapping round to overwrite the oldest once the buffer is full.

    The slot arithmetic of both replay buffers, :class:`PrioritizedReplayBuffer` (one transition at a
    time) and :class:`lopa.train.clone.DemoBuffer` (a batch of labelled states at a time), which keep
    the rows in arrays of their own and save :attr:`next` and the rows held in their checkpoints.
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.next = 0
        self.count = 0

    def claim(self, n: int = 1) -> int:
        """Take the ``n <= capacity`` slots from :attr:`next` on (modulo ``capacity``) for new rows;
        returns the first."""
        first = self.next
        self.next = (first + n) % self.capacity
        self.count = min(self.count + n, self.capacity)
        return first

    def restore(self, count: int, next_slot: int) -> None:
        """Set the rows held and the next slot as a checkpoint saved them."""
        self.count, self.next = count, next_slot % self.capacity


@dataclass(frozen=True)
class ReplaySample:
    """A sampled batch. ``weights`` are the importance-sampling weights; ``indices`` go back to
    :meth:`PrioritizedReplayBuffer.update_priorities` with the batch's TD errors."""

    states: np.ndarray
    """(B, state_dim) int32"""
    actions: np.ndarray
    """(B,) int64"""
    rewards: np.ndarray
    """(B,) float32"""
    next_states: np.ndarray
    """(B, state_dim) int32"""
    terminated: np.ndarray
    """(B,) bool: the episode ended at the next state (no bootstrap from it)"""
    weights: np.ndarray
    """(B,) float32 in (0, 1]"""
    indices: np.ndarray
    """(B,) int64 buffer slots"""


class PrioritizedReplayBuffer:
    """Ring buffer of transitions with proportional prioritized sampling.

    Arguments:
        capacity: the most transitions kept; once full, the oldest is overwritten.
        state_dim: length of each integer state vector.
        alpha: how strongly priorities shape sampling (0: uniform, 1: fully proportional).
        eps: added to ``|delta|`` so no transition gets zero probability.
    """

    def __init__(self, capacity: int, state_dim: int, alpha: float = 0.6, eps: float = 1e-6) -> None:
        if capacity < 1 or state_dim < 1:
            raise ValueError(f"capacity and state_dim must be >= 1, got {capacity}, {state_dim}")
        if alpha < 0 or eps <= 0:
            raise ValueError(f"need alpha >= 0 and eps > 0, got alpha={alpha}, eps={eps}")
        self.capacity = int(capacity)
        self.state_dim = int(state_dim)
        self.alpha = float(alpha)
        self.eps = float(eps)
        self.states = np.zeros((capacity, state_dim), dtype=np.int32)
        self.next_states = np.zeros((capacity, state_dim), dtype=np.int32)
        self.actions = np.zeros(capacity, dtype=np.int64)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=bool)
        self._tree = SumTree(capacity)
        self._max_priority = 1.0
        self._ring = RingCursor(self.capacity)

    def __len__(self) -> int:
        return self._ring.count

    @property
    def priorities(self) -> np.ndarray:
        """Priorities ``p_i`` of the stored transitions (slots ``0 .. len - 1``), read-only."""
        return self._tree.leaves[: self._ring.count]

    def add(
        self, state: np.ndarray, action: int, reward: float, next_state: np.ndarray, terminated: bool
    ) -> None:
        """Store one transition with the largest priority seen so far."""
        state = np.asarray(state)
        next_state = np.asarray(next_state)
        if state.shape != (self.state_dim,) or next_state.shape != (self.state_dim,):
            raise ValueError(
                f"states must have shape ({self.state_dim},), got {state.shape} and {next_state.shape}"
            )
        slot = self._ring.claim()
        self.states[slot] = state
        self.next_states[slot] = next_state
        self.actions[slot] = action
        self.rewards[slot] = reward
        self.terminated[slot] = terminated
        self._tree.update(slot, self._max_priority)

    def sample(self, batch_size: int, beta: float, rng: np.random.Generator) -> ReplaySample:
        """Draw ``batch_size`` transitions (with replacement), one per equal-mass segment."""
        if self._ring.count == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        if batch_size < 1 or beta < 0:
            raise ValueError(f"need batch_size >= 1 and beta >= 0, got {batch_size}, {beta}")
        total = self._tree.total
        segment = total / batch_size
        prefix = (np.arange(batch_size) + rng.random(batch_size)) * segment
        indices = self._tree.find(np.minimum(prefix, np.nextafter(total, 0.0)))
        probs = self._tree.get(indices) / total
        min_prob = self.priorities.min() / total
        weights = (probs / min_prob) ** -beta  # == (N P(i))^-beta / (N P_min)^-beta
        return ReplaySample(
            states=self.states[indices],
            actions=self.actions[indices],
            rewards=self.rewards[indices],
            next_states=self.next_states[indices],
            terminated=self.terminated[indices],
            weights=weights.astype(np.float32),
            indices=indices.astype(np.int64),
        )

    def update_priorities(self, indices: np.ndarray, td_errors: np.ndarray) -> None:
        """Set ``p_i = (|delta_i| + eps) ** alpha`` for the sampled ``indices``."""
        indices = np.asarray(indices, dtype=np.int64)
        td = np.abs(np.asarray(td_errors, dtype=np.float64))
        if indices.shape != td.shape:
            raise ValueError(f"{indices.shape[0]} indices but {td.shape} TD errors")
        if indices.size and (indices.min() < 0 or indices.max() >= self._ring.count):
            raise IndexError(f"priority index out of range 0..{self._ring.count - 1}")
        if not np.isfinite(td).all():
            raise ValueError("TD errors must be finite")
        priorities = (td + self.eps) ** self.alpha
        self._tree.update(indices, priorities)
        if priorities.size:
            self._max_priority = max(self._max_priority, float(priorities.max()))

    def state_dict(self) -> dict[str, object]:
        """The stored transitions and priorities as tensors (a checkpoint loads it with weights_only)."""
        n = self._ring.count
        return {
            "states": torch.from_numpy(self.states[:n].copy()),
            "next_states": torch.from_numpy(self.next_states[:n].copy()),
            "actions": torch.from_numpy(self.actions[:n].copy()),
            "rewards": torch.from_numpy(self.rewards[:n].copy()),
            "terminated": torch.from_numpy(self.terminated[:n].copy()),
            "priorities": torch.from_numpy(self.priorities.copy()),
            "max_priority": self._max_priority,
            "next": self._ring.next,
        }

    def load_state_dict(self, state: dict[str, object]) -> None:
        """Restore what :meth:`state_dict` saved, into a buffer of the same capacity and state size."""
        n = int(state["priorities"].shape[0])
        if n > self.capacity or tuple(state["states"].shape[1:]) != (self.state_dim,):
            raise ValueError(
                f"replay state of {n} x {tuple(state['states'].shape[1:])} does not fit "
                f"capacity {self.capacity} x ({self.state_dim},)"
            )
        for name in ("states", "next_states", "actions", "rewards", "terminated"):
            getattr(self, name)[:n] = state[name].numpy()
        self._tree = SumTree(self.capacity)
        self._tree.update(np.arange(n), state["priorities"].numpy())
        self._ring.restore(n, int(state["next"]))
        self._max_priority = float(state["max_priority"])


class TargetMixReplay:
    """LOPA's replay: a main prioritized buffer and a small one of the transitions that reach the target.

    Every transition goes to the main buffer; one that reaches the target also goes to the
    target buffer (Table II's "batch size of target experiences", see :mod:`lopa.train.config`).
    :meth:`sample` draws ``n_target`` of a batch from the target buffer (fewer while it holds
    fewer) and the rest from the main one; :meth:`update_priorities` writes a batch's TD
    errors back to whichever buffer each transition came from. A sample's ``indices`` below
    the main capacity are main-buffer slots, the others are target-buffer slots offset by it.
    """

    def __init__(self, capacity: int, target_capacity: int, state_dim: int, alpha: float = 0.6) -> None:
        self.main = PrioritizedReplayBuffer(capacity, state_dim, alpha=alpha)
        self.target = PrioritizedReplayBuffer(target_capacity, state_dim, alpha=alpha)

    def __len__(self) -> int:
        return len(self.main)

    def add(
        self, state: np.ndarray, action: int, reward: float, next_state: np.ndarray, terminated: bool
    ) -> None:
        self.main.add(state, action, reward, next_state, terminated)
        if terminated:
            self.target.add(state, action, reward, next_state, True)

    def sample(self, batch_size: int, n_target: int, beta: float, rng: np.random.Generator) -> ReplaySample:
        """``batch_size`` transitions, ``min(n_target, len(target buffer))`` of them reaching the target."""
        k = min(n_target, len(self.target))
        parts = [self.main.sample(batch_size - k, beta, rng)]
        if k:
            goal = self.target.sample(k, beta, rng)
            parts.append(dataclasses.replace(goal, indices=goal.indices + self.main.capacity))
        return ReplaySample(
            **{
                f.name: np.concatenate([getattr(p, f.name) for p in parts])
                for f in dataclasses.fields(ReplaySample)
            }
        )

    def update_priorities(self, sample: ReplaySample, td_errors: np.ndarray) -> None:
        """Give each sampled transition the priority of its new TD error, in its own buffer."""
        td_errors = np.asarray(td_errors)
        in_main = sample.indices < self.main.capacity
        self.main.update_priorities(sample.indices[in_main], td_errors[in_main])
        self.target.update_priorities(sample.indices[~in_main] - self.main.capacity, td_errors[~in_main])

    def state_dict(self) -> dict[str, object]:
        return {"main": self.main.state_dict(), "target": self.target.state_dict()}

    def load_state_dict(self, state: dict[str, object]) -> None:
        self.main.load_state_dict(state["main"])
        self.target.load_state_dict(state["target"])
