"""Planners behind one interface (:class:`Planner`), found by name in one registry.

Importing this package registers the built-in classical planners.
"""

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
