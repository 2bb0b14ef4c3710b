"""Exports for the field's own tools: OMPL's benchmark database (Planner Arena) and MovingAI ``.scen``."""
