"""LOPA's dual-channel dueling Q-network (paper section III.A.2).

Global channel, input ``(B, 3, 100, 100)``:
    conv 8 @ 3x3 -> ReLU -> max-pool 2x2 stride 3 -> conv 16 @ 3x3 -> ReLU
    (100 -> 98 -> 33 -> 31: 16 * 31 * 31 = 15376 features)
Local channel, input ``(B, 1, 20, 20)``:
    conv 4 @ 3x3 -> ReLU -> conv 10 @ 3x3 -> ReLU
    (20 -> 18 -> 16: 10 * 16 * 16 = 2560 features)
Both flattened and concatenated (17936 features), then a dueling head (Wang et al. 2016):
    advantage: linear 128 -> ReLU -> linear 8;   value: linear 128 -> ReLU -> linear 1;
    ``Q = V + A - mean(A)``.

The three blocks, :func:`global_channel`, :func:`local_channel` and the dueling head
(:func:`dueling_branches`, :func:`dueling_q`), are defined here once; the ``dqn`` and ``ldqn``
baselines of :mod:`lopa.model.baselines` are built from the same blocks.

The paper does not state the convolutions' padding or stride; they are "valid" (no padding,
stride 1), the layers as written. Sizes are constructor arguments (paper defaults) so small
networks can be tested; the flattened feature count is computed from them.

Two implementation choices make a training step about twice as fast on CPU (batch 128,
forward + backward + Adam, 2 threads: ~155 ms -> ~80 ms) without changing the function:

* the global channel applies the max-pool BEFORE the first ReLU. ReLU is monotone, so
  ``maxpool(relu(x)) == relu(maxpool(x))`` exactly (values and gradients), and the ReLU and
  its backward then run on a tensor 9x smaller (33x33 instead of 98x98 per channel);
* the convolutions run in ``channels_last`` memory format (weights converted at construction,
  the global view converted in ``forward``), which oneDNN's CPU kernels prefer.
"""

from __future__ import annotations

import torch
from torch import nn

GLOBAL_CHANNELS = (8, 16)
LOCAL_CHANNELS = (4, 10)
HIDDEN = 128
POOL_SIZE, POOL_STRIDE = 2, 3


def _valid(size: int, kernel: int = 3, stride: int = 1) -> int:
    """Output length of a valid (unpadded) convolution or pooling along one axis."""
    return (size - kernel) // stride + 1


def global_features(global_size: int) -> int:
    """Flattened feature count of the global channel for a ``global_size`` square view."""
    side = _valid(_valid(_valid(global_size), POOL_SIZE, POOL_STRIDE))
    return GLOBAL_CHANNELS[1] * side * side


def local_features(local_size: int) -> int:
    """Flattened feature count of the local channel for a ``local_size`` square view."""
    side = _valid(_valid(local_size))
    return LOCAL_CHANNELS[1] * side * side


def global_channel(in_channels: int = 3) -> nn.Sequential:
    """The global channel: conv 8 @ 3x3, max-pool 2 stride 3, ReLU, conv 16 @ 3x3, ReLU, flatten.

    The pool comes before the first ReLU (same function, see the module docstring). Layer
    indices 0 and 3 hold the weights, as the shipped weights expect.
    """
    return nn.Sequential(
        nn.Conv2d(in_channels, GLOBAL_CHANNELS[0], 3),
        nn.MaxPool2d(POOL_SIZE, stride=POOL_STRIDE),
        nn.ReLU(),
        nn.Conv2d(GLOBAL_CHANNELS[0], GLOBAL_CHANNELS[1], 3),
        nn.ReLU(),
        nn.Flatten(),
    )


def local_channel() -> nn.Sequential:
    """The local channel: conv 4 @ 3x3, ReLU, conv 10 @ 3x3, ReLU, flatten (no pooling)."""
    return nn.Sequential(
        nn.Conv2d(1, LOCAL_CHANNELS[0], 3),
        nn.ReLU(),
        nn.Conv2d(LOCAL_CHANNELS[0], LOCAL_CHANNELS[1], 3),
        nn.ReLU(),
        nn.Flatten(),
    )


def dueling_branches(features: int, n_actions: int) -> tuple[nn.Sequential, nn.Sequential]:
    """The dueling head's branches (Wang et al. 2016) on ``features`` inputs: advantage (linear 128,
    ReLU, linear ``n_actions``) and value (linear 128, ReLU, linear 1).

    A network keeps them as its ``advantage`` and ``value`` attributes, the names the shipped
    weights use, and combines them with :func:`dueling_q`.
    """
    advantage = nn.Sequential(nn.Linear(features, HIDDEN), nn.ReLU(), nn.Linear(HIDDEN, n_actions))
    value = nn.Sequential(nn.Linear(features, HIDDEN), nn.ReLU(), nn.Linear(HIDDEN, 1))
    return advantage, value


def dueling_q(advantage: nn.Module, value: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """``Q = V + A - mean_a(A)`` of the features ``x``."""
    adv = advantage(x)
    return value(x) + adv - adv.mean(dim=1, keepdim=True)


class DualChannelQNetwork(nn.Module):
    """Q-values ``(B, n_actions)`` from a global view ``(B, 3, G, G)`` and a local view ``(B, 1, L, L)``.

    Arguments:
        global_size: side G of the global view (paper: 100).
        local_size: side L of the local view (paper: 20).
        n_actions: number of actions (the 8 moves of ``terrain.moves``).
    """

    def __init__(self, global_size: int = 100, local_size: int = 20, n_actions: int = 8) -> None:
        super().__init__()
        if global_features(global_size) <= 0 or local_features(local_size) <= 0:
            raise ValueError(f"views too small for the network: global {global_size}, local {local_size}")
        self.global_size = global_size
        self.local_size = local_size
        self.n_actions = n_actions
        self.global_channel = global_channel()
        self.local_channel = local_channel()
        self.features = global_features(global_size) + local_features(local_size)
        self.advantage, self.value = dueling_branches(self.features, n_actions)
        self.to(memory_format=torch.channels_last)

    def forward(self, global_view: torch.Tensor, local_view: torch.Tensor) -> torch.Tensor:
        """Q-values ``(B, n_actions)``; ``Q = V + A - mean_a(A)``."""
        expected_g = (3, self.global_size, self.global_size)
        expected_l = (1, self.local_size, self.local_size)
        if global_view.shape[1:] != expected_g or local_view.shape[1:] != expected_l:
            raise ValueError(
                f"DualChannelQNetwork expects views (B, {expected_g}) and (B, {expected_l}), "
                f"got {tuple(global_view.shape)} and {tuple(local_view.shape)}"
            )
        glob = self.global_channel(global_view.contiguous(memory_format=torch.channels_last))
        x = torch.cat([glob, self.local_channel(local_view)], dim=1)
        return dueling_q(self.advantage, self.value, x)
