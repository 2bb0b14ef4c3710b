"""2.5D terrain: maps, map sets, the shared cost model, the grid graph with its exact cost-to-go,
the query checks and the Gymnasium environment. It imports no planner (and so no OMPL).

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
from terrain.errors import (
    EnvError,
    InvalidPathError,
    LopaBenchError,
    ManifestError,
    MapError,
    QueryError,
)
from terrain.maps import TerrainMap, load_map, save_map
from terrain.moves import MOVES, Cell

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
    "PathMetrics",
    "QueryError",
    "TerrainMap",
    "cost_lower_bound",
    "load_map",
    "path_metrics",
    "save_map",
    "validate_path",
]

gymnasium.register(id="lopa_bench/MarioTerrain-v0", entry_point="terrain.env:TerrainEnv")
