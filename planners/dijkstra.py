"""``dijkstra``: the exact optimum of a query over the 8-connected graph (the reference).

scipy's compiled Dijkstra runs from the start over :func:`terrain.graph.grid_graph`, which
depends on the map alone and so is built once per map, as the planner's set-up
(:meth:`DijkstraPlanner.prepare`, timed in ``setup_s``); scipy has no single-target early exit,
so it settles every reachable cell: a few milliseconds on 100x100 maps. The path is read off
the predecessor array. ``expanded`` is the number of cells given a finite distance, i.e. the
cells reachable from the start, and ``extras["optimum"]`` is the exact optimal Cost. It has no
parameters.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.csgraph
from scipy.sparse import csr_matrix

from planners.base import Planner, PlanningProblem, PlanResult
from planners.registry import register_planner
from terrain.cost import CostModel, EdgeCosts
from terrain.graph import grid_graph
from terrain.maps import TerrainMap


@register_planner("dijkstra")
class DijkstraPlanner(Planner):
    """Exact shortest path under the shared Cost, via ``scipy.sparse.csgraph.dijkstra``."""

    def prepare(self, terrain: TerrainMap, edges: EdgeCosts | None, model: CostModel) -> csr_matrix:
        """The map's CSR graph of passable moves (it depends on the map alone)."""
        return grid_graph(terrain, model, edges)

    def solve(self, problem: PlanningProblem) -> PlanResult:
        start, goal = problem.start, problem.goal
        cols = problem.terrain.shape[1]
        graph = problem.setup.data  # another planner's problem (a plug-in calling this solve) has none
        if not isinstance(graph, csr_matrix):
            graph = self.prepare(problem.terrain, problem.edges, problem.options.cost_model)
        source, target = start[0] * cols + start[1], goal[0] * cols + goal[1]
        dist, pred = scipy.sparse.csgraph.dijkstra(
            graph, directed=True, indices=source, return_predecessors=True
        )
        reached = int(np.isfinite(dist).sum())
        if not np.isfinite(dist[target]):
            return PlanResult(
                path=None,
                expanded=reached,
                error=f"no path: goal unreachable, not among the {reached} cells reachable from start",
            )
        nodes = [target]
        while nodes[-1] != source:
            nodes.append(int(pred[nodes[-1]]))
        path = [(node // cols, node % cols) for node in reversed(nodes)]
        return PlanResult(path=path, expanded=reached, extras={"optimum": float(dist[target])})
