"""The benchmark harness. Importing it lists the learned planners (``import lopa`` registers them lazily)."""

import lopa  # noqa: F401 (registers the learned planners: lopa, lopa-wide, dqn, ldqn)
