"""LOPA's Q values for one state at a time, fast: the same network, computed only where the view changes.

A greedy rollout asks the network about one state per step, so what counts is the latency of a
batch of one. Most of the global view is the zero canvas around the window, and the global
channel's features there are the same at every step, for every query: features of an all-zero
canvas, ``f0``. So, for each state:

* only the canvas crop whose features can differ from ``f0`` goes through the global channel:
  output cell ``(i, j)`` of its last convolution sees canvas rows ``3i .. 3i + 9`` (conv 3, pool 2
  stride 3, conv 3), so the rows and columns that meet the window, aligned to the pool's stride;
* the first layer of the dueling head (advantage and value branches fused into one 256-row
  matrix) is applied to ``f - f0`` on those cells only, plus the cached product with ``f0``;
* that product, and the local features' product with the same layer, are sums of weight rows
  taken only where ``f - f0`` (for the global features) or the local features are not zero
  (``embedding_bag`` with those values as weights): after the ReLUs most are zero (on a paper
  test query, 88% of the global and 61% of the local ones), and reading the head's weights is
  what a step costs, so this reads a fraction of them;
* the local channel and the rest of the head run as usual, with ``torch.inference_mode``.

(The crop arithmetic holds because the pooling windows, 2 wide at stride 3, do not overlap.)

The result equals :class:`lopa.network.DualChannelQNetwork`'s forward pass up to float rounding
(summation order); ``tests/test_inference.py`` checks it on random states. The weights are
read once, when the planner is built; nothing is cached between queries except what depends
on the weights alone.
"""

from __future__ import annotations

import numpy as np
import torch
from torch.nn import functional as F  # noqa: N812 (the usual name)

from lopa.agent import AgentSpec, LopaEncoder, MapTable
from lopa.attention import fill_global, fill_local, global_window
from lopa.evaluate import QFunction
from lopa.network import POOL_SIZE, POOL_STRIDE, DualChannelQNetwork


def q_function(spec: AgentSpec, network: torch.nn.Module) -> QFunction:
    """The fastest exact Q function of a trained network: :class:`FastLopaQ` for LOPA's views
    (``lopa``, ``lopa-wide``), otherwise the network's batched forward pass in inference mode."""
    network.eval()
    if isinstance(network, DualChannelQNetwork) and isinstance(spec.encoder, LopaEncoder):
        return FastLopaQ(network, spec.encoder.margin).q_values

    def batched(table: MapTable, states: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return network(*spec.encoder(table, states)).numpy()

    return batched


RECEPTIVE = 9
"""Output cell ``i`` of the global channel sees canvas rows ``3i .. 3i + RECEPTIVE``."""
STRIDED_FROM = 64 * 64
"""Crops of at least this many cells take the strided first convolution (see ``_global_features``)."""


class FastLopaQ:
    """Q values of single LOPA states, from a trained :class:`DualChannelQNetwork` (see the module doc)."""

    def __init__(self, network: DualChannelQNetwork, margin: int) -> None:
        network = network.eval()
        self.size, self.local_size, self.margin = network.global_size, network.local_size, margin
        g, loc = network.global_channel, network.local_channel
        with torch.inference_mode():
            # plain (NCHW) copies of the convolutions: one memory layout for the small crops
            self.g1 = (g[0].weight.detach().contiguous(), g[0].bias.detach().clone())
            self.g2 = (g[3].weight.detach().contiguous(), g[3].bias.detach().clone())
            self.l1 = (loc[0].weight.detach().contiguous(), loc[0].bias.detach().clone())
            self.l2 = (loc[2].weight.detach().contiguous(), loc[2].bias.detach().clone())
            f0 = self._global_features(torch.zeros(1, 3, self.size, self.size))  # (16, n, n)
            self.n = f0.shape[-1]
            first = torch.cat([network.advantage[0].weight, network.value[0].weight])  # (256, features)
            self.bias = torch.cat([network.advantage[0].bias, network.value[0].bias])
            n_global = f0.numel()
            # one row of 256 per global feature, in the network's flatten order (channel, i, j),
            # and the row numbers laid out as the features are
            self.w_global = first[:, :n_global].t().contiguous()
            self.global_rows = torch.arange(n_global).reshape(f0.shape)
            self.w_local = first[:, n_global:].t().contiguous()
            self.h0 = first[:, :n_global] @ f0.reshape(-1)
            self.f0 = f0
            self.hidden = network.advantage[0].out_features
            self.adv2 = (
                network.advantage[2].weight.detach().clone(),
                network.advantage[2].bias.detach().clone(),
            )
            self.val2 = (network.value[2].weight.detach().clone(), network.value[2].bias.detach().clone())
        self.canvas = np.zeros((3, self.size, self.size), dtype=np.float32)
        self.local_view = np.empty((1, 1, self.local_size, self.local_size), dtype=np.float32)
        self.canvas_t = torch.from_numpy(self.canvas)  # shares memory with the numpy canvas
        self.local_t = torch.from_numpy(self.local_view)

    def _global_features(self, canvas: torch.Tensor) -> torch.Tensor:
        """The global channel before its flatten, ``(16, n, n)``, of a ``(1, 3, H, W)`` canvas.

        On a large crop the first convolution is computed only where the pool reads it: the
        pool's 2 x 2 window at stride 3 is the maximum over the four offsets ``(a, b)`` in
        ``{0, 1}^2`` of the convolution taken at stride 3 from row ``a``, column ``b``. Four
        small convolutions in one batch do 4/9 of the work (about half the time on a 100 x 100
        canvas, measured); on a small crop the plain convolution and pool are quicker.
        """
        rows, cols = canvas.shape[2], canvas.shape[3]
        if rows * cols < STRIDED_FROM:
            x = F.max_pool2d(F.conv2d(canvas, *self.g1), POOL_SIZE, POOL_STRIDE)
        else:
            # pool outputs along an axis of length L: (L - 2 - POOL_SIZE) // POOL_STRIDE + 1, each made
            # by a stride-3 convolution from POOL_STRIDE times as many input rows
            h = POOL_STRIDE * ((rows - 2 - POOL_SIZE) // POOL_STRIDE + 1)
            w = POOL_STRIDE * ((cols - 2 - POOL_SIZE) // POOL_STRIDE + 1)
            shifted = torch.cat([canvas[:, :, a : a + h, b : b + w] for a in (0, 1) for b in (0, 1)])
            x = F.conv2d(shifted, *self.g1, stride=POOL_STRIDE).amax(dim=0, keepdim=True)
        return F.relu(F.conv2d(F.relu(x), *self.g2))[0]

    def q_values(self, table: MapTable, states: np.ndarray) -> np.ndarray:
        """Q values ``(B, 8)`` of compact states, one at a time: a :data:`lopa.evaluate.QFunction`."""
        nogo = table.nogo or [None] * len(table.elevations)
        return np.stack(
            [
                self(table.elevations[m], table.cell_sizes[m], (r, c), (tr, tc), nogo[m])
                for m, r, c, tr, tc in np.asarray(states, dtype=np.int64).tolist()
            ]
        )

    def _span(self, start: int, length: int) -> tuple[int, int]:
        """Output cells ``i0..i1`` whose receptive field meets canvas cells ``start .. start+length-1``."""
        i0 = max(0, -(-(start - RECEPTIVE) // POOL_STRIDE))
        i1 = min(self.n - 1, (start + length - 1) // POOL_STRIDE)
        return i0, i1

    def __call__(
        self,
        elevation: np.ndarray,
        cell_size: float,
        agent: tuple[int, int],
        target: tuple[int, int],
        nogo: np.ndarray | None,
    ) -> np.ndarray:
        """The 8 Q values of the agent at ``agent`` heading for ``target`` on this map."""
        win = global_window(elevation.shape, agent, target, self.size, self.margin)
        self.canvas.fill(0.0)
        fill_global(self.canvas, elevation, cell_size, agent, target, self.margin, nogo)
        fill_local(self.local_view[0], elevation, cell_size, agent, nogo)
        i0, i1 = self._span(win.top, win.h)
        j0, j1 = self._span(win.left, win.w)
        r0, c0 = POOL_STRIDE * i0, POOL_STRIDE * j0
        with torch.inference_mode():
            crop = self.canvas_t[
                None, :, r0 : POOL_STRIDE * i1 + RECEPTIVE + 1, c0 : POOL_STRIDE * j1 + RECEPTIVE + 1
            ]
            delta = self._global_features(crop) - self.f0[:, i0 : i1 + 1, j0 : j1 + 1]
            changed = delta != 0
            rows = self.global_rows[:, i0 : i1 + 1, j0 : j1 + 1][changed]
            hidden = self.h0 + _weighted_rows(self.w_global, rows, delta[changed])
            local = F.relu(F.conv2d(F.relu(F.conv2d(self.local_t, *self.l1)), *self.l2)).reshape(-1)
            active = torch.nonzero(local).squeeze(1)
            hidden = F.relu(hidden + _weighted_rows(self.w_local, active, local[active]) + self.bias)
            adv = F.linear(hidden[: self.hidden], *self.adv2)
            value = F.linear(hidden[self.hidden :], *self.val2)
            return (value + adv - adv.mean()).numpy()


_ONE_BAG = torch.zeros(1, dtype=torch.long)


def _weighted_rows(matrix: torch.Tensor, rows: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """``weights @ matrix[rows]`` without copying the rows out: one bag of ``embedding_bag``."""
    return F.embedding_bag(rows, matrix, _ONE_BAG, mode="sum", per_sample_weights=weights)[0]
