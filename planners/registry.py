"""Find planners by name (contract section 4), and let users add their own.

Built-in planners register themselves when :mod:`planners` is imported. Learned
planners (``lopa``, ``dqn``, ``ldqn``) are listed lazily: their module is imported only
when asked for, and building one without its weights raises :class:`PlannerError`
with the missing file's path.

A user's planner::

    from planners import Planner, register_planner

    @register_planner("mine")
    class MyPlanner(Planner):
        def plan(self, terrain, start, goal, options): ...

then ``python -m bench.run --planners mine,astar --plugin mypackage.myplanner`` (the
``--plugin`` module is imported before the planners are looked up).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from planners.base import Planner, PlannerError

PlannerFactory = Callable[[], Planner]

_FACTORIES: dict[str, PlannerFactory] = {}

_LAZY: dict[str, str] = {
    "lopa": "lopa.planner:LopaPlanner",
    "dqn": "lopa.baselines:DuelingDQNPlanner",
    "ldqn": "lopa.baselines:LDQNPlanner",
}
"""Learned planners: ``name -> "module:factory"``, imported on first use."""


def register_planner(name: str) -> Callable[[PlannerFactory], PlannerFactory]:
    """Decorator: register a :class:`Planner` subclass (or any zero-argument factory) as ``name``."""

    def decorator(factory: PlannerFactory) -> PlannerFactory:
        if name in _FACTORIES and _FACTORIES[name] is not factory:
            raise PlannerError(f"a planner named {name!r} is already registered")
        _FACTORIES[name] = factory
        if isinstance(factory, type) and issubclass(factory, Planner):
            factory.name = name
        return factory

    return decorator


def available_planners() -> list[str]:
    """Every registered name, built-in and learned, sorted."""
    return sorted(set(_FACTORIES) | set(_LAZY))


def get_planner(name: str) -> Planner:
    """Build the planner registered as ``name``; :class:`PlannerError` listing the names if unknown."""
    if name not in _FACTORIES and name in _LAZY:
        module_name, attr = _LAZY[name].split(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise PlannerError(f"planner {name!r} is not available: {exc}") from exc
        _FACTORIES[name] = getattr(module, attr)
    if name not in _FACTORIES:
        raise PlannerError(f"unknown planner {name!r}; available: {', '.join(available_planners())}")
    planner = _FACTORIES[name]()
    planner.name = name
    return planner
