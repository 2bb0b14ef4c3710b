"""One move priced at a time, compiled (contract section 2.7): what lazy search and the oracle use.

:meth:`terrain.cost.CostModel.edge_costs` prices every move of a map at once, 8 float64 arrays of
the map's size per priced quantity; a search that reaches a few per cent of a 4000 x 4000 map pays
seconds and gigabytes for moves it never looks at. A built-in model therefore also says how to price
*one* move in compiled code (:meth:`~terrain.cost.CostModel.kernel`, a
:class:`~terrain.cost.MoveKernel`: a kind and its constants), and the compiled searches call
:func:`move_terms` on each move when they relax it and :func:`lower_bound` on each cell when they
first reach it.

The kernels repeat the vectorised ``price``, ``passable_slope`` and ``lower_bound`` operation by
operation (the same constants, the same order of additions and multiplications, ``math.hypot``
and ``math.atan2``, which call the same C library as numpy's ``hypot`` and ``arctan2``), so they
give the same numbers to the last bit; ``tests/test_kernels.py`` checks it on random moves, the
slope limit's edge included. Equal numbers are what keep the searches' paths and closed cells
those of whole-map pricing.

:class:`MapPricing` bundles what the compiled code needs for one map: the kernel and the map's
elevations and no-go mask, or, for a model without a kernel (a plug-in's), its whole-map
:class:`~terrain.cost.EdgeCosts` table (kind :data:`KIND_TABLE`), read by the same
:func:`step_cost`.

Numba caches compiled code per source file and checks only that file's time stamp: the search
core (:mod:`planners.search`) and the oracle (:mod:`terrain.graph`) compile these kernels into
their own cached code, so after editing this module delete the ``*.nbi`` and ``*.nbc`` files under
``planners/__pycache__`` and ``terrain/__pycache__`` (``tests/test_lazy_search.py`` fails on stale
code: it sets lazy search against the table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from terrain.cost import (
    KIND_PAPER,
    KIND_PASSAGE,
    KIND_PASSAGE_SLOPE,
    KIND_TABLE,
    CostModel,
    CostModelError,
    EdgeCosts,
    check_lower_bound,
    model_parameters,
)
from terrain.maps import TerrainMap
from terrain.moves import MOVE_ARRAY, MOVE_LENGTH_CELLS

SQRT2_MINUS_1 = np.sqrt(2.0) - 1.0
"""The octile distance's diagonal surplus, the same constant as :func:`terrain.cost.octile_and_climb`'s."""


SLOPE_MARGIN = 1e-9
"""Relative margin of the slope test's shortcut: a move whose ``|dh| / d_xy`` is this far inside
(outside) ``tan(max_slope)`` is passable (impassable) without ``atan2``. The angle's own rounding
is a few ulps (about 1e-16 relative), so the shortcut never decides a move ``atan2`` would decide
otherwise; only moves within the margin of the limit pay for ``atan2``."""


@numba.njit(cache=True)
def passable_slope(coef: np.ndarray, d_xy: float, dh: float) -> bool:
    """``abs(atan2(dh, d_xy)) <= max_slope``, as :meth:`terrain.cost.CostModel.passable_slope` decides
    it, with ``atan2`` (the dearest step of pricing a move) only near the limit (:data:`SLOPE_MARGIN`)."""
    limit = coef[1] * d_xy
    climb = abs(dh)
    if climb < limit * (1.0 - SLOPE_MARGIN):
        return True
    if climb > limit * (1.0 + SLOPE_MARGIN):
        return False
    return abs(math.atan2(dh, d_xy)) <= coef[0]


@numba.njit(cache=True)
def move_terms(
    kind: int, coef: np.ndarray, d_xy: float, dh: float, z_to: float
) -> tuple[float, float, float, bool]:
    """Energy term, 3-D distance, cost and passability (slope only) of one move of height change
    ``dh`` to a cell ``z_to`` metres high, as :meth:`terrain.cost.CostModel.move_terms` gives them
    for the kernel's model.

    ``coef[0]`` is the slope limit in radians and ``coef[1]`` its tangent; the paper kind's
    ``coef[2:6]`` are ``mass * g / 1000, mu, w_energy, w_distance``, the PASSAGE kind's ``coef[2]``
    its climb weight, the PASSAGE v1.0 kinds' ``coef[2:5]`` the map's ``weight / (h_max - h_min)``,
    ``h_min`` and the lower bound's price of a metre of net climb
    (:meth:`~terrain.cost.CostModel.map_kernel`).
    """
    distance = math.hypot(d_xy, dh)
    if kind == KIND_PAPER:
        energy = max(0.0, coef[2] * (coef[3] * d_xy + dh))
        cost = coef[4] * energy + coef[5] * distance
    elif kind == KIND_PASSAGE:
        energy = coef[2] * max(0.0, dh)
        cost = distance + energy
    elif kind == KIND_PASSAGE_SLOPE:
        energy = distance * (coef[2] * max(0.0, dh))
        cost = distance + energy
    else:  # KIND_PASSAGE_ELEVATION
        energy = distance * (coef[2] * (z_to - coef[3]))
        cost = distance + energy
    return energy, distance, cost, passable_slope(coef, d_xy, dh)


@numba.njit(cache=True)
def lower_bound(kind: int, coef: np.ndarray, octile: float, dz: float) -> float:
    """The model's consistent lower bound from a cell ``octile`` metres (octile horizontal distance)
    from the goal with the goal ``dz`` metres above it, as the model's ``lower_bound`` computes it."""
    if kind == KIND_PAPER:
        energy = max(0.0, coef[2] * (coef[3] * octile + dz))
        return coef[4] * energy + coef[5] * math.hypot(octile, dz)
    if kind == KIND_PASSAGE:
        return math.hypot(octile, dz) + coef[2] * max(0.0, dz)
    return math.hypot(octile, dz) + coef[4] * max(0.0, dz)  # the PASSAGE v1.0 kinds (map constants)


@numba.njit(cache=True)
def octile(cell_size: float, r: int, c: int, goal_r: int, goal_c: int) -> float:
    """Octile horizontal distance in metres from ``(r, c)`` to the goal, as
    :func:`terrain.cost.octile_and_climb` computes it."""
    dr = float(abs(r - goal_r))
    dc = float(abs(c - goal_c))
    return cell_size * (max(dr, dc) + SQRT2_MINUS_1 * min(dr, dc))


@numba.njit(cache=True)
def step_cost(pricing: tuple, a: int, r: int, c: int) -> float:
    """Cost of move ``a`` out of cell ``(r, c)``; ``inf`` when it leaves the map, enters a no-go
    cell or is too steep (as :meth:`terrain.cost.CostModel.edge_costs`'s ``cost[a, r, c]``).

    ``pricing`` is :attr:`MapPricing.args`.
    """
    kind, coef, table, z, nogo, d_xy, moves = pricing
    nr = r + moves[a, 0]
    nc = c + moves[a, 1]
    if nr < 0 or nc < 0 or nr >= z.shape[0] or nc >= z.shape[1]:
        return np.inf
    if kind == KIND_TABLE:
        return table[a, r, c]
    if nogo.shape[0] > 0 and nogo[nr, nc]:
        return np.inf
    _, _, cost, passable = move_terms(kind, coef, d_xy[a], z[nr, nc] - z[r, c], z[nr, nc])
    return cost if passable else np.inf


@dataclass(frozen=True)
class MapPricing:
    """How compiled code prices the moves of one map: lazily by the model's kernel, or from a table.

    Arguments:
        terrain: the map.
        kind: the model's :class:`~terrain.cost.MoveKernel` kind, or :data:`KIND_TABLE`.
        coef: the kernel's constants (empty for a table).
        table: the (8, rows, cols) priced costs for :data:`KIND_TABLE`, else a (8, 1, 1) placeholder.
    """

    terrain: TerrainMap
    kind: int
    coef: np.ndarray
    table: np.ndarray

    @property
    def lazy(self) -> bool:
        """Whether moves are priced when asked (a kernel), not read from a whole-map table."""
        return self.kind != KIND_TABLE

    @property
    def args(self) -> tuple:
        """The tuple :func:`step_cost` takes: kind, constants, table, elevation, no-go mask (a (0, 0)
        array when the map has none), the moves' horizontal lengths in metres and the moves."""
        nogo = self.terrain.nogo if self.terrain.nogo is not None else np.zeros((0, 0), dtype=np.bool_)
        d_xy = self.terrain.cell_size * MOVE_LENGTH_CELLS
        return (self.kind, self.coef, self.table, self.terrain.elevation, nogo, d_xy, MOVE_ARRAY)


def check_kernel_prices(model: CostModel, terrain: TerrainMap, kind: int, coef: np.ndarray) -> None:
    """What :func:`terrain.cost.check_prices` checks of a whole-map table, for a kernel that prices
    moves only when a search reaches them: a one-line :class:`~terrain.cost.CostModelError` when a
    passable move of ``terrain`` could cost something that is not a finite number >= 0 (``--cost
    mu=1e308`` makes every move infinite, which would pass as "no reachable goal").

    A kernel's cost is a sum of non-negative multiples of convex functions of the height change, so
    over a move length it is largest at the steepest passable climbs and descents and smallest at the
    energy term's kink; those moves, for the straight and the diagonal length, are priced here, into
    the map's highest cell (the dearest destination of the elevation kind). The elevations' span and
    lowest are the map's (:attr:`terrain.maps.TerrainMap.relief`, computed once per map), so a search
    on a large map does not pay a pass over it per call."""
    span = terrain.relief
    top = terrain.lowest + span
    for d_xy in terrain.cell_size * np.array([1.0, math.sqrt(2.0)]):
        steepest = min(span, d_xy * math.tan(min(coef[0], math.pi / 2 * (1 - 1e-12))))
        kink = -coef[3] * d_xy if kind == KIND_PAPER else 0.0
        for dh in (-steepest, max(-steepest, min(kink, steepest)), 0.0, steepest):
            _, _, cost, passable = move_terms(kind, coef, float(d_xy), float(dh), top)
            if passable and not 0.0 <= cost < math.inf:
                raise CostModelError(
                    f"cost model {model.name or type(model).__name__!r} ({model_parameters(model)}): "
                    f"passable moves of map {terrain.name or terrain.source!r} cost no finite number >= 0 "
                    f"(first: a move {d_xy:g} m across and {dh:+g} m up costs {cost!r})"
                )


def map_pricing(terrain: TerrainMap, model: CostModel, edges: EdgeCosts | None = None) -> MapPricing:
    """The pricing of ``terrain`` under ``model``: ``edges`` when given (priced already), else the
    model's kernel with the map folded in (:meth:`~terrain.cost.CostModel.map_kernel`; its prices
    checked on the map: :func:`check_kernel_prices`), else (a model without one) the whole map
    priced now."""
    kernel = model.map_kernel(terrain) if edges is None else None
    if kernel is not None:
        coef = np.array(kernel.coef, dtype=np.float64)
        check_kernel_prices(model, terrain, kernel.kind, coef)
        return MapPricing(terrain, kernel.kind, coef, np.zeros((8, 1, 1)))
    edges = edges if edges is not None else model.edge_costs(terrain)
    table = np.ascontiguousarray(edges.cost, dtype=np.float64)
    return MapPricing(terrain, KIND_TABLE, np.zeros(0), table)


@numba.njit(cache=True)
def _bounds_at(
    kind: int,
    coef: np.ndarray,
    cell_size: float,
    z: np.ndarray,
    goal_r: int,
    goal_c: int,
    rr: np.ndarray,
    cc: np.ndarray,
) -> np.ndarray:
    out = np.empty(rr.size)
    for k in range(rr.size):
        dz = z[goal_r, goal_c] - z[rr[k], cc[k]]
        out[k] = lower_bound(kind, coef, octile(cell_size, rr[k], cc[k], goal_r, goal_c), dz)
    return out


def lower_bound_at(
    terrain: TerrainMap, goal: tuple[int, int], model: CostModel, rows: np.ndarray, cols: np.ndarray
) -> np.ndarray:
    """``model.lower_bound(terrain, goal)[rows, cols]``, computed at those cells only when the model
    has a kernel (the same numbers), from the whole map's bound otherwise."""
    kernel = model.map_kernel(terrain)
    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    if kernel is None:
        return model.lower_bound(terrain, goal)[rows, cols]
    coef = np.array(kernel.coef, dtype=np.float64)
    z = terrain.elevation
    return _bounds_at(kernel.kind, coef, terrain.cell_size, z, int(goal[0]), int(goal[1]), rows, cols)


@numba.njit(cache=True)
def _bound_grid(
    kind: int, coef: np.ndarray, cell_size: float, z: np.ndarray, goal_r: int, goal_c: int
) -> np.ndarray:
    out = np.empty(z.shape)
    for r in range(z.shape[0]):
        for c in range(z.shape[1]):
            out[r, c] = lower_bound(
                kind, coef, octile(cell_size, r, c, goal_r, goal_c), z[goal_r, goal_c] - z[r, c]
            )
    return out


def lower_bound_map(terrain: TerrainMap, goal: tuple[int, int], model: CostModel) -> np.ndarray:
    """:func:`terrain.cost.cost_lower_bound` (checked as it checks it), computed cell by cell by the
    model's kernel when it has one: the same numbers without the vectorised bound's map-sized
    temporaries (four float64 arrays of the map at a time; 2 GB on an 8000 x 8000 map), which a
    planner that needs the whole map's bound (``learned-astar``) would otherwise hold at its peak."""
    kernel = model.map_kernel(terrain)
    if kernel is None:
        return check_lower_bound(model, terrain, model.lower_bound(terrain, goal))
    coef = np.array(kernel.coef, dtype=np.float64)
    bound = _bound_grid(kernel.kind, coef, terrain.cell_size, terrain.elevation, int(goal[0]), int(goal[1]))
    return check_lower_bound(model, terrain, bound)
