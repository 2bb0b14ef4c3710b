"""2.5D terrain: maps, map sets, the shared cost model, the grid graph with its exact cost-to-go,
the query checks and the Gymnasium environment. It imports no planner (and so no OMPL).

Importing it registers the environment ``lopa_bench/MarioTerrain-v0`` with the paper's 150-step
limit as the spec's ``max_episode_steps``; ``gymnasium.make("terrain:lopa_bench/MarioTerrain-v0")``
imports this package first, so it works in a fresh interpreter.

Everything that scores a path in lopa-bench goes through :mod:`terrain.cost`; see
``docs/contract.md`` (sections 1-3) for the contract this package implements.
"""

import gymnasium

from terrain.cost import (
    CostModel,
    EdgeCosts,
    PathMetrics,
    cost_lower_bound,
    path_metrics,
    validate_path,
)
from terrain.env import RewardConfig, TerrainEnv
from terrain.errors import (
    EnvError,
    InvalidPathError,
    LopaBenchError,
    ManifestError,
    MapError,
    QueryError,
)
from terrain.maps import TerrainMap, load_map, save_map
from terrain.mapsets import MapSet, load_map_set
from terrain.moves import MOVES, Cell
from terrain.query import Query

__all__ = [
    "MOVES",
    "Cell",
    "CostModel",
    "EdgeCosts",
    "EnvError",
    "InvalidPathError",
    "LopaBenchError",
    "ManifestError",
    "MapError",
    "MapSet",
    "PathMetrics",
    "Query",
    "QueryError",
    "RewardConfig",
    "TerrainEnv",
    "TerrainMap",
    "cost_lower_bound",
    "load_map",
    "load_map_set",
    "path_metrics",
    "save_map",
    "validate_path",
]

ENV_ID = "lopa_bench/MarioTerrain-v0"
MAX_EPISODE_STEPS = 150
"""The paper's step limit of an episode; Gymnasium's ``TimeLimit`` enforces it (``truncated``)."""

gymnasium.register(id=ENV_ID, entry_point="terrain.env:TerrainEnv", max_episode_steps=MAX_EPISODE_STEPS)
