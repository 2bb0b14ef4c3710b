"""``rrt``: OMPL's RRT in the map's continuous (row, col) plane, peak/valley-avoiding, simplified.

How the terrain enters OMPL:

* **States** are points ``(row, col)`` of ``RealVectorStateSpace(2)`` bounded by the grid,
  in cell units. A point stands for the cell it rounds to.
* **State validity** (the "improved node selection" of the paper: avoid high peaks and
  low valleys): a cell is allowed when its elevation is within ``peak_valley_k`` standard
  deviations of the local mean (the map smoothed with a Gaussian of ``smooth_fraction``
  of the map's size), and inside the height band spanned by start and goal widened by
  ``band_margin`` of the map's relief; and some passable move of the shared model's edge
  costs enters it (so a no-go or walled-in cell is never allowed). Start and goal are
  always allowed. If the filter cuts the start off from the goal (no chain of passable
  moves between allowed cells, :func:`connects`) the elevation filter is dropped for that query
  (``extras["sampler"] = "relaxed"``), so it never makes a solvable query unsolvable.
* **Motion validity**: a segment is walked on the grid (:class:`GridSegments`: a digital
  line between the rounded end points, an impassable diagonal step replaced by the cheaper
  passable L-shaped pair of straight steps); it is valid when every step is passable
  in the shared model's edge costs (slope limit, no-go cells) and every cell is allowed.
  The walk is cached per pair of end cells.
* **Simplification** (``simplify``, on by default): OMPL's ``PathSimplifier`` shortens a copy
  of the solution under the same state and motion checks (every new segment is walked and
  checked on the grid like the tree's) and with :class:`GridCostObjective`, the shared Cost
  of a segment's walk, as its objective: vertex reduction, collapsing close vertices and up
  to :data:`SHORTCUT_ROUNDS` rounds of cost-aware partial shortcutting, or ``simplifyMax``
  (``simplify_max``). Both paths are priced with the shared model and the cheaper is kept,
  so simplification never makes a path costlier (``extras["raw_cost"]``,
  ``extras["simplified"]``).
* **The path** is the concatenation of the segment walks with loops cut out; each walk is
  valid by construction, so the result passes the validator, and the harness scores it with
  the shared model.

Tuning (on the ``val``, ``rugged-val`` and ``canyon-val`` sets only): range 0.05 of the map
side, goal bias 0.2, and a filter loosened to 2.5 standard deviations and a band margin of
0.5 (the former 1.5 and 0.25 cut too many of the cells optimal paths use: val mean ratio
1.33 against 1.03). ``bidirectional`` swaps in OMPL's RRTConnect (no goal bias), which
gets through narrow passages that one tree rarely finds (a goal in a pocket behind a wall:
the goal-biased extension always starts from the tree's nearest, wrong-side node); it is off
by default, the paper's planner is an RRT, but ``fallback`` (on) retries a query RRT failed
with RRTConnect once (``extras["fallback"]``), so the first attempt is always plain RRT.

Determinism: ``ompl.util.RNG.setSeed`` (from ``options.seed``) is called before anything
of OMPL is built, and the planner stops on an *iteration count* (a
``PlannerTerminationCondition`` over a Python function counting its calls; OMPL evaluates
it once per iteration) or on the first exact solution. OMPL's timed termination would
make the tree depend on the machine's speed. ``options.time_limit`` is only a safety net
checked in the same function; a run stopped by it is reported as failed and is not
repeatable.

The OMPL set-up of a query is :func:`ompl_problem`; :class:`RRTPlanner` adds the planner.
Parameters (``RRT_PARAMETERS``, ``bench.run --describe rrt``): ``iterations``, ``range``,
``goal_bias``, the filter's ``smooth_fraction``, ``peak_valley_k``, ``band_margin``, and
``budget_s``, ``fallback``, ``bidirectional``, ``simplify``, ``simplify_max``. ``budget_s`` (off by
default) stops the planner on the clock as well, which RRT* under a fixed time budget needs;
a run stopped by it is not repeatable.

``expanded`` is the number of states in the tree; ``extras["tree"]`` is its edges as an
(M, 2, 2) float array of ``[[row, col], [row, col]]`` for figures.
"""

from __future__ import annotations

import array
import itertools
import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.ndimage
import scipy.sparse
import scipy.sparse.csgraph
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from planners.base import Param, Planner, PlannerError, PlanningProblem, PlanOptions, PlanResult
from planners.paths import erase_loops
from terrain.cost import CostModel, EdgeCosts
from terrain.maps import TerrainMap
from terrain.moves import MOVE_ARRAY, MOVES, Cell, action_of, line_cells

ou.setLogLevel(ou.LOG_NONE)


def allowed_cells(
    terrain: TerrainMap,
    start: Cell,
    goal: Cell,
    smooth_fraction: float,
    peak_valley_k: float,
    band_margin: float,
) -> np.ndarray:
    """Boolean (rows, cols): cells that are neither local peaks/valleys nor outside the height band."""
    z = terrain.elevation
    sigma = max(1.0, smooth_fraction * max(z.shape))
    residual = z - scipy.ndimage.gaussian_filter(z, sigma, mode="nearest")
    spread = float(residual.std()) or 1.0
    relief = float(z.max() - z.min())
    low = min(z[start], z[goal]) - band_margin * relief
    high = max(z[start], z[goal]) + band_margin * relief
    allowed = (np.abs(residual) <= peak_valley_k * spread) & (z >= low) & (z <= high)
    allowed[start] = allowed[goal] = True
    return allowed


def connects(edges: EdgeCosts, allowed: np.ndarray, start: Cell, goal: Cell) -> bool:
    """Whether passable moves between ``allowed`` cells lead from ``start`` to ``goal``.

    A breadth-first search over the shared model's passable moves (slope limit, no-go
    cells), not mere adjacency: two allowed cells side by side on a cliff do not connect.
    """
    _, rows, cols = edges.passable.shape
    action, r, c = np.nonzero(edges.passable & allowed[None])
    r2, c2 = r + MOVE_ARRAY[action, 0], c + MOVE_ARRAY[action, 1]
    keep = allowed[r2, c2]
    n = rows * cols
    graph = scipy.sparse.csr_matrix(
        (np.ones(int(keep.sum()), dtype=np.int8), ((r * cols + c)[keep], (r2 * cols + c2)[keep])),
        shape=(n, n),
    )
    reached = scipy.sparse.csgraph.breadth_first_order(
        graph, start[0] * cols + start[1], directed=True, return_predecessors=False
    )
    return bool(np.any(reached == goal[0] * cols + goal[1]))


def enterable_cells(edges: EdgeCosts) -> np.ndarray:
    """Boolean (rows, cols): cells that some passable move enters (not walled in, not no-go)."""
    _, rows, cols = edges.passable.shape
    entered = np.zeros((rows, cols), dtype=bool)
    for a, (dr, dc) in enumerate(MOVES):
        moved = edges.passable[a, max(0, -dr) : rows - max(0, dr), max(0, -dc) : cols - max(0, dc)]
        entered[max(0, dr) : rows - max(0, -dr), max(0, dc) : cols - max(0, -dc)] |= moved
    return entered


def flat_costs(edges: EdgeCosts) -> array.array:
    """The move costs, flat (``[a * rows * cols + r * cols + c]``), as an ``array('d')``: a scalar
    lookup is a few times quicker than numpy's and than a list's (whose floats lie scattered in
    memory; measured on 8 million random lookups: 0.33 s against a list's 1.04 s), at 8 bytes a move."""
    flat = array.array("d")
    flat.frombytes(np.ascontiguousarray(edges.cost, dtype=np.float64).tobytes())
    return flat


@dataclass(frozen=True)
class RRTMapData:
    """RRT's per-map set-up: the validity grid's map part and the move costs as a flat list.

    Arguments:
        enterable: :func:`enterable_cells` of the map (a query adds its start, goal and filter).
        flat_cost: :func:`flat_costs` of the map's edges, what :class:`GridSegments` looks up.
    """

    enterable: np.ndarray
    flat_cost: array.array


class GridSegments:
    """Segments between cells, walked on the grid and priced with the shared model (cached).

    The walk is :func:`line_cells`; an impassable diagonal step is replaced by the cheaper
    passable L-shaped pair of straight steps through an allowed corner; an impassable
    straight step, or a cell that is not allowed, makes the segment invalid. Lookups run on a
    flat ``array('d')`` of costs and a flat list of allowed flags, because OMPL calls this
    hundreds of thousands of times per query.

    Arguments:
        edges: the shared model's edge costs of the map.
        allowed: (rows, cols) cells a walk may enter.
        flat_cost: :func:`flat_costs` of ``edges`` when the caller has it (:class:`RRTMapData`).
    """

    def __init__(self, edges: EdgeCosts, allowed: np.ndarray, flat_cost: array.array | None = None) -> None:
        _, rows, cols = edges.cost.shape
        self._cols = cols
        self._size = rows * cols
        self._cost = flat_cost if flat_cost is not None else flat_costs(edges)
        self._allowed = allowed.ravel().tolist()
        self._cache: dict[tuple[Cell, Cell], tuple[list[Cell] | None, float]] = {}

    def _step_cost(self, p: Cell, q: Cell) -> float:
        action = action_of(p, q)
        return self._cost[action * self._size + p[0] * self._cols + p[1]]

    def path_cost(self, cells: list[Cell]) -> float:
        """The shared Cost of a path of neighbouring cells (``inf`` if a step is impassable)."""
        return math.fsum(self._step_cost(p, q) for p, q in zip(cells, cells[1:], strict=False))

    def walk(self, a: Cell, b: Cell) -> tuple[list[Cell] | None, float]:
        """The cells from ``a`` to ``b`` and their Cost, or ``(None, inf)`` if no valid walk."""
        key = (a, b)
        found = self._cache.get(key)
        if found is None:
            found = self._cache[key] = self._walk(a, b)
        return found

    def _walk(self, a: Cell, b: Cell) -> tuple[list[Cell] | None, float]:
        allowed, cols, inf = self._allowed, self._cols, math.inf
        line = line_cells(a, b)
        if not all(allowed[r * cols + c] for r, c in line):
            return None, inf
        cells = [line[0]]
        total = 0.0
        for p, q in zip(line, line[1:], strict=False):
            cost = self._step_cost(p, q)
            if cost < inf:
                cells.append(q)
                total += cost
                continue
            if p[0] == q[0] or p[1] == q[1]:
                return None, inf
            best_cost, best_corner = inf, None
            for corner in ((q[0], p[1]), (p[0], q[1])):
                split = self._step_cost(p, corner) + self._step_cost(corner, q)
                if split < best_cost and allowed[corner[0] * cols + corner[1]]:
                    best_cost, best_corner = split, corner
            if best_corner is None:
                return None, inf
            cells += [best_corner, q]
            total += best_cost
        return cells, total


def state_cell(state: ob.State) -> Cell:
    """The grid cell a continuous state ``(row, col)`` stands for."""
    return (int(state[0] + 0.5), int(state[1] + 0.5))


class _GridMotionValidator(ob.MotionValidator):
    """OMPL motion check: the segment's grid walk exists (passable, allowed cells)."""

    def __init__(self, si: ob.SpaceInformation, segments: GridSegments) -> None:
        super().__init__(si)
        self._segments = segments

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:  # noqa: N802 (OMPL's name)
        return self._segments.walk(state_cell(s1), state_cell(s2))[0] is not None


class GridCostObjective(ob.OptimizationObjective):
    """The shared Cost of a segment's grid walk (``inf`` if it has no valid walk).

    ``motionCostHeuristic`` is the horizontal distance in metres, a lower bound of the 3-D length,
    admissible at the contract's weights (``w_distance = 1``: every move costs at least its 3-D
    length); ``stateCost`` is zero.
    """

    def __init__(self, si: ob.SpaceInformation, segments: GridSegments, cell_size: float) -> None:
        super().__init__(si)
        self._segments = segments
        self._cell_size = cell_size

    def stateCost(self, state: ob.State) -> ob.Cost:  # noqa: N802 (OMPL's name)
        return ob.Cost(0.0)

    def motionCost(self, s1: ob.State, s2: ob.State) -> ob.Cost:  # noqa: N802 (OMPL's name)
        return ob.Cost(self._segments.walk(state_cell(s1), state_cell(s2))[1])

    def motionCostHeuristic(self, s1: ob.State, s2: ob.State) -> ob.Cost:  # noqa: N802 (OMPL's name)
        return ob.Cost(self._cell_size * math.hypot(s1[0] - s2[0], s1[1] - s2[1]))


def grid_path(states: list[ob.State], segments: GridSegments) -> tuple[list[Cell] | None, float]:
    """The cells of a path of OMPL states (segment walks joined, loops cut) and its Cost.

    ``(None, inf)`` if a segment has no valid walk under ``segments``' check.
    """
    cells = [state_cell(state) for state in states]
    walks = []
    for a, b in zip(cells, cells[1:], strict=False):
        walk, _ = segments.walk(a, b)
        if walk is None:
            return None, math.inf
        walks.append(walk)
    path = erase_loops(itertools.chain.from_iterable(walks))
    return path, segments.path_cost(path)


def simplify_path(simplifier: og.PathSimplifier, path: og.PathGeometric, use_max: bool) -> None:
    """Shorten ``path`` in place with OMPL's simplifier (deterministic under OMPL's seeded RNG).

    ``use_max``: ``simplifyMax`` (every simplification OMPL has, B-spline smoothing included);
    otherwise vertex reduction, collapsing close vertices, and up to five rounds of
    cost-aware partial shortcutting (a shortcut is taken only where the objective says it is
    cheaper than the stretch of path it replaces).
    """
    if use_max:
        simplifier.simplifyMax(path)
        return
    simplifier.reduceVertices(path)
    simplifier.collapseCloseVertices(path)
    for _ in range(SHORTCUT_ROUNDS):
        if not simplifier.partialShortcutPath(path):
            break


SHORTCUT_ROUNDS = 5
"""Rounds of partial shortcutting at most (OMPL's ``simplify`` does five too)."""


class _IterationBudget:
    """A termination function: true after ``max_iterations`` calls, past ``budget_s``, or past the deadline.

    ``budget_s`` (0: none) is the planner's own time budget, a normal way to stop (RRT* then
    returns its best path so far); ``time_limit`` is the harness's safety net, a failure.
    """

    def __init__(self, max_iterations: int, budget_s: float, time_limit: float) -> None:
        now = time.perf_counter()
        self.max_iterations = max_iterations
        self.budget_end = now + budget_s if budget_s > 0 else math.inf
        self.deadline = now + time_limit
        self.calls = 0
        self.timed_out = False

    def __call__(self) -> bool:
        self.calls += 1
        if self.calls > self.max_iterations:
            return True
        now = time.perf_counter()
        if now > self.deadline:
            self.timed_out = True
            return True
        return now > self.budget_end


def tree_edges(si: ob.SpaceInformation, planner: ob.Planner) -> tuple[int, np.ndarray]:
    """Number of tree vertices and the (M, 2, 2) array of tree edges, from OMPL's PlannerData."""
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    points = []
    for v in range(data.numVertices()):
        state = data.getVertex(v).getState()
        points.append((state[0], state[1]))
    edges = [(points[v], points[w]) for v in range(len(points)) for w in data.getEdges(v)]
    return len(points), np.array(edges, dtype=np.float64).reshape(-1, 2, 2)


@dataclass
class OmplProblem:
    """OMPL's objects for one query: space information, problem definition and motion validator."""

    si: ob.SpaceInformation
    problem: ob.ProblemDefinition
    validator: ob.MotionValidator
    """Held while the query runs: OMPL keeps only a C++ reference to this Python object."""


def ompl_problem(
    terrain: TerrainMap, start: Cell, goal: Cell, allowed: np.ndarray, segments: GridSegments
) -> OmplProblem:
    """The continuous (row, col) plane of ``terrain`` as an OMPL problem from ``start`` to ``goal``.

    A state is valid when the cell it rounds to is ``allowed``; a motion is valid when its
    grid walk (``segments``) exists. Call ``ompl.util.RNG.setSeed`` before this.
    """
    rows, cols = terrain.shape
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, 0.0)
    bounds.setHigh(0, rows - 1.0)
    bounds.setLow(1, 0.0)
    bounds.setHigh(1, cols - 1.0)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    allowed_list = allowed.tolist()
    si.setStateValidityChecker(lambda state: allowed_list[int(state[0] + 0.5)][int(state[1] + 0.5)])
    validator = _GridMotionValidator(si, segments)
    si.setMotionValidator(validator)
    si.setup()
    start_state, goal_state = si.allocState(), si.allocState()
    start_state[0], start_state[1] = float(start[0]), float(start[1])
    goal_state[0], goal_state[1] = float(goal[0]), float(goal[1])
    problem = ob.ProblemDefinition(si)
    problem.setStartAndGoalStates(start_state, goal_state, 1e-9)
    return OmplProblem(si, problem, validator)


RRT_PARAMETERS = (
    Param("iterations", 20000, "iterations before giving up (RRT stops at its first exact solution)", int),
    Param("range", 0.05, "maximum segment length, as a fraction of the map's larger side", float),
    Param("goal_bias", 0.2, "probability of sampling the goal", float),
    Param(
        "smooth_fraction", 0.05, "peak/valley filter: Gaussian sigma as a fraction of the map's side", float
    ),
    Param("peak_valley_k", 2.5, "peak/valley filter: allowed deviation from the local mean, in std", float),
    Param("band_margin", 0.5, "height band around start and goal, as a fraction of the map's relief", float),
    Param(
        "simplify", True, "simplify the solution with OMPL's PathSimplifier; the cheaper path is kept", bool
    ),
    Param(
        "budget_s", 0.0, "time budget in seconds (0: none); past it the planner stops, not repeatable", float
    ),
    Param("fallback", True, "if RRT finds no path, try once with RRTConnect (same checks and budget)", bool),
    Param("bidirectional", False, "grow trees from start and goal (OMPL's RRTConnect; no goal bias)", bool),
    Param("simplify_max", False, "simplify with simplifyMax instead of reduce + shortcut rounds", bool),
)


class RRTPlanner(Planner):
    """OMPL RRT with a peak/valley-avoiding validity filter, stopped by an iteration budget."""

    name = "rrt"

    parameters = RRT_PARAMETERS

    tree_planner: ClassVar[type[ob.Planner]] = og.RRT
    """The goal-biased one-tree OMPL planner :meth:`make_planner` builds; ``rrtstar`` sets ``og.RRTstar``."""

    def check_params(self) -> None:
        p = self.params
        if p["iterations"] < 1 or not p["range"] > 0 or not 0 <= p["goal_bias"] <= 1 or p["budget_s"] < 0:
            raise PlannerError(
                f"planner {self.name!r}: need iterations >= 1, range > 0, goal_bias in [0, 1], budget_s >= 0"
            )

    def prepare(self, terrain: TerrainMap, edges: EdgeCosts | None, model: CostModel) -> RRTMapData:
        """The map's enterable cells and flat move costs, shared by its queries."""
        return RRTMapData(enterable_cells(edges), flat_costs(edges))

    def make_planner(self, si: ob.SpaceInformation) -> ob.Planner:
        """The OMPL planner to run: RRTConnect if ``bidirectional``, else :attr:`tree_planner` with
        its goal bias set (the range is set when it runs)."""
        if self.params.get("bidirectional", False):  # rrtstar has no such switch
            return og.RRTConnect(si)
        planner = self.tree_planner(si)
        planner.setGoalBias(self.params["goal_bias"])
        return planner

    def objective(
        self, si: ob.SpaceInformation, segments: GridSegments, cell_size: float
    ) -> ob.OptimizationObjective | None:
        """The optimization objective, or ``None`` for a feasibility planner."""
        return None

    def filter(self, problem: PlanningProblem) -> tuple[np.ndarray, str]:
        """The cells states may lie in, and ``"filtered"`` or ``"relaxed"`` (filter dropped to connect)."""
        p = self.params
        terrain, start, goal = problem.terrain, problem.start, problem.goal
        enterable = problem.setup.data.enterable.copy()
        enterable[start] = enterable[goal] = True
        allowed = enterable & allowed_cells(
            terrain, start, goal, p["smooth_fraction"], p["peak_valley_k"], p["band_margin"]
        )
        if connects(problem.edges, allowed, start, goal):
            return allowed, "filtered"
        return enterable, "relaxed"

    def _grow(
        self, setup: OmplProblem, planner: ob.Planner, terrain: TerrainMap, options: PlanOptions
    ) -> tuple[ob.Planner, _IterationBudget]:
        """Run ``planner`` on the query until the iteration budget, the time budget, or a solution."""
        planner.setRange(max(1.5, self.params["range"] * max(terrain.shape)))
        planner.setProblemDefinition(setup.problem)
        planner.setup()
        budget = _IterationBudget(self.params["iterations"], self.params["budget_s"], options.time_limit)
        planner.solve(ob.PlannerTerminationCondition(budget))
        return planner, budget

    def solve(self, problem: PlanningProblem) -> PlanResult:
        iterations = self.params["iterations"]
        terrain, options = problem.terrain, problem.options
        allowed, sampler = self.filter(problem)
        segments = GridSegments(problem.edges, allowed, problem.setup.data.flat_cost)

        ou.RNG.setSeed(int(options.seed) % 2_147_483_646 + 1)
        setup = ompl_problem(terrain, problem.start, problem.goal, allowed, segments)
        objective = self.objective(setup.si, segments, terrain.cell_size)
        if objective is not None:
            setup.problem.setOptimizationObjective(objective)
        planner, budget = self._grow(setup, self.make_planner(setup.si), terrain, options)
        fallback = (
            self.params.get("fallback", False)  # rrtstar has neither switch
            and not self.params.get("bidirectional", False)
            and not budget.timed_out
            and not setup.problem.hasExactSolution()
        )
        if fallback:  # a narrow passage RRT's single tree did not get through: grow from both ends
            setup.problem.clearSolutionPaths()
            planner, budget = self._grow(setup, og.RRTConnect(setup.si), terrain, options)

        n_states, tree = tree_edges(setup.si, planner)
        extras = {"tree": tree, "iterations": min(budget.calls, iterations), "sampler": sampler}
        extras["fallback"] = fallback
        if budget.timed_out:
            error = f"time limit {options.time_limit:g} s exceeded after {budget.calls} iterations"
            return PlanResult(path=None, expanded=n_states, error=error, extras=extras)
        if not setup.problem.hasExactSolution():
            error = f"no path: {self.name or 'rrt'} found no exact solution in {iterations} iterations"
            return PlanResult(path=None, expanded=n_states, error=error, extras=extras)
        raw = setup.problem.getSolutionPath()
        path, cost = grid_path(raw.getStates(), segments)
        if path is None:
            raise PlannerError(f"{self.name}: OMPL returned a solution with a segment that fails its check")
        extras["raw_cost"] = cost
        extras["simplified"] = False
        if self.params["simplify"]:
            simplified = og.PathGeometric(raw)
            objective = GridCostObjective(setup.si, segments, terrain.cell_size)
            simplifier = og.PathSimplifier(setup.si, setup.problem.getGoal(), objective)
            simplify_path(simplifier, simplified, self.params["simplify_max"])
            simple_path, simple_cost = grid_path(simplified.getStates(), segments)
            if simple_path is not None and simple_cost < cost:
                path, cost = simple_path, simple_cost
                extras["simplified"] = True
        return PlanResult(path=path, expanded=n_states, extras=extras)
