"""``learned-astar``: the compiled best-first search guided by a learned heuristic (TransPath's idea).

The learned-search planners of the field (TransPath, Neural A*) keep an exact search and let a
network buy fewer expansions: success stays at 100 % (the search is complete), only the path's
Cost and the expansions depend on the network. Here the network is
:class:`lopa.model.heuristic_net.HeuristicUNet`, which reads the map around the query and
predicts TransPath's correction factor ``cf = h_lb / h*`` per cell; the search is the suite's
compiled core (:func:`planners.search.search_problem`, the one ``astar`` runs) with
``h = weight * h_lb / max(cf, CF_FLOOR)``, ``h_lb`` the run's cost model's lower bound, and the
moves priced by the run's cost model as ``astar`` prices them: one by one when the search relaxes
them under a model with a compiled kernel, from the set-up's whole-map table under one without
(:meth:`planners.search.SearchPlanner.prices_map`). ``h`` is neither admissible nor consistent, so
no bound on the Cost holds; the benchmark measures it. With ``cf == 1`` everywhere and ``weight`` 1
the planner is exactly ``astar``.

Any map size: :func:`lopa.model.heuristic_net.query_cf` runs the network on tiles of
``TILE_SIDE`` cells a side with a halo over its receptive field (the whole-map pass's output),
each tile's passability inputs priced from its own window of the map (or read from the whole-map
table when the set-up priced one), so the network's memory is a tile's; what grows with the map
is the lower bound, ``cf`` and ``h`` (three float64 arrays) and the search's own arrays.

Parameters: ``weights`` (the ``.safetensors`` file, its ``.json`` sidecar beside it; empty means
``$LEARNED_ASTAR_WEIGHTS``, else the shipped ``lopa/weights/learned-astar.safetensors``), loaded
once when the planner is built (safetensors: no pickled code), and ``weight`` (inflation of the
learned heuristic, default 1).

Timing: the forward pass depends on the goal, so it is part of the query (``time_s``), not of the
per-map set-up; its own time (inputs and forward pass) is the result's ``network_s``, ``runs.csv``'s
column of that name, and the rest of ``time_s`` is the search's (docs/contract.md section 5.1).
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Any

import torch

from lopa.model.heuristic_net import HeuristicUNet, learned_heuristic, query_cf
from lopa.model.weights import load_tensors, load_weights, sidecar_path
from lopa.planner.agents import WEIGHTS_DIR
from lopa.planner.learned import INFERENCE_THREADS
from planners.base import Param, PlannerError, PlanningProblem, PlanResult
from planners.search import Heuristic, SearchPlanner, problem_pricing, search_problem
from terrain.kernels import lower_bound_map

NAME = "learned-astar"
WEIGHTS_ENV = "LEARNED_ASTAR_WEIGHTS"


def learned_astar_weights(weights: str | Path | None = None) -> Path:
    """Where ``learned-astar``'s weights are: ``weights`` if given, else ``$LEARNED_ASTAR_WEIGHTS``,
    else the shipped ``lopa/weights/learned-astar.safetensors``."""
    if weights:
        return Path(weights)
    if os.environ.get(WEIGHTS_ENV):
        return Path(os.environ[WEIGHTS_ENV])
    return WEIGHTS_DIR / f"{NAME}.safetensors"


def load_heuristic_network(path: Path) -> tuple[HeuristicUNet, dict[str, Any]]:
    """The network stored at ``path`` (built from its sidecar's ``network_kwargs``) and the sidecar;
    :class:`PlannerError` naming the file when it is missing, corrupt or not ``learned-astar``'s."""
    tensors, sidecar = load_weights(path)
    if sidecar.get("planner") != NAME:
        raise PlannerError(f"{path}: weights are for planner {sidecar.get('planner')!r}, not {NAME!r}")
    kwargs = sidecar.get("network_kwargs", {})
    try:
        network = HeuristicUNet(**kwargs)
    except (TypeError, ValueError) as exc:
        raise PlannerError(f"{sidecar_path(path)}: bad network_kwargs {kwargs} ({exc})") from exc
    load_tensors(network, tensors, path)
    return network.eval(), sidecar


def guided_search(network: HeuristicUNet, problem: PlanningProblem, weight: float = 1.0) -> PlanResult:
    """The planner's answer to ``problem``: the network's forward pass, then the compiled search on
    ``weight * h_lb / max(cf, CF_FLOOR)`` within what is left of the time limit. ``network_s``: the
    inputs and the forward pass; ``extras``: the expanded cells.

    The trainer's val evaluation calls this too, so the weights are chosen on the planner's own result.
    """
    started = time.perf_counter()
    model = problem.options.cost_model
    lower = lower_bound_map(problem.terrain, problem.goal, model)
    passable = problem.setup.edges.passable if problem.setup.edges is not None else None
    cf = query_cf(network, problem.terrain, problem.goal, model, lower, passable)
    searching = time.perf_counter()
    remaining = max(problem.options.time_limit - (searching - started), 0.0)
    options = dataclasses.replace(problem.options, time_limit=remaining)
    heuristic = Heuristic.from_table(learned_heuristic(lower, cf, weight))
    del lower, cf  # two map-sized arrays the search does not read
    result = search_problem(
        dataclasses.replace(problem, options=options), problem_pricing(problem), heuristic, weight=weight
    )
    result.network_s = searching - started
    return result


class LearnedAStarPlanner(SearchPlanner):
    """``learned-astar``: the compiled search on the cost model's lower bound divided by a U-Net's
    predicted correction factor (TransPath's heuristic; module docstring)."""

    parameters = (
        Param(
            "weights",
            "",
            "weights file (.safetensors, .json sidecar beside it); empty: $LEARNED_ASTAR_WEIGHTS or shipped",
            str,
        ),
        Param("weight", 1.0, "inflation of the learned heuristic (>= 1); no Cost bound holds", float),
    )

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.weights = learned_astar_weights(self.params["weights"])
        self.network, self.sidecar = load_heuristic_network(self.weights)

    def check_params(self) -> None:
        self.check_weight()

    def model_files(self) -> list[Path]:
        return [self.weights, sidecar_path(self.weights)]

    def solve(self, problem: PlanningProblem) -> PlanResult:
        if torch.get_num_threads() > INFERENCE_THREADS:
            torch.set_num_threads(INFERENCE_THREADS)
        return guided_search(self.network, problem, self.params["weight"])
