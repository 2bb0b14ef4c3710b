"""``rrtstar``: OMPL's RRT* with the shared Cost as its optimization objective.

Same state space, peak/valley filter, motion check, seeding and path conversion as
:mod:`planners.rrt`. The objective is a custom ``ob.OptimizationObjective`` whose
``motionCost`` is the exact shared-model Cost of the segment's grid walk (the same walk the
final path is made of), so RRT* minimises precisely the Cost the harness scores, up to
the loops that the conversion cuts out (which only lower it). ``stateCost`` is zero.
``motionCostHeuristic`` is the horizontal distance in metres, a lower bound of the 3-D length,
admissible at the contract's weights (every move costs at least its 3-D length).

RRT* keeps improving after its first solution, so it always runs its full iteration
budget (parameter ``iterations``, default 200 here): that budget, not the clock, decides
the tree, so a seeded run repeats exactly. 200, chosen on ``val``: with ``rrt``'s tuned
filter (more valid motions, so more rewiring per iteration) 1000 iterations took about 5 s
a query for a mean ratio about 0.5% lower than 200's (1.034 at a median 0.54 s on a third
of val). Its other parameters are ``rrt``'s except ``bidirectional`` and ``fallback`` (RRT* grows
one tree for its whole budget); with
``budget_s`` it stops at that time budget instead (or at ``iterations``, whichever comes
first) and returns its best path so far; such a run is not repeatable.
"""

from __future__ import annotations

from ompl import base as ob
from ompl import geometric as og

from planners.base import Param
from planners.rrt import RRT_PARAMETERS, GridCostObjective, GridSegments, RRTPlanner


class RRTStarPlanner(RRTPlanner):
    """OMPL RRT* minimising the shared Cost, run for a fixed iteration budget."""

    name = "rrtstar"

    tree_planner = og.RRTstar

    parameters = tuple(
        Param("iterations", 200, "iterations RRT* runs (it keeps improving until the budget ends)", int)
        if param.name == "iterations"
        else param
        for param in RRT_PARAMETERS
        if param.name not in ("bidirectional", "fallback")
    )

    def objective(
        self, si: ob.SpaceInformation, segments: GridSegments, cell_size: float
    ) -> ob.OptimizationObjective:
        return GridCostObjective(si, segments, cell_size)
