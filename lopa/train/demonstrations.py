"""Demonstrations from the exact expert: states labelled with how much each move costs over the optimum.

For a goal, one Dijkstra (:func:`terrain.graph.cost_to_go`) gives the optimal Cost ``V*(s)``
from every cell, and with it the value of every move ``Q*(s, a) = cost(s, a) + V*(s')``. The
**regret** of a move is ``Q*(s, a) - min_a' Q*(s, a')`` (0 for an optimal move, ``inf`` for an
impassable one), measured here in *flat moves* (the Cost of one straight move on flat ground
of that map, :meth:`terrain.cost.CostModel.flat_move_cost`), so one temperature fits maps of any
cell size.

Labels are soft: ``p(a) ~ exp(-regret(a) / temperature)`` over the passable moves. Where the
expert has near-equal moves (flat ground has many), a hard label would call the second-best
move an error; the soft one says both are fine and still ranks them.

Which states are labelled (:class:`DemoSampler`), per goal: cells on optimal paths from a few
far starts (the states a good policy visits), cells within a few cells of those paths (where
it goes after a small mistake), cells near the goal and near the map's edges (where a measured
behaviour-cloning run made most of its regret), and uniform cells. All are reachable, never
the goal itself and never no-go. States the learned policy visits itself are labelled by
:func:`label_cells` (DAgger, Ross et al. 2011), see :mod:`lopa.train.clone`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from terrain.cost import CostModel, EdgeCosts
from terrain.graph import cost_to_go, follow_moves, move_values
from terrain.maps import TerrainMap
from terrain.moves import Cell


@dataclass(frozen=True)
class Demos:
    """Labelled states: compact ``states`` (N, 5) int64 ``[map, r, c, goal_r, goal_c]``, soft
    ``targets`` (N, 8) float32 summing to 1, ``passable`` (N, 8) bool and ``regret`` (N, 8)
    float32 in flat moves (``inf`` where impassable)."""

    states: np.ndarray
    targets: np.ndarray
    passable: np.ndarray
    regret: np.ndarray

    def __len__(self) -> int:
        return len(self.states)

    @staticmethod
    def concat(parts: Sequence[Demos]) -> Demos:
        return Demos(*(np.concatenate([getattr(p, f) for p in parts]) for f in Demos.__dataclass_fields__))


@dataclass(frozen=True)
class SamplerConfig:
    """How many cells of each kind one goal's Dijkstra labels (see the module docstring)."""

    starts: int = 3
    """Far starts whose optimal paths are followed."""
    min_start_cells: int = 40
    """A start is at least this many cells (straight line) from the goal, where the map allows."""
    on_path: int = 20
    near_path: int = 16
    near_path_radius: int = 3
    near_goal: int = 10
    near_goal_radius: int = 8
    near_edge: int = 6
    edge_band: int = 3
    uniform: int = 12
    temperature: float = 0.03
    """Soft-label temperature, flat moves."""


def soft_targets(regret: np.ndarray, temperature: float) -> np.ndarray:
    """``softmax(-regret / temperature)`` over the finite entries of each row; (N, 8) float32."""
    finite = np.isfinite(regret)
    logits = np.where(finite, -np.where(finite, regret, 0.0) / temperature, -np.inf)
    logits -= logits.max(axis=1, keepdims=True)
    weights = np.exp(logits)
    return (weights / weights.sum(axis=1, keepdims=True)).astype(np.float32)


def label_cells(
    map_id: int,
    goal: Cell,
    cells: np.ndarray,
    values: np.ndarray,
    edges: EdgeCosts,
    unit: float,
    temperature: float,
) -> Demos:
    """Label ``cells`` (K, 2) for ``goal`` from the move values ``values``
    (:func:`terrain.graph.move_values`)."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    q = values[:, cells[:, 0], cells[:, 1]].T  # (K, 8)
    regret = (q - q.min(axis=1, keepdims=True)) / unit
    regret = np.where(np.isfinite(q), regret, np.inf).astype(np.float32)
    states = np.column_stack(
        [np.full(len(cells), map_id), cells, np.tile(np.asarray(goal, dtype=np.int64), (len(cells), 1))]
    ).astype(np.int64)
    passable = edges.passable[:, cells[:, 0], cells[:, 1]].T.copy()
    return Demos(states, soft_targets(regret, temperature), passable, regret)


def expert_path(actions: np.ndarray, start: Cell, goal: Cell, limit: int) -> list[Cell]:
    """The cells of the expert's path from ``start`` toward ``goal`` (goal excluded), at most
    ``limit``: ``actions`` (each cell's best move, the argmin of the move values) followed."""
    return [cell for cell in follow_moves(actions, start, goal, limit)[:limit] if cell != tuple(goal)]


class DemoSampler:
    """Draws goals on a list of maps and labels cells around their optimal paths.

    ``maps`` and their priced ``edges`` (no-go cells already impassable) are indexed like the
    training :class:`~lopa.model.spec.MapTable`; ``weights`` is each map's probability of being
    drawn (e.g. equal per family, so a family with fewer maps is not under-trained).
    """

    def __init__(
        self,
        maps: Sequence[TerrainMap],
        edges: Sequence[EdgeCosts],
        weights: np.ndarray,
        config: SamplerConfig,
        model: CostModel,
    ) -> None:
        self.maps = list(maps)
        self.edges = list(edges)
        self.weights = np.asarray(weights, dtype=np.float64) / np.sum(weights)
        self.config = config
        self.model = model
        self.units = [model.flat_move_cost(m.cell_size) for m in self.maps]  # the unit of regret
        self.free = [~m.nogo_mask for m in maps]

    def goal(self, rng: np.random.Generator) -> tuple[int, Cell, np.ndarray, np.ndarray]:
        """A random map, a goal on it whose reachable region is not a tiny pocket,
        the cost-to-go ``V*`` and the move values ``Q*``."""
        m = int(rng.choice(len(self.maps), p=self.weights))
        terrain = self.maps[m]
        free = np.argwhere(self.free[m])
        for _ in range(20):
            goal = tuple(int(x) for x in free[rng.integers(len(free))])
            to_go = cost_to_go(terrain, goal, self.model, self.edges[m])
            if np.isfinite(to_go).sum() >= min(len(free) // 4, 400):
                break
        return m, goal, to_go, move_values(self.edges[m], to_go)

    def far_start(
        self, rng: np.random.Generator, map_id: int, to_go: np.ndarray, goal: Cell, min_cells: int
    ) -> Cell:
        """A reachable start at least ``min_cells`` from ``goal`` if there is one, else any reachable cell."""
        reachable = np.argwhere(np.isfinite(to_go) & (to_go > 0) & self.free[map_id])
        far = reachable[np.hypot(*(reachable - np.asarray(goal)).T) >= min_cells]
        pool = far if len(far) else reachable
        return tuple(int(x) for x in pool[rng.integers(len(pool))])

    def sample(self, rng: np.random.Generator) -> Demos:
        """One goal's labelled cells (about the config's total; fewer on small reachable regions)."""
        cfg = self.config
        m, goal, to_go, values = self.goal(rng)
        rows, cols = to_go.shape
        ok = np.isfinite(to_go) & (to_go > 0) & self.free[m]  # a no-go cell can be left, never entered
        reachable = np.argwhere(ok)
        if len(reachable) == 0:
            return label_cells(
                m, goal, np.zeros((0, 2)), values, self.edges[m], self.units[m], cfg.temperature
            )
        limit, actions = 4 * (rows + cols), np.argmin(values, axis=0)
        starts = [self.far_start(rng, m, to_go, goal, cfg.min_start_cells) for _ in range(cfg.starts)]
        path = [c for start in starts for c in expert_path(actions, start, goal, limit)]
        path_cells = np.asarray(path, dtype=np.int64).reshape(-1, 2)
        picks = [path_cells[rng.integers(len(path_cells), size=cfg.on_path)]] if len(path_cells) else []
        if len(path_cells):
            base = path_cells[rng.integers(len(path_cells), size=4 * cfg.near_path)]
            offset = rng.integers(-cfg.near_path_radius, cfg.near_path_radius + 1, size=base.shape)
            picks.append(_keep(base + offset, ok, cfg.near_path))
        goal_offsets = rng.integers(
            -cfg.near_goal_radius, cfg.near_goal_radius + 1, size=(4 * cfg.near_goal, 2)
        )
        picks.append(_keep(np.asarray(goal) + goal_offsets, ok, cfg.near_goal))
        r, c = reachable[:, 0], reachable[:, 1]
        band = np.minimum(np.minimum(r, rows - 1 - r), np.minimum(c, cols - 1 - c)) < cfg.edge_band
        edge_cells = reachable[band]
        if len(edge_cells):
            picks.append(edge_cells[rng.integers(len(edge_cells), size=cfg.near_edge)])
        picks.append(reachable[rng.integers(len(reachable), size=cfg.uniform)])
        cells = np.concatenate(picks)
        return label_cells(m, goal, cells, values, self.edges[m], self.units[m], cfg.temperature)


def _keep(cells: np.ndarray, ok: np.ndarray, k: int) -> np.ndarray:
    """Up to ``k`` of ``cells`` that lie inside the map and where ``ok`` is True."""
    rows, cols = ok.shape
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < rows) & (cells[:, 1] >= 0) & (cells[:, 1] < cols)
    cells = cells[inside]
    return cells[ok[cells[:, 0], cells[:, 1]]][:k]
