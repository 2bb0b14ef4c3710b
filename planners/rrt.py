"""``rrt``: OMPL's RRT in the map's continuous (row, col) plane, with peak/valley-avoiding sampling.

How the terrain enters OMPL:

* **States** are points ``(row, col)`` of ``RealVectorStateSpace(2)`` bounded by the grid,
  in cell units. A point stands for the cell it rounds to.
* **State validity** (the "improved node selection" of the paper: avoid high peaks and
  low valleys): a cell is allowed when its elevation is within ``peak_valley_k`` standard
  deviations of the local mean (the map smoothed with a Gaussian of ``smooth_fraction``
  of the map's size), and inside the height band spanned by start and goal widened by
  ``band_margin`` of the map's relief. Start and goal are always allowed. If the filter
  cuts the start off from the goal (8-connected components of allowed cells) it is
  dropped for that query (``extras["sampler"] = "relaxed"``), so the filter never makes
  a solvable query unsolvable.
* **Motion validity**: a segment is walked on the grid (:class:`GridSegments`: a digital
  line between the rounded end points, an impassable diagonal step replaced by the cheaper
  passable L-shaped pair of straight steps); it is valid when every step is passable
  under the 30-degree limit and every cell is allowed. The walk is cached per pair of
  end cells.
* **The path** is the concatenation of the solution's segment walks with loops cut out;
  each walk is valid by construction, so the result passes the validator, and the harness
  scores it with the shared model.

Determinism: ``ompl.util.RNG.setSeed`` (from ``options.seed``) is called before anything
of OMPL is built, and the planner stops on an *iteration count* (a
``PlannerTerminationCondition`` over a Python function counting its calls; OMPL evaluates
it once per iteration) or on the first exact solution. OMPL's timed termination would
make the tree depend on the machine's speed. ``options.time_limit`` is only a safety net
checked in the same function; a run stopped by it is reported as failed and is not
repeatable.

``expanded`` is the number of states in the tree; ``extras["tree"]`` is its edges as an
(M, 2, 2) float array of ``[[row, col], [row, col]]`` for figures.
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.ndimage
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from planners.base import Planner, PlannerError, PlanOptions, PlanResult
from planners.registry import register_planner
from terrain.cost import CostModel, EdgeCosts
from terrain.maps import TerrainMap
from terrain.moves import Cell, action_of, line_cells
from terrain.query import check_query, isolation_error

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


def connects(allowed: np.ndarray, start: Cell, goal: Cell) -> bool:
    """Whether start and goal lie in one 8-connected component of ``allowed``."""
    labels, _ = scipy.ndimage.label(allowed, structure=np.ones((3, 3)))
    return bool(labels[start] == labels[goal])


class GridSegments:
    """Segments between cells, walked on the grid and priced with the shared model (cached).

    The walk is :func:`line_cells`; an impassable diagonal step is replaced by the cheaper
    passable L-shaped pair of straight steps through an allowed corner; an impassable
    straight step, or a cell that is not allowed, makes the segment invalid. Lookups run on
    flat Python lists because OMPL calls this hundreds of thousands of times per query.

    Arguments:
        edges: the shared model's edge costs of the map.
        allowed: (rows, cols) cells a walk may enter.
    """

    def __init__(self, edges: EdgeCosts, allowed: np.ndarray) -> None:
        _, rows, cols = edges.cost.shape
        self._cols = cols
        self._size = rows * cols
        self._cost = edges.cost.ravel().tolist()
        self._allowed = allowed.ravel().tolist()
        self._cache: dict[tuple[Cell, Cell], tuple[list[Cell] | None, float]] = {}

    def _step_cost(self, p: Cell, q: Cell) -> float:
        action = action_of(p, q)
        return self._cost[action * self._size + p[0] * self._cols + p[1]]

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


def join_walks(walks: list[list[Cell]]) -> list[Cell]:
    """Concatenate cell walks that share their end cells, dropping repeats and cutting loops."""
    path: list[Cell] = []
    index: dict[Cell, int] = {}
    for walk in walks:
        for cell in walk:
            if cell in index:
                for dropped in path[index[cell] + 1 :]:
                    del index[dropped]
                del path[index[cell] + 1 :]
                continue
            index[cell] = len(path)
            path.append(cell)
    return path


class _GridMotionValidator(ob.MotionValidator):
    """OMPL motion check: the segment's grid walk exists (passable, allowed cells)."""

    def __init__(self, si: ob.SpaceInformation, segments: GridSegments) -> None:
        super().__init__(si)
        self._segments = segments

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:  # noqa: N802 (OMPL's name)
        return self._segments.walk(state_cell(s1), state_cell(s2))[0] is not None


class _IterationBudget:
    """A termination function: true after ``max_iterations`` calls or past the deadline."""

    def __init__(self, max_iterations: int, time_limit: float) -> None:
        self.max_iterations = max_iterations
        self.deadline = time.perf_counter() + time_limit
        self.calls = 0
        self.timed_out = False

    def __call__(self) -> bool:
        self.calls += 1
        if self.calls > self.max_iterations:
            return True
        if time.perf_counter() > self.deadline:
            self.timed_out = True
            return True
        return False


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


@register_planner("rrt")
class RRTPlanner(Planner):
    """OMPL RRT with a peak/valley-avoiding validity filter, stopped by an iteration budget.

    Arguments:
        max_iterations: iterations before giving up (RRT stops at its first exact solution).
        range_fraction: RRT's maximum segment length as a fraction of the map's larger side.
        goal_bias: probability of sampling the goal.
        smooth_fraction, peak_valley_k, band_margin: the filter, see :func:`allowed_cells`.
    """

    def __init__(
        self,
        max_iterations: int = 20000,
        range_fraction: float = 0.08,
        goal_bias: float = 0.05,
        smooth_fraction: float = 0.05,
        peak_valley_k: float = 1.5,
        band_margin: float = 0.25,
    ) -> None:
        if max_iterations < 1 or not range_fraction > 0 or not 0 <= goal_bias <= 1:
            raise PlannerError(
                f"{type(self).__name__}: need max_iterations >= 1, range_fraction > 0, goal_bias in [0, 1]"
            )
        self.max_iterations = int(max_iterations)
        self.range_fraction = float(range_fraction)
        self.goal_bias = float(goal_bias)
        self.filter_args = (float(smooth_fraction), float(peak_valley_k), float(band_margin))

    def make_planner(self, si: ob.SpaceInformation) -> ob.Planner:
        """The OMPL planner to run; subclasses swap it (``rrtstar``)."""
        return og.RRT(si)

    def objective(
        self, si: ob.SpaceInformation, segments: GridSegments, cell_size: float
    ) -> ob.OptimizationObjective | None:
        """The optimization objective, or ``None`` for a feasibility planner."""
        return None

    def plan(self, terrain: TerrainMap, start: Cell, goal: Cell, options: PlanOptions) -> PlanResult:
        check_query(terrain, start, goal)
        model: CostModel = options.cost_model
        edges = model.edge_costs(terrain)
        isolated = isolation_error(edges.passable, start, goal, model.max_slope_deg)
        if isolated:
            return PlanResult(path=None, expanded=0, error=isolated)
        allowed = allowed_cells(terrain, start, goal, *self.filter_args)
        sampler = "filtered"
        if not connects(allowed, start, goal):
            allowed = np.ones_like(allowed)
            sampler = "relaxed"
        segments = GridSegments(edges, allowed)

        ou.RNG.setSeed(int(options.seed) % 2_147_483_646 + 1)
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
        objective = self.objective(si, segments, terrain.cell_size)
        if objective is not None:
            problem.setOptimizationObjective(objective)
        planner = self.make_planner(si)
        planner.setRange(max(1.5, self.range_fraction * max(rows, cols)))
        planner.setGoalBias(self.goal_bias)
        planner.setProblemDefinition(problem)
        planner.setup()
        budget = _IterationBudget(self.max_iterations, options.time_limit)
        planner.solve(ob.PlannerTerminationCondition(budget))

        n_states, tree = tree_edges(si, planner)
        extras = {"tree": tree, "iterations": min(budget.calls, self.max_iterations), "sampler": sampler}
        if budget.timed_out:
            error = f"time limit {options.time_limit:g} s exceeded after {budget.calls} iterations"
            return PlanResult(path=None, expanded=n_states, error=error, extras=extras)
        if not problem.hasExactSolution():
            error = (
                f"no path: {self.name or 'rrt'} found no exact solution in {self.max_iterations} iterations"
            )
            return PlanResult(path=None, expanded=n_states, error=error, extras=extras)
        cells = [state_cell(state) for state in problem.getSolutionPath().getStates()]
        walks = []
        for a, b in zip(cells, cells[1:], strict=False):
            walk, _ = segments.walk(a, b)
            if walk is None:
                raise PlannerError(f"{self.name}: OMPL returned a segment {a} -> {b} that failed its check")
            walks.append(walk)
        return PlanResult(path=join_walks(walks), expanded=n_states, extras=extras)
