"""The one interface every planner implements, and the parameters a planner can be given.

A planner takes a map, a start, a goal and :class:`PlanOptions`, and returns a
:class:`PlanResult`: a path of grid cells (or ``None`` with a reason), plus what the
planner measured about itself. The harness validates and scores the path with the
shared cost model; a planner never reports its own Cost.

The harness calls :meth:`Planner.run`, a template method (as OMPL's planners have one
``solve`` behind a common set-up): it checks the query, answers a start or goal with no
passable move at all, and times the call. A subclass implements only :meth:`Planner.solve`,
the search itself, on a :class:`PlanningProblem`.

Work that depends on the map alone is the planner's per-map set-up, :meth:`Planner.setup`
(a :class:`MapSetup`), done once per map and reused by every query on it, timed apart from
the queries (OMPL's benchmark, too, times ``solve`` alone and reports set-up apart). A planner
declares what it needs: ``needs_edges`` (every move of the map priced, the default; a planner whose
need depends on the cost model overrides :meth:`Planner.prices_map`, as the search planners do,
which price lazily under a model with a compiled kernel) and :meth:`Planner.prepare` for its own
per-map data (none by default).

A planner's settings are :class:`Param` declarations in its ``parameters``; the values
it was built with are in ``self.params`` (defaults filled in), so the harness can set
them from the command line (``--param astar.weight=2``) and record them.

To add a planner, subclass :class:`Planner` and register it (see :mod:`planners.registry`)::

    from planners import Param, Planner, PlanResult, register_planner

    @register_planner("greedy_line")
    class GreedyLine(Planner):
        \"\"\"Walk towards the goal.\"\"\"

        parameters = (Param("patience", 10, "steps tried before giving up", int),)

        def solve(self, problem):
            ...  # problem.terrain, problem.start, problem.goal, problem.edges, problem.options
            return PlanResult(path=cells)
"""

from __future__ import annotations

import abc
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from terrain.cost import CostModel, EdgeCosts, PaperCost
from terrain.local_moves import LocalMoves
from terrain.maps import TerrainMap
from terrain.moves import Cell
from terrain.plumbing.errors import LopaBenchError
from terrain.plumbing.text import parse_bool
from terrain.query import check_query, isolation_error


class PlannerError(LopaBenchError):
    """A planner cannot be built or run (unknown name, missing weights, bad option)."""


@dataclass(frozen=True)
class Param:
    """One setting of a planner.

    Arguments:
        name: the key in ``Planner.params`` and on the command line (``PLANNER.NAME=VALUE``).
        default: the value used when none is given.
        doc: what it means, one line (``bench.run --describe`` prints it).
        kind: ``int``, ``float``, ``str`` or ``bool``; given values are converted to it.
        non_finite: a ``float`` parameter that accepts ``inf`` and ``nan`` (others refuse them:
            they are rarely meant, and JSON, where the harness records parameters, has no such numbers).
    """

    name: str
    default: Any
    doc: str
    kind: type
    non_finite: bool = False

    def parse(self, text: str) -> Any:
        """The value written as ``text`` (a command-line string), of this parameter's kind.

        ``bool`` accepts true/false, 1/0, yes/no (any case). Bad text raises a one-line
        :class:`PlannerError` naming the parameter and the kind it needs.
        """
        cleaned = text.strip()
        if self.kind is bool:
            try:
                return parse_bool(cleaned)
            except ValueError as exc:
                raise PlannerError(f"parameter {self.name!r}: {exc}") from None
        if self.kind is str:
            return text
        try:
            return self._finite(self.kind(cleaned))
        except ValueError:
            raise PlannerError(f"parameter {self.name!r}: {text!r} is not {self.kind.__name__}") from None

    def coerce(self, value: Any) -> Any:
        """``value`` as this parameter's kind: strings are parsed, numbers checked (an int may be a float)."""
        if isinstance(value, str):
            return self.parse(value)
        if self.kind is float and isinstance(value, int | float) and not isinstance(value, bool):
            return self._finite(float(value))
        if isinstance(value, self.kind) and (self.kind is bool or not isinstance(value, bool)):
            return value
        raise PlannerError(
            f"parameter {self.name!r}: {value!r} is a {type(value).__name__}, not {self.kind.__name__}"
        )

    def _finite(self, value: Any) -> Any:
        if isinstance(value, float) and not (self.non_finite or math.isfinite(value)):
            raise PlannerError(f"parameter {self.name!r}: {value!r} is not a finite number")
        return value

    def describe(self) -> str:
        """``name (default D)``, as error messages list parameters."""
        return f"{self.name} (default {self.default!r})"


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
    cost_model: CostModel = field(default_factory=PaperCost)


@dataclass(frozen=True)
class MapSetup:
    """A planner's per-map set-up (:meth:`Planner.setup`), reused by every query on the map.

    Arguments:
        edges: the map's moves priced by the cost model, or ``None`` for a planner that
            does not declare ``needs_edges``.
        data: the planner's own per-map data (:meth:`Planner.prepare`), ``None`` if it has none.
        seconds: what the set-up took (``time.perf_counter``): pricing and ``prepare``.
    """

    edges: EdgeCosts | None
    data: Any = None
    seconds: float = 0.0


@dataclass(frozen=True)
class PlanningProblem:
    """One checked query, as :meth:`Planner.solve` receives it.

    Arguments:
        terrain: the map.
        start, goal: distinct cells inside the map, each with at least one passable move.
        setup: the planner's set-up of this map (priced moves and its own data).
        options: seed, time limit and cost model.
    """

    terrain: TerrainMap
    start: Cell
    goal: Cell
    setup: MapSetup
    options: PlanOptions

    @property
    def edges(self) -> EdgeCosts:
        """The map's priced moves (a planner that declares ``needs_edges = False`` has none)."""
        if self.setup.edges is None:
            raise PlannerError("this planner declares needs_edges = False: its problem has no priced moves")
        return self.setup.edges


@dataclass
class PlanResult:
    """What a planner returns.

    Arguments:
        path: the cells from start to goal, or ``None`` when the planner found none.
        expanded: nodes expanded (graph search) or states sampled (sampling planners);
            ``None`` where it means nothing.
        time_s: the planner's time for this query, seconds, its per-map set-up excluded
            (set by :meth:`Planner.run`).
        setup_s: the time of the planner's set-up of this map, seconds (:attr:`MapSetup.seconds`,
            set by :meth:`Planner.run`), whether this query paid it or reused it.
        network_s: the part of ``time_s`` spent on a network (its inputs and forward pass), seconds,
            for a planner that guides a search with one (``learned-astar``); ``None`` for the
            others (``runs.csv``'s ``network_s``, empty for them).
        error: why ``path`` is ``None`` (no path exists, time limit, ...).
        extras: data for figures, e.g. ``"expanded_cells"`` (an (N, 2) array of the cells a
            search expanded) or ``"tree"`` (an (M, 2, 2) array of tree edges in (row, col)
            continuous coordinates). Not written to ``runs.csv``.
    """

    path: list[Cell] | None
    expanded: int | None = None
    time_s: float = 0.0
    setup_s: float = 0.0
    network_s: float | None = None
    error: str = ""
    extras: dict[str, Any] = field(default_factory=dict)


class Planner(abc.ABC):
    """Base class of planners. Subclasses declare ``parameters`` and implement :meth:`solve`.

    Arguments:
        **params: values of the planner's parameters by name (strings are parsed by the
            parameter's kind); an unknown name or a value of the wrong kind raises a one-line
            :class:`PlannerError` that lists the planner's parameters.
    """

    name: str = ""
    parameters: ClassVar[tuple[Param, ...]] = ()
    needs_edges: ClassVar[bool] = True
    """Whether the per-map set-up prices every move of the map (:meth:`CostModel.edge_costs`)."""

    def __init__(self, **params: Any) -> None:
        self.params: dict[str, Any] = resolve_params(
            self.name or type(self).__name__, self.parameters, params
        )
        self.check_params()

    def check_params(self) -> None:  # noqa: B027 (an optional hook, empty by default)
        """Raise :class:`PlannerError` if a value in ``self.params`` is out of range (none by default)."""

    def model_files(self) -> list[Path]:
        """Files the planner's behaviour depends on (weights), hashed into ``meta.json``."""
        return []

    @abc.abstractmethod
    def solve(self, problem: PlanningProblem) -> PlanResult:
        """Search ``problem``; the path, or ``None`` with the reason. May raise; the harness records why."""

    def prices_map(self, model: CostModel) -> bool:
        """Whether the set-up under ``model`` prices every move of the map: ``needs_edges`` here; the
        search planners price the map only under a model without a compiled kernel."""
        return self.needs_edges

    def has_setup(self, model: CostModel) -> bool:
        """Whether the planner does per-map work under ``model``: prices the map's moves or prepares
        data of its own."""
        return self.prices_map(model) or type(self).prepare is not Planner.prepare

    def prepare(self, terrain: TerrainMap, edges: EdgeCosts | None, model: CostModel) -> Any:
        """The planner's own per-map data (``MapSetup.data``); ``edges`` as the set-up priced them.

        None by default; a planner overrides it for work that depends on the map alone.
        """
        return None

    def setup(self, terrain: TerrainMap, model: CostModel, edges: EdgeCosts | None = None) -> MapSetup:
        """Set the planner up for ``terrain``: price its moves if :meth:`prices_map`, then :meth:`prepare`.

        ``edges`` already priced by the caller (with ``model``) are reused and their pricing is
        not timed here: the caller adds it to ``seconds`` if it counts.
        """
        t0 = time.perf_counter()
        if not self.prices_map(model):
            edges = None
        elif edges is None:
            edges = model.edge_costs(terrain)
        data = self.prepare(terrain, edges, model)
        return MapSetup(edges, data, time.perf_counter() - t0)

    def run(
        self,
        terrain: TerrainMap,
        start: Cell,
        goal: Cell,
        options: PlanOptions,
        setup: MapSetup | None = None,
    ) -> PlanResult:
        """Plan one query: the harness-facing call.

        Uses ``setup`` (this planner's :meth:`setup` of ``terrain`` with ``options.cost_model``)
        or, without one, sets the map up first. Then checks the query
        (:func:`terrain.query.check_query`, raises on a bad one), answers a start or goal with
        no passable move at all with a failure, and otherwise returns :meth:`solve`'s result.
        ``time_s`` is the query's time (``time.perf_counter``) from the check to the answer, set-up
        excluded; ``setup_s`` is ``setup.seconds``.
        """
        if setup is None:
            setup = self.setup(terrain, options.cost_model)
        t0 = time.perf_counter()
        start = (int(start[0]), int(start[1]))
        goal = (int(goal[0]), int(goal[1]))
        check_query(terrain, start, goal)
        model = options.cost_model
        passable = setup.edges.passable if setup.edges is not None else LocalMoves(terrain, model)
        isolated = isolation_error(passable, start, goal, model.max_slope_deg)
        if isolated:
            result = PlanResult(path=None, expanded=0, error=isolated)
        else:
            result = self.solve(PlanningProblem(terrain, start, goal, setup, options))
        if isinstance(result, PlanResult):  # anything else is passed on for the caller to refuse
            result.time_s = time.perf_counter() - t0
            result.setup_s = setup.seconds
        return result


def resolve_params(planner: str, declared: tuple[Param, ...], given: Mapping[str, Any]) -> dict[str, Any]:
    """Every declared parameter's value: ``given`` (converted to its kind) or its default.

    Raises :class:`PlannerError` naming ``planner`` for a name it does not declare.
    """
    by_name = {param.name: param for param in declared}
    for name in given:
        if name not in by_name:
            listing = (
                f"its parameters: {', '.join(p.describe() for p in declared)}"
                if declared
                else "it has no parameters"
            )
            raise PlannerError(f"planner {planner!r} has no parameter {name!r}; {listing}")
    resolved = {}
    for param in declared:
        if param.name not in given:
            resolved[param.name] = param.default
            continue
        try:
            resolved[param.name] = param.coerce(given[param.name])
        except PlannerError as exc:
            raise PlannerError(f"planner {planner!r}: {exc}") from None
    return resolved
