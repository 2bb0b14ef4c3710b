"""Planners behind one interface (:class:`Planner`), found by name in one registry.

Importing this package registers the built-in classical planners: ``dijkstra``,
``astar``, ``wastar`` (astar with weight 1.5), ``h3dm``, ``rrt``, ``rrtstar`` and ``straight``
(a baseline). ``rrt`` and ``rrtstar`` are listed lazily, like the learned planners of other
packages (:func:`register_lazy_planner`), so OMPL is imported only when one of them is built.
"""

from planners import astar, dijkstra, h3dm, straight  # noqa: F401 (importing registers the built-ins)
from planners.base import Param, Planner, PlannerError, PlanningProblem, PlanOptions, PlanResult
from planners.registry import (
    available_planners,
    describe_planner,
    get_planner,
    planner_parameters,
    register_lazy_planner,
    register_planner,
)

register_lazy_planner("rrt", "planners.rrt:RRTPlanner")
register_lazy_planner("rrtstar", "planners.rrtstar:RRTStarPlanner")

__all__ = [
    "Param",
    "PlanOptions",
    "PlanResult",
    "Planner",
    "PlannerError",
    "PlanningProblem",
    "available_planners",
    "describe_planner",
    "get_planner",
    "planner_parameters",
    "register_lazy_planner",
    "register_planner",
]
