"""Planners behind one interface (:class:`Planner`), found by name in one registry.

Importing this package registers the built-in classical planners: ``dijkstra``,
``astar``, ``wastar`` (astar with weight 1.5), ``h3dm``, ``rrt``, ``rrtstar`` and ``straight``
(a baseline). Other packages list theirs with :func:`register_lazy_planner`.
"""

from planners import astar, dijkstra, h3dm, rrt, rrtstar, straight  # noqa: F401 (importing registers the built-ins)
from planners.base import Param, Planner, PlannerError, PlanningProblem, PlanOptions, PlanResult
from planners.registry import (
    available_planners,
    describe_planner,
    get_planner,
    planner_parameters,
    register_lazy_planner,
    register_planner,
)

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
