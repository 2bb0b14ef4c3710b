"""The network of ``learned-astar``: a small fully convolutional U-Net that predicts TransPath's
correction factor of the cost model's lower bound, and the one function that writes its inputs.

TransPath (Kirilenko et al., AAAI 2023) learns, per cell, the correction factor
``cf = h_lb / h*`` of an admissible heuristic ``h_lb`` (here the run's cost model's consistent
lower bound, :func:`terrain.cost.cost_lower_bound`) against the exact cost-to-go ``h*``. Since
``h_lb <= h*``, ``cf`` lies in ``(0, 1]``, so the output is a sigmoid; the search then uses
``h = weight * h_lb / max(cf, CF_FLOOR)`` (:func:`learned_heuristic`).

Inputs (:func:`heuristic_inputs`, shared by training and planning so they cannot drift apart),
``N_INPUTS`` channels of the map's shape, every one defined on any map size:

====  ==========================================================================================
 0    terrain relative to the goal, in cells of height: ``(z - z_goal) / cell_size / 5``
 1    the goal, one-hot
 2    the no-go mask
 3    the lower bound in flat moves, compressed: ``log1p(h_lb / flat_move_cost)``
 4-11 passability of the 8 moves (action ids of :mod:`terrain.moves`) under the run's cost model
 12   row offset to the goal, ``tanh((goal_row - row) / OFFSET_SCALE)``
 13   column offset to the goal, likewise
====  ==========================================================================================

The lower bound and the offsets are squashed (``log1p``, ``tanh``) so that a map ten times
larger than the train maps gives values of the same range, not ten times larger ones.

The network (:class:`HeuristicUNet`): ``depth`` levels of two 3x3 convolutions with ReLU, a
2x2 max-pool between levels, a bottleneck of two dilated (2) convolutions, nearest-neighbour
up-sampling with skip connections back up, and a 1x1 convolution to one sigmoid channel. It is
fully convolutional: a map of any size is padded with zeros at its bottom and right to a
multiple of ``2 ** depth`` (the down-sampling) and the output cropped back. It computes in
``channels_last`` memory format, which oneDNN's CPU kernels prefer (a training step of width 12,
batch 8, on one loaded core: 1.49 s -> 0.87 s, measured); safetensors stores the weights
contiguous either way.

A map larger than a tile (:data:`TILE_SIDE`) is computed on tiles (:func:`query_cf`): each tile's
inputs are :func:`heuristic_inputs` of a window, the tile and a halo over the network's receptive
field (:attr:`HeuristicUNet.receptive_radius`) starting on the max-pools' grid, its passability
priced on that window alone, so the network's memory is a tile's whatever the map's size and its
output the whole-map pass's. Training reads whole (small) maps, the inputs it always had.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from terrain.cost import CostModel, PaperCost, cost_lower_bound
from terrain.maps import TerrainMap
from terrain.moves import Cell

N_INPUTS = 14
"""Input channels of :func:`heuristic_inputs` (module docstring)."""
HEIGHT_SCALE_CELLS = 5.0
"""Terrain relative to the goal is divided by this many cell sizes (a 200 m relief over 100 m
cells becomes 0.4: the inputs stay of order one)."""
OFFSET_SCALE = 50.0
"""Cells over which the ``tanh`` of an offset to the goal rises to 0.76."""
CF_FLOOR = 0.01
"""The least correction factor the search divides by: ``h <= 100 h_lb``."""
TILE_SIDE = 512
"""Side of the tiles :func:`query_cf` computes a map larger than one on (a multiple of the network's
``2 ** depth`` up to depth 9, rounded up for a deeper one; a window of 656 cells a side at depth 3,
whose halo is 72). Measured on the scaling study's 2000 x 2000 map with the shipped weights, one
thread, the machine loaded, from a process at 0.50 GB peak resident memory (map, lower bound,
network): tiles of 512 took 8.0 s and raised the peak to 0.77 GB, tiles of 1024 7.4 s and 1.06 GB,
the whole-map pass 8.4 s and 2.05 GB; the three ``cf`` were equal to the bit (the halo's extra
cells cost less than the whole map's activations lose to the caches)."""


def heuristic_inputs(
    terrain: TerrainMap,
    goal: Cell,
    model: CostModel | None = None,
    passable: np.ndarray | None = None,
    lower: np.ndarray | None = None,
    window: tuple[slice, slice] | None = None,
) -> np.ndarray:
    """The network's input for a query to ``goal`` on ``terrain``, shape ``(N_INPUTS, rows, cols)``
    float32 (module docstring). ``model``: the run's cost model (default the paper's);
    ``passable`` and ``lower``: its whole-map ``edge_costs(terrain).passable`` and its lower bound to
    ``goal`` when the caller has them (else computed here).

    ``window`` (row and column slices of the map, step 1): the inputs of those cells alone, equal to
    the whole map's inputs there; without ``passable`` the window's moves are priced by the model
    alone (:meth:`~terrain.cost.CostModel.edge_costs` of the window: moves leaving it to a cell of
    the map are priced as on the whole map), which is what bounds a tile's memory by the tile.
    """
    model = model or PaperCost()
    rows_at, cols_at = window or (slice(None), slice(None))
    if passable is None:
        passable = model.edge_costs(terrain, window).passable
    else:
        passable = passable[:, rows_at, cols_at]
    if lower is None:
        lower = cost_lower_bound(terrain, goal, model)
    row_ids = np.arange(terrain.shape[0], dtype=np.float64)[rows_at]
    col_ids = np.arange(terrain.shape[1], dtype=np.float64)[cols_at]
    out = np.empty((N_INPUTS, row_ids.size, col_ids.size), dtype=np.float32)
    z = terrain.elevation
    out[0] = (z[rows_at, cols_at] - z[goal]) / (HEIGHT_SCALE_CELLS * terrain.cell_size)
    out[1] = (row_ids == goal[0])[:, None] & (col_ids == goal[1])[None, :]
    out[2] = terrain.nogo[rows_at, cols_at] if terrain.nogo is not None else 0.0
    out[3] = np.log1p(lower[rows_at, cols_at] / model.flat_move_cost(terrain.cell_size))
    out[4:12] = passable
    out[12] = np.tanh((goal[0] - row_ids)[:, None] / OFFSET_SCALE)
    out[13] = np.tanh((goal[1] - col_ids)[None, :] / OFFSET_SCALE)
    return out


def learned_heuristic(lower: np.ndarray, cf: np.ndarray, weight: float = 1.0) -> np.ndarray:
    """The search's heuristic ``weight * h_lb / max(cf, CF_FLOOR)``, the shape of ``lower``, computed
    :data:`TILE_SIDE` rows at a time (no map-sized temporaries beside the result)."""
    heuristic = np.empty(lower.shape)
    for top in range(0, lower.shape[0], TILE_SIDE):
        rows = slice(top, top + TILE_SIDE)
        heuristic[rows] = weight * lower[rows] / np.maximum(cf[rows], CF_FLOOR)
    return heuristic


def _block(in_channels: int, out_channels: int, dilation: int = 1) -> nn.Sequential:
    """Two 3x3 convolutions with ReLU that keep the spatial size (``dilation`` widens their reach)."""
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, 3, padding=dilation, dilation=dilation),
        nn.ReLU(inplace=True),
        nn.Conv2d(out_channels, out_channels, 3, padding=dilation, dilation=dilation),
        nn.ReLU(inplace=True),
    )


class HeuristicUNet(nn.Module):
    """Per-cell correction factor ``cf`` in (0, 1) from :func:`heuristic_inputs` (module docstring).

    Arguments:
        in_channels: input channels (``N_INPUTS``).
        width: channels of the first level; level ``i`` has ``width * (i + 1)``.
        depth: down-samplings by 2 (the map is padded to a multiple of ``2 ** depth``).
        initial_cf: the output's value before training (its bias), near the train maps' mean cf.
    """

    def __init__(self, in_channels: int = N_INPUTS, width: int = 12, depth: int = 3, initial_cf: float = 0.9):
        super().__init__()
        if width < 1 or depth < 1:
            raise ValueError(f"HeuristicUNet: width and depth must be >= 1, got {width}, {depth}")
        self.depth = depth
        levels = [width * (i + 1) for i in range(depth + 1)]
        self.encoders = nn.ModuleList(
            _block(cin, cout) for cin, cout in zip([in_channels, *levels[:-2]], levels[:-1], strict=True)
        )
        self.bottleneck = _block(levels[-2], levels[-1], dilation=2)
        self.decoders = nn.ModuleList(
            _block(levels[i + 1] + levels[i], levels[i]) for i in reversed(range(depth))
        )
        self.pool = nn.MaxPool2d(2)
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        self.head = nn.Conv2d(levels[0], 1, 1)
        nn.init.constant_(self.head.bias, math.log(initial_cf / (1.0 - initial_cf)))
        self.to(memory_format=torch.channels_last)

    @property
    def multiple(self) -> int:
        """The side lengths the network computes on: a map is padded to a multiple of this."""
        return 2**self.depth

    @property
    def receptive_radius(self) -> int:
        """How far (cells, along a row or a column) an input cell can change the output: the two 3x3
        convolutions of each encoder and decoder level ``i`` reach ``2 * 2**i`` cells each way, its
        2x2 max-pool with the nearest-neighbour up-sampling back ``2**i`` more, and the bottleneck's
        two dilated convolutions ``4 * 2**depth``: ``5 * (2**depth - 1) + 4 * 2**depth`` in all (67
        at depth 3; ``tests/test_learned_astar.py`` measures it by perturbing one cell)."""
        return 5 * (self.multiple - 1) + 4 * self.multiple

    @property
    def halo(self) -> int:
        """The margin a tile's inputs need around it for the tile's output to be the whole map's
        (:func:`query_cf`): :attr:`receptive_radius` rounded up to a multiple of :attr:`multiple`, so
        that a tile's window starts on the max-pools' grid."""
        return -(-self.receptive_radius // self.multiple) * self.multiple

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``(B, in_channels, H, W)`` inputs -> ``(B, 1, H, W)`` correction factors, any ``H, W``."""
        height, width = x.shape[-2:]
        pad_h, pad_w = -height % self.multiple, -width % self.multiple
        x = nn.functional.pad(x, (0, pad_w, 0, pad_h)).contiguous(memory_format=torch.channels_last)
        skips = []
        for encoder in self.encoders:
            x = encoder(x)
            skips.append(x)
            x = self.pool(x)
        x = self.bottleneck(x)
        for decoder, skip in zip(self.decoders, reversed(skips), strict=True):
            x = decoder(torch.cat([self.up(x), skip], dim=1))
        return torch.sigmoid(self.head(x))[..., :height, :width]


def predict_cf(network: HeuristicUNet, inputs: np.ndarray) -> np.ndarray:
    """The network's correction factors for a batch of inputs ``(B, C, H, W)`` (or one ``(C, H, W)``),
    as float64 ``(B, H, W)`` (or ``(H, W)``), without gradients."""
    batch = torch.from_numpy(inputs[None] if inputs.ndim == 3 else inputs)
    network.eval()
    with torch.inference_mode():
        cf = network(batch)[:, 0].double().numpy()
    return cf[0] if inputs.ndim == 3 else cf


def query_cf(
    network: HeuristicUNet,
    terrain: TerrainMap,
    goal: Cell,
    model: CostModel,
    lower: np.ndarray,
    passable: np.ndarray | None = None,
    tile: int | None = None,
) -> np.ndarray:
    """The network's correction factors for the query to ``goal``, float64 ``(rows, cols)``.

    A map no larger than ``tile`` (default :data:`TILE_SIDE`, rounded up to a multiple of
    ``network.multiple`` for a network of more than 9 levels) a side is one pass over
    :func:`heuristic_inputs` of the whole map, as before tiling. A larger one is cut into tiles of
    ``tile`` cells a side (a multiple of ``network.multiple``,
    the tiles' origins multiples of ``tile``); each tile's inputs are those of its window, the tile
    with :attr:`HeuristicUNet.halo` cells around it within the map, whose start is on the
    max-pools' grid of the whole map, and the tile keeps the window's output at its own cells.
    Since the halo covers the network's receptive field, that output is the whole-map pass's, to
    float rounding (the convolutions' kernels may sum in another order on another size). The
    memory then grows with the tile, not the map, but for the map-sized ``lower`` and the result.

    ``lower``: the model's lower bound to ``goal`` (whole map); ``passable``: the whole map's
    passability when the caller priced it (a model without a kernel), else each window's moves
    are priced by the model (:func:`heuristic_inputs`).
    """
    if tile is None:
        tile = -(-TILE_SIDE // network.multiple) * network.multiple
    if tile < network.multiple or tile % network.multiple:
        raise ValueError(f"query_cf: tile must be a positive multiple of {network.multiple}, got {tile}")
    rows, cols = terrain.shape
    if rows <= tile and cols <= tile:
        return predict_cf(network, heuristic_inputs(terrain, goal, model, passable, lower))
    halo = network.halo
    cf = np.empty((rows, cols))
    for r0 in range(0, rows, tile):
        for c0 in range(0, cols, tile):
            top, left = max(r0 - halo, 0), max(c0 - halo, 0)
            window = (slice(top, min(r0 + tile + halo, rows)), slice(left, min(c0 + tile + halo, cols)))
            out = predict_cf(network, heuristic_inputs(terrain, goal, model, passable, lower, window))
            r1, c1 = min(r0 + tile, rows), min(c0 + tile, cols)
            cf[r0:r1, c0:c1] = out[r0 - top : r1 - top, c0 - left : c1 - left]
    return cf
