"""Planners behind one interface (:class:`Planner`), found by name in one registry.

Importing this package registers the built-in classical planners: ``dijkstra``,
``astar``, ``wastar``, ``h3dm``, ``rrt``, ``rrtstar`` and ``straight`` (a baseline).
"""

from planners import astar, dijkstra, h3dm, rrt, rrtstar, straight  # noqa: F401 (importing registers the built-ins)
from planners.base import Planner, PlannerError, PlanOptions, PlanResult
from planners.registry import available_planners, get_planner, register_planner

__all__ = [
    "PlanOptions",
    "PlanResult",
    "Planner",
    "PlannerError",
    "available_planners",
    "get_planner",
    "register_planner",
]
