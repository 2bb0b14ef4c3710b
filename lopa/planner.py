"""The ``lopa`` planner: a greedy, loop-free rollout of the trained Q network.

Weights: ``lopa/weights/lopa.safetensors`` (with its ``lopa.json`` sidecar) next to the
package, or the file named by the ``LOPA_WEIGHTS`` environment variable. They are loaded
once, when the planner is built, so a missing or corrupt file fails early with a
:class:`~planners.base.PlannerError` naming it; the network is then reused for every query.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch

from lopa.agent import AgentSpec, MapTable, lopa_spec
from lopa.evaluate import greedy_rollouts
from lopa.weights import load_weights
from planners.base import Planner, PlannerError, PlanOptions, PlanResult
from terrain.maps import TerrainMap
from terrain.moves import Cell

DEFAULT_WEIGHTS = Path(__file__).resolve().parent / "weights" / "lopa.safetensors"
WEIGHTS_ENV = "LOPA_WEIGHTS"
INFERENCE_THREADS = 1
"""Torch threads for inference: a batch of one is too small to gain from more."""


def default_weights_path() -> Path:
    """``$LOPA_WEIGHTS`` if set, else the shipped weights."""
    return Path(os.environ[WEIGHTS_ENV]) if os.environ.get(WEIGHTS_ENV) else DEFAULT_WEIGHTS


class LearnedPlanner(Planner):
    """A planner that rolls out a Q network built from ``spec`` with the weights at ``weights``."""

    def __init__(self, spec: AgentSpec, weights: str | Path) -> None:
        self.spec = spec
        self.weights = Path(weights)
        state, self.sidecar = load_weights(self.weights)
        kwargs = self.sidecar.get("network_kwargs", spec.network_kwargs)
        self.network = spec.network_class(**kwargs)
        try:
            self.network.load_state_dict(state)
        except RuntimeError as exc:
            raise PlannerError(f"{self.weights}: weights do not fit the {spec.name} network ({exc})") from exc
        self.network.eval()

    def model_files(self) -> list[Path]:
        return [self.weights]

    def _q_values(self, table: MapTable, states: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return self.network(*self.spec.encoder(table, states)).numpy()

    def plan(self, terrain: TerrainMap, start: Cell, goal: Cell, options: PlanOptions) -> PlanResult:
        if torch.get_num_threads() > INFERENCE_THREADS:
            torch.set_num_threads(INFERENCE_THREADS)
        passable = options.cost_model.edge_costs(terrain).passable
        (rollout,) = greedy_rollouts(
            self._q_values, MapTable.from_maps([terrain]), [passable], [0], [start], [goal]
        )
        steps = len(rollout.path) - 1
        if not rollout.success:
            return PlanResult(path=None, expanded=steps, error=rollout.error)
        return PlanResult(path=rollout.path, expanded=steps)


class LopaPlanner(LearnedPlanner):
    """LOPA (registry name ``lopa``); ``weights`` defaults to :func:`default_weights_path`."""

    def __init__(self, weights: str | Path | None = None) -> None:
        super().__init__(lopa_spec(), weights if weights is not None else default_weights_path())
