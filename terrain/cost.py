"""The cost model interface and the paper's model (contract section 2): where a move is priced.

A cost model (:class:`CostModel`) prices a move from its horizontal length and height change,
says which moves are too steep, and bounds the Cost to a goal from below. The default is the
paper's model (:class:`PaperCost`); for a move from cell ``u`` to neighbour ``v``::

    d_xy = cell_size * sqrt(dr^2 + dc^2)       horizontal length, m
    dh   = z[v] - z[u]                         height change, m
    phi  = atan2(dh, d_xy)                     slope of the move
    s    = sqrt(d_xy^2 + dh^2)                 3-D length, m     ("Distance")
    e    = max(0, mass*g*(mu*d_xy + dh))/1000  energy, kJ        ("Energy")
    cost = w_energy * e + w_distance * s
    impassable when |phi| > max_slope, or when v is a no-go cell

Other models and the registry of named ones are in :mod:`terrain.cost_models`. Every planner,
the environment and the evaluator price through the chosen model: the planners take
:meth:`CostModel.edge_costs` (all moves of a grid at once), the evaluator takes
:func:`path_metrics`, and every reported path goes through :func:`validate_path`.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import ClassVar

import numpy as np

from terrain.maps import TerrainMap
from terrain.moves import MOVE_LENGTH_CELLS, MOVES, Cell
from terrain.plumbing.errors import InvalidPathError, LopaBenchError


class CostModelError(LopaBenchError):
    """A cost model cannot be built: unknown name, unknown parameter or a value out of range."""


KIND_TABLE, KIND_PAPER, KIND_PASSAGE, KIND_PASSAGE_SLOPE, KIND_PASSAGE_ELEVATION = -1, 0, 1, 2, 3
"""The kinds of :class:`MoveKernel` the compiled code knows (:mod:`terrain.kernels`): a whole-map
table (no kernel), the paper model's form, PASSAGE's climb-weighted distance, and PASSAGE v1.0's
relief-normalised slope-uphill and elevation objectives."""


@dataclass(frozen=True)
class MoveKernel:
    """How compiled code prices one move of a model (:mod:`terrain.kernels`): its kind and constants.

    ``coef[0]`` is the slope limit in radians, ``coef[1]`` its tangent; the rest is the kind's (see
    :func:`terrain.kernels.move_terms`). The kernel gives the numbers of the model's vectorised
    :meth:`CostModel.price`, :meth:`~CostModel.passable_slope` and :meth:`~CostModel.lower_bound`
    to the last bit.
    """

    kind: int
    coef: tuple[float, ...]


@dataclass(frozen=True, kw_only=True)
class CostModel(abc.ABC):
    """The interface every cost model implements (contract section 2).

    A model prices a move from its horizontal length ``d_xy``, height change ``dh`` and 3-D
    length (:meth:`price`, behind :meth:`move_terms`), says which moves are too steep, and gives
    a consistent lower bound of the Cost to a goal (:meth:`lower_bound`), which A* needs to stay
    exact and the environment's reward shaping needs to never reward a move. Grids (:meth:`edge_costs`) and
    paths (:func:`path_metrics`) are priced from :meth:`move_terms`; no-go cells and the map's
    edge are handled here, the same for every model.

    A model is a frozen dataclass: its fields other than ``name`` are its parameters (each with
    ``metadata={"doc": ...}``, what ``bench.run --describe-cost`` prints), and ``asdict(model)``
    is the record that ``meta.json`` and every row's fingerprint hold. Register a model with
    :func:`terrain.cost_models.register_cost_model`.

    Arguments:
        name: the registry name it was built under (recorded with its parameters).
        max_slope_deg: moves steeper than this (up or down) are impassable, degrees.
    """

    name: str = ""
    max_slope_deg: float = field(
        default=30.0, metadata={"doc": "moves steeper than this are impassable, degrees"}
    )

    map_dependent: ClassVar[bool] = False
    """Whether the prices depend on the map (its elevation range, a move's destination height):
    :meth:`move_terms` then needs ``terrain`` and ``z_to``, and :meth:`edge_costs` builds ``z_to``."""

    def __post_init__(self) -> None:
        if not 0.0 < self.max_slope_deg <= 90.0:
            self.reject("max_slope_deg", "must be in (0, 90]")

    def reject(self, parameter: str, requirement: str) -> None:
        """Raise the one-line :class:`CostModelError` of a parameter value out of range."""
        value = getattr(self, parameter)
        raise CostModelError(f"cost model {self.name!r}: {parameter} {requirement}, got {value!r}")

    @property
    def max_slope_rad(self) -> float:
        return math.radians(self.max_slope_deg)

    @property
    def slope_coef(self) -> tuple[float, float]:
        """The slope limit as every :class:`MoveKernel` starts: in radians, and its tangent."""
        return (self.max_slope_rad, math.tan(self.max_slope_rad))

    def passable_slope(self, d_xy: np.ndarray, dh: np.ndarray) -> np.ndarray:
        """Whether each move is no steeper than ``max_slope_deg``, elementwise."""
        return np.abs(np.arctan2(dh, d_xy)) <= self.max_slope_rad

    def move_terms(
        self,
        d_xy: np.ndarray | float,
        dh: np.ndarray | float,
        *,
        terrain: TerrainMap | None = None,
        z_to: np.ndarray | float | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Energy term, 3-D distance (m), cost and passability of moves, elementwise.

        ``d_xy`` and ``dh`` broadcast against each other; so do the results. The energy term
        is what the metrics report as ``energy_kj`` (kJ for the paper model). ``terrain`` (the map
        the moves are on) and ``z_to`` (the height of each move's destination) are what a model whose
        prices depend on the map needs (:attr:`map_dependent`); every caller that has them passes them.
        """
        d_xy = np.asarray(d_xy, dtype=np.float64)
        dh = np.asarray(dh, dtype=np.float64)
        distance = np.hypot(d_xy, dh)
        energy, cost = self.price(d_xy, dh, distance)
        return energy, distance, cost, self.passable_slope(d_xy, dh)

    @abc.abstractmethod
    def price(self, d_xy: np.ndarray, dh: np.ndarray, distance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The energy term and the cost of moves of horizontal length ``d_xy``, height change ``dh``
        and 3-D length ``distance`` (arrays that broadcast), elementwise."""

    @abc.abstractmethod
    def lower_bound(self, terrain: TerrainMap, goal: Cell) -> np.ndarray:
        """A consistent lower bound of the optimal Cost from every cell to ``goal``, shape (rows, cols).

        Consistent: ``h(u) <= cost(u, v) + h(v)`` for every passable move and ``h(goal) = 0``.
        """

    def flat_move_cost(self, cell_size: float) -> float:
        """Cost of one straight move on flat ground: the unit of the reward scale and of regret."""
        return float(self.move_terms(cell_size, 0.0)[2])

    def kernel(self) -> MoveKernel | None:
        """The compiled per-move pricing of this model, or ``None`` (the default: a plug-in model).

        With a kernel, the grid planners and the exact optimum price a move only when their search
        relaxes it; without one they price the whole map first (:meth:`edge_costs`), as before.
        """
        return None

    def map_kernel(self, terrain: TerrainMap) -> MoveKernel | None:
        """:meth:`kernel` with what it needs of ``terrain`` folded into its constants, once per map
        (:func:`terrain.kernels.map_pricing`); the default (a model whose prices ignore the map) is
        :meth:`kernel` itself."""
        return self.kernel()

    def inherits(self, owner: type[CostModel]) -> bool:
        """Whether this model prices exactly as ``owner`` does: a subclass that overrides any of the
        pricing methods (a plug-in deriving from a built-in) must not use ``owner``'s kernel."""
        names = ("price", "move_terms", "passable_slope", "lower_bound", "map_kernel")
        return all(getattr(type(self), name) is getattr(owner, name) for name in names)

    def edge_costs(self, terrain: TerrainMap, window: tuple[slice, slice] | None = None) -> EdgeCosts:
        """Price every move of the grid at once, or every move out of the cells of ``window``.

        Returns arrays of shape ``(8, rows, cols)``: entry ``[a, r, c]`` is the move
        ``a`` (see :mod:`terrain.moves`) out of cell ``(r, c)``. A move that leaves the
        map, is too steep or enters a no-go cell is marked not passable and its cost is ``inf``;
        this is how every planner, the environment and the exact optimum honour the mask.

        ``window`` (row and column slices of the map, step 1) prices only the moves out of its cells,
        to anywhere on the map: the arrays are the window's shape and equal the whole map's
        arrays there (``learned-astar`` reads a tile's passability so, not the whole map's).
        """
        z = terrain.elevation
        rows, cols = z.shape
        window = window or (slice(None), slice(None))
        (r0, r1, _), (c0, c1, _) = window[0].indices(rows), window[1].indices(cols)
        shape = (len(MOVES), max(r1 - r0, 0), max(c1 - c0, 0))
        dh = np.zeros(shape)
        z_to = np.zeros(shape) if self.map_dependent else None
        inside = np.zeros(shape, dtype=bool)
        nogo = terrain.nogo
        for a, (dr, dc) in enumerate(MOVES):
            src_r = slice(max(r0, -dr), min(r1, rows - dr))
            src_c = slice(max(c0, -dc), min(c1, cols - dc))
            dst_r = slice(src_r.start + dr, src_r.stop + dr)
            dst_c = slice(src_c.start + dc, src_c.stop + dc)
            out = (a, slice(src_r.start - r0, src_r.stop - r0), slice(src_c.start - c0, src_c.stop - c0))
            dh[out] = z[dst_r, dst_c] - z[src_r, src_c]
            if z_to is not None:
                z_to[out] = z[dst_r, dst_c]
            inside[out] = True if nogo is None else ~nogo[dst_r, dst_c]
        d_xy = (terrain.cell_size * MOVE_LENGTH_CELLS)[:, None, None]
        energy, distance, cost, passable = self.move_terms(d_xy, dh, terrain=terrain, z_to=z_to)
        passable &= inside
        cost = np.where(passable, cost, np.inf)
        check_prices(self, terrain, cost, passable, (r0, c0))
        return EdgeCosts(energy=energy, distance=distance, cost=cost, passable=passable)


def check_prices(
    model: CostModel, terrain: TerrainMap, cost: np.ndarray, passable: np.ndarray, origin: Cell = (0, 0)
) -> None:
    """Raise a one-line :class:`CostModelError` naming ``model`` when a passable move of ``terrain``
    (``cost`` and ``passable`` as :meth:`CostModel.edge_costs` gives them, of the window whose first
    cell is the map's ``origin``) costs something that is not a finite number >= 0: a negative cost
    makes the exact optimum's search unbounded, an infinite or NaN one hides a reachable goal, and
    either would pass as a silent wrong result."""
    bad = passable & ~((cost >= 0) & (cost < np.inf))  # NaN fails both comparisons
    if bad.any():
        a, r, c = (int(i) for i in np.argwhere(bad)[0])
        value = float(cost[a, r, c])
        r, c = r + origin[0], c + origin[1]
        raise CostModelError(
            f"cost model {model.name or type(model).__name__!r} ({model_parameters(model)}): "
            f"{int(bad.sum())} passable moves of map {terrain.name or terrain.source!r} cost no finite "
            "number >= 0 "
            f"(first: move {MOVES[a]} out of cell ({r}, {c}) costs {value!r})"
        )


def check_lower_bound(model: CostModel, terrain: TerrainMap, bound: object) -> np.ndarray:
    """``bound`` (``model``'s lower bound on ``terrain``) as an array, or a one-line
    :class:`CostModelError` naming the model when it is not of the map's shape or not finite
    everywhere: A* and the environment's shaping would use it unseen."""
    name = model.name or type(model).__name__
    array = np.asarray(bound)
    if array.shape != terrain.shape or array.dtype.kind not in "iuf":
        raise CostModelError(
            f"cost model {name!r}: lower_bound gave {array.dtype} of shape {array.shape}, "
            f"not numbers of the map's shape {terrain.shape}"
        )
    if not np.isfinite(array).all():
        r, c = (int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise CostModelError(
            f"cost model {name!r}: lower_bound is {float(array[r, c])!r} at cell ({r}, {c}) of map "
            f"{terrain.name or terrain.source!r}, not a finite number"
        )
    return array


def model_parameters(model: CostModel) -> str:
    """The model's parameters as ``key=value, ...``, for messages."""
    return ", ".join(f"{f.name}={getattr(model, f.name)!r}" for f in fields(model) if f.name != "name")


def octile_and_climb(terrain: TerrainMap, goal: Cell) -> tuple[np.ndarray, np.ndarray]:
    """For every cell: the octile (8-connected) horizontal distance to ``goal`` in metres, and
    the goal's height minus the cell's. The two numbers every lower bound here is built from."""
    rows, cols = terrain.shape
    dr = np.abs(np.arange(rows)[:, None] - goal[0]).astype(np.float64)
    dc = np.abs(np.arange(cols)[None, :] - goal[1]).astype(np.float64)
    octile = terrain.cell_size * (np.maximum(dr, dc) + (np.sqrt(2.0) - 1.0) * np.minimum(dr, dc))
    return octile, terrain.elevation[goal] - terrain.elevation


def _doc(text: str) -> dict[str, str]:
    return {"doc": text}


@dataclass(frozen=True, kw_only=True)
class PaperCost(CostModel):
    """The paper's model, the contract's default: weighted slope energy plus 3-D distance.

    Arguments:
        mass: vehicle mass, kg.
        g: gravity, m/s^2.
        mu: rolling-resistance coefficient.
        w_energy: weight of energy (kJ) in the objective.
        w_distance: weight of 3-D distance (m) in the objective.
    """

    name: str = "paper"
    mass: float = field(default=1000.0, metadata=_doc("vehicle mass, kg"))
    g: float = field(default=9.81, metadata=_doc("gravity, m/s^2"))
    mu: float = field(default=0.1, metadata=_doc("rolling-resistance coefficient"))
    w_energy: float = field(default=1.0, metadata=_doc("weight of energy (kJ) in the cost"))
    w_distance: float = field(default=1.0, metadata=_doc("weight of 3-D distance (m) in the cost"))

    def __post_init__(self) -> None:
        super().__post_init__()
        for parameter in ("mass", "g"):
            if not getattr(self, parameter) > 0:
                self.reject(parameter, "must be > 0")
        for parameter in ("mu", "w_energy", "w_distance"):
            if not getattr(self, parameter) >= 0:
                self.reject(parameter, "must be >= 0")
        if self.w_energy == 0 and self.w_distance == 0:
            self.reject("w_distance", "and w_energy must not both be 0")

    @property
    def weight_kn(self) -> float:
        """``mass * g / 1000``: the energy in kJ per metre of climb."""
        return self.mass * self.g / 1000.0

    def price(self, d_xy: np.ndarray, dh: np.ndarray, distance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Energy (kJ) and ``w_energy * energy + w_distance * distance``."""
        energy = np.maximum(0.0, self.weight_kn * (self.mu * d_xy + dh))
        return energy, self.w_energy * energy + self.w_distance * distance

    def flat_move_cost(self, cell_size: float) -> float:
        return cell_size * (self.w_distance + self.w_energy * self.weight_kn * self.mu)

    def kernel(self) -> MoveKernel | None:
        """The paper kind: the slope limit, ``mass * g / 1000``, ``mu``, ``w_energy``, ``w_distance``."""
        if not self.inherits(PaperCost):
            return None
        coef = (*self.slope_coef, self.weight_kn, self.mu, self.w_energy, self.w_distance)
        return MoveKernel(KIND_PAPER, coef)

    def lower_bound(self, terrain: TerrainMap, goal: Cell) -> np.ndarray:
        """With ``L`` the octile horizontal distance to the goal and ``dz`` the goal's height
        minus the cell's, any path to the goal has::

            Distance >= sqrt(L^2 + dz^2)                  (Minkowski: sum of 2-D norms)
            Energy   >= max(0, mass*g*(mu*L + dz)) / 1000  (sum of max(0, x) >= max(0, sum x))

        Both terms satisfy the triangle inequality move by move, so the bound is consistent.
        """
        octile, dz = octile_and_climb(terrain, goal)
        energy = np.maximum(0.0, self.weight_kn * (self.mu * octile + dz))
        return self.w_energy * energy + self.w_distance * np.hypot(octile, dz)


@dataclass(frozen=True)
class EdgeCosts:
    """All moves of a grid, priced; each array has shape ``(8, rows, cols)``.

    ``cost`` is ``inf`` where ``passable`` is False (off the map, too steep or into a no-go cell);
    ``energy`` and ``distance`` there are meaningless and must not be used.
    """

    energy: np.ndarray
    distance: np.ndarray
    cost: np.ndarray
    passable: np.ndarray


@dataclass(frozen=True)
class PathMetrics:
    """The contract's path metrics: ``sum = energy_kj + distance_m``; ``cost`` is the weighted objective."""

    energy_kj: float
    distance_m: float
    sum: float
    cost: float
    steps: int


def path_metrics(terrain: TerrainMap, path: Sequence[Cell], model: CostModel | None = None) -> PathMetrics:
    """Energy, Distance, Sum and Cost of a path, move by move.

    The path is not validated here beyond being inside the map: call
    :func:`validate_path` first for anything that is reported.
    """
    model = model or PaperCost()
    cells = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    if len(cells) < 2:
        return PathMetrics(0.0, 0.0, 0.0, 0.0, 0)
    z = terrain.elevation[cells[:, 0], cells[:, 1]]
    steps = np.diff(cells, axis=0)
    d_xy = terrain.cell_size * np.hypot(steps[:, 0], steps[:, 1])
    energy, distance, cost, _ = model.move_terms(d_xy, np.diff(z), terrain=terrain, z_to=z[1:])
    e, s = float(energy.sum()), float(distance.sum())
    return PathMetrics(e, s, e + s, float(cost.sum()), len(steps))


def validate_path(
    terrain: TerrainMap,
    path: Sequence[Cell],
    start: Cell,
    goal: Cell,
    model: CostModel | None = None,
) -> None:
    """The contract's validator: raise :class:`InvalidPathError` unless ``path`` is a valid path.

    Valid: a non-empty list of cells, first the start, last the goal, every cell inside
    the map, every step one of the 8 moves, no move steeper than ``max_slope`` and no cell
    a no-go cell (the start included: a query with a no-go start is invalid).
    """
    model = model or PaperCost()
    where = f"map {terrain.name!r}" if terrain.name else "map"
    try:
        raw = np.asarray(path)
        cells = raw.astype(np.int64)
    except (TypeError, ValueError) as exc:
        raise InvalidPathError(f"{where}: path is not a list of (row, col) cells: {exc}") from exc
    if raw.dtype.kind not in "iub" and not np.array_equal(cells, raw):
        raise InvalidPathError(f"{where}: path has non-integer cell coordinates")
    if cells.ndim != 2 or cells.shape[1] != 2 or len(cells) == 0:
        raise InvalidPathError(f"{where}: path is not a non-empty list of (row, col) cells")
    if _cell(cells[0]) != tuple(start):
        raise InvalidPathError(f"{where}: path starts at {_cell(cells[0])}, not the start {start}")
    if _cell(cells[-1]) != tuple(goal):
        raise InvalidPathError(f"{where}: path ends at {_cell(cells[-1])}, not the goal {goal}")
    rows, cols = terrain.shape
    outside = (cells[:, 0] < 0) | (cells[:, 0] >= rows) | (cells[:, 1] < 0) | (cells[:, 1] >= cols)
    if outside.any():
        i = int(np.argmax(outside))
        raise InvalidPathError(f"{where}: cell {i} {_cell(cells[i])} is outside the {rows}x{cols} map")
    steps = np.diff(cells, axis=0)
    bad_step = (np.abs(steps).max(axis=1, initial=0) != 1) if len(steps) else np.zeros(0, bool)
    if bad_step.any():
        i = int(np.argmax(bad_step))
        raise InvalidPathError(
            f"{where}: step {i} {_cell(cells[i])} -> {_cell(cells[i + 1])} is not one of the 8 moves"
        )
    if terrain.nogo is not None:
        blocked = terrain.nogo[cells[:, 0], cells[:, 1]]
        if blocked.any():
            i = int(np.argmax(blocked))
            raise InvalidPathError(f"{where}: cell {i} {_cell(cells[i])} of the path is a no-go cell")
    if len(steps):
        z = terrain.elevation[cells[:, 0], cells[:, 1]]
        d_xy = terrain.cell_size * np.hypot(steps[:, 0], steps[:, 1])
        _, _, _, passable = model.move_terms(d_xy, np.diff(z), terrain=terrain, z_to=z[1:])
        if not passable.all():
            i = int(np.argmin(passable))
            raise InvalidPathError(
                f"{where}: step {i} {_cell(cells[i])} -> {_cell(cells[i + 1])} is steeper than "
                f"{model.max_slope_deg:g} degrees"
            )


def _cell(row: np.ndarray) -> Cell:
    """A path row as a plain ``(row, col)`` tuple, for messages."""
    return (int(row[0]), int(row[1]))


def cost_lower_bound(terrain: TerrainMap, goal: Cell, model: CostModel | None = None) -> np.ndarray:
    """A consistent lower bound of the optimal Cost from every cell to ``goal`` under ``model``
    (the paper model if ``None``), shape (rows, cols): :meth:`CostModel.lower_bound`.

    Consistent (``h(u) <= cost(u, v) + h(v)``): A* with it expands each cell once and returns
    the optimum, and the environment's potential-based shaping with it never rewards a move.
    """
    model = model or PaperCost()
    return check_lower_bound(model, terrain, model.lower_bound(terrain, goal))
