"""The one interface every planner implements.

A planner takes a map, a start, a goal and :class:`PlanOptions`, and returns a
:class:`PlanResult`: a path of grid cells (or ``None`` with a reason), plus what the
planner measured about itself. The harness validates and scores the path with the
shared cost model; a planner never reports its own Cost.

To add a planner, subclass :class:`Planner` and register it (see :mod:`planners.registry`)::

    from planners import Planner, PlanResult, register_planner

    @register_planner("straight")
    class StraightLine(Planner):
        def plan(self, terrain, start, goal, options):
            ...
            return PlanResult(path=cells)
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from terrain.cost import CostModel
from terrain.errors import LopaBenchError
from terrain.maps import TerrainMap
from terrain.moves import Cell


class PlannerError(LopaBenchError):
    """A planner cannot be built or run (unknown name, missing weights, bad option)."""


@dataclass(frozen=True)
class PlanOptions:
    """What the harness passes to every planner.

    Arguments:
        seed: seed of any randomness in the planner; a seeded run repeats exactly.
        time_limit: wall-clock budget in seconds; a planner that runs out returns
            ``PlanResult(path=None, error="time limit ...")``.
        cost_model: the shared cost model's parameters (contract section 2).
    """

    seed: int = 0
    time_limit: float = 60.0
    cost_model: CostModel = field(default_factory=CostModel)


@dataclass
class PlanResult:
    """What a planner returns.

    Arguments:
        path: the cells from start to goal, or ``None`` when the planner found none.
        expanded: nodes expanded (graph search) or states sampled (sampling planners);
            ``None`` where it means nothing.
        time_s: the planner's own time for this query, seconds (set by :meth:`Planner.run`).
        error: why ``path`` is ``None`` (no path exists, time limit, ...).
        extras: data for figures, e.g. ``"expanded_cells"`` (an (N, 2) array of the cells a
            search expanded) or ``"tree"`` (an (M, 2, 2) array of tree edges in (row, col)
            continuous coordinates). Not written to ``runs.csv``.
    """

    path: list[Cell] | None
    expanded: int | None = None
    time_s: float = 0.0
    error: str = ""
    extras: dict[str, Any] = field(default_factory=dict)


class Planner(abc.ABC):
    """Base class of planners. Subclasses implement :meth:`plan`; callers use :meth:`run`."""

    name: str = ""

    def model_files(self) -> list[Path]:
        """Files the planner's behaviour depends on (weights), hashed into ``meta.json``."""
        return []

    @abc.abstractmethod
    def plan(self, terrain: TerrainMap, start: Cell, goal: Cell, options: PlanOptions) -> PlanResult:
        """Plan from ``start`` to ``goal`` on ``terrain``. May raise; the harness records why."""

    def run(self, terrain: TerrainMap, start: Cell, goal: Cell, options: PlanOptions) -> PlanResult:
        """:meth:`plan`, timed with ``time.perf_counter``; ``time_s`` is set on the result."""
        import time

        t0 = time.perf_counter()
        result = self.plan(terrain, tuple(start), tuple(goal), options)
        result.time_s = time.perf_counter() - t0
        return result
