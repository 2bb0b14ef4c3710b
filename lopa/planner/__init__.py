"""The learned planners (``lopa``, ``lopa-wide``, ``dqn``, ``ldqn``, ``lopa-drl``, ``ldqn-drl``) and the one
list of learned agents.

:mod:`lopa.planner.agents` imports no torch; :mod:`lopa.planner.learned` is imported when a learned
planner is first built. Neither imports training code.
"""
