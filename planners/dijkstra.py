"""``dijkstra``: the exact optimum of a query over the 8-connected graph (the reference).

scipy's compiled Dijkstra runs from the start over :func:`terrain.graph.grid_graph`
(scipy has no single-target early exit, so it settles every reachable cell: a few
milliseconds on 100x100 maps). The path is read off the predecessor array. ``expanded`` is
the number of cells given a finite distance, i.e. the cells reachable from the start, and
``extras["optimum"]`` is the exact optimal Cost. It has no parameters.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.csgraph

from planners.base import Planner, PlanningProblem, PlanResult
from planners.registry import register_planner
from terrain.graph import grid_graph


@register_planner("dijkstra")
class DijkstraPlanner(Planner):
    """Exact shortest path under the shared Cost, via ``scipy.sparse.csgraph.dijkstra``."""

    def solve(self, problem: PlanningProblem) -> PlanResult:
        start, goal = problem.start, problem.goal
        cols = problem.terrain.shape[1]
        graph = grid_graph(problem.terrain, problem.options.cost_model, problem.edges)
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
