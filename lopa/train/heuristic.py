"""Train ``learned-astar``'s network: TransPath's correction factor from exact costs-to-go.

``python -m lopa.train.heuristic --maps train,rugged-train,canyon-train --val val,rugged-val,canyon-val
--out runs/learned_astar --resume`` (``make train_learned_astar``)

**Labels.** For ``goals_per_map`` random goals on every train map (a cell that is not no-go and
has a passable move), the exact cost-to-go ``h*`` from every cell is one Dijkstra from the goal
over the reversed graph (:func:`terrain.graph.cost_to_go`, the paper's cost model); the target is
``cf = h_lb / h*`` (``h_lb``: :func:`terrain.cost.cost_lower_bound`). Cells that cannot reach the
goal, no-go cells and the goal itself (``0 / 0``) are masked out of the loss. The labels are drawn
from their own generator (seeded by ``--seed``), so a resumed run labels the same goals.

**Training.** Batches of ``batch_size`` (map, goal) samples drawn uniformly, each turned by one of
the 8 flips and rotations of the square when ``augment`` (exact: the cost model prices a move by
its length and height change only, so ``h*`` of the turned map is the turned ``h*``); the inputs
are :func:`lopa.model.heuristic_net.heuristic_inputs` of the turned map, the planner's own. Loss:
mean squared error on ``cf`` plus ``log_weight`` times that on ``log cf`` over the unmasked cells.
AdamW; the learning rate warms up for ``warmup_steps`` then follows a cosine to ``lr_final`` as
``max(step / max_steps, train_s / time_budget_s)`` goes to 1; the run stops there.

**Choosing the weights (val only; the test sets are never read).** Every ``eval_every_steps`` the
planner itself (:func:`lopa.planner.learned_astar.guided_search`) answers every query of every val
set; each path is validated and priced (:func:`terrain.cost.path_metrics`) against the exact
optimum. The **combined score** (lower is better) is, over the val sets, the mean of
``mean penalised ratio - 1`` plus ``expansion_weight`` times the mean of the mean expansion share
(the planner's expansions over exact A*'s on the same query): with ``expansion_weight`` 0.01, one
per cent of excess Cost weighs as much as expanding every cell A* expands, so the score is the
ratio first and the expansions a tie-break. The best evaluation's weights are
``OUT/learned-astar.safetensors`` with their sidecar (the shipped file is copied from there).
Each val summary also has the learned-search papers' metrics (Neural A*): ``opt`` (share of
optimal paths), ``exp`` (mean share of A*'s expansions saved, ``max(0, 1 - E / E_A*)``) and their
harmonic mean ``hmean``.

Files in ``OUT``: ``checkpoint.pt`` (network, optimizer, counters, RNG states), ``train.csv``,
``val.csv``, ``learned-astar.safetensors`` + ``.json`` (the best weights), ``evals/step_<N>.*``
(every evaluation's weights when ``keep_eval_weights``). ``--resume`` continues from the checkpoint.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from lopa.evaluation.scores import FAIL_RATIO, penalised_ratios
from lopa.model.heuristic_net import HeuristicUNet, heuristic_inputs
from lopa.model.weights import save_weights
from lopa.planner.learned_astar import NAME, guided_search
from lopa.train import common
from lopa.train.runlog import CsvLog
from planners.base import MapSetup, PlanningProblem, PlanOptions
from planners.search import Heuristic, best_first_search, ensure_compiled
from terrain.cost import EdgeCosts, InvalidPathError, PaperCost, cost_lower_bound, path_metrics, validate_path
from terrain.graph import cost_to_go
from terrain.kernels import map_pricing
from terrain.maps import TerrainMap
from terrain.mapsets import load_map_set
from terrain.moves import Cell
from terrain.plumbing.command import RESUME_TRAINING, exit_status
from terrain.plumbing.provenance import git_commit
from terrain.plumbing.text import split_commas

METHOD = (
    "TransPath-style correction factor h_lb / h* regressed from exact costs-to-go "
    "(terrain.graph.cost_to_go), used as h_lb / cf in the compiled search (lopa.train.heuristic)"
)
TRAIN_FIELDS = ["step", "train_s", "samples", "lr", "loss", "abs_log_error"]
VAL_KEYS = ("success_rate", "mean_ratio", "opt", "exp", "hmean", "expansion_share", "median_expanded")
OPTIMAL = 1.0 + 1e-9
"""A path whose ratio is at most this is optimal (the summary's ``share_optimal``)."""


class HeuristicTrainError(common.ConfigError):
    """A bad option of the heuristic trainer."""


@dataclass(frozen=True)
class HeuristicConfig:
    """Every knob of a ``learned-astar`` training run (module docstring)."""

    RESUMABLE: ClassVar[tuple[str, ...]] = common.SUPERVISED_RESUMABLE

    width: int = 12
    """Channels of the U-Net's first level (level ``i`` has ``width * (i + 1)``)."""
    depth: int = 3
    """Down-samplings by 2 of the U-Net."""
    goals_per_map: int = 32
    """Random goals labelled on every train map."""
    augment: bool = True
    """Turn each sample by a random one of the 8 flips and rotations of the square."""
    batch_size: int = 8
    learning_rate: float = 2e-3
    lr_final: float = 5e-5
    warmup_steps: int = 100
    weight_decay: float = 1e-4
    log_weight: float = 0.1
    """Weight of the squared error on ``log cf`` beside the one on ``cf``."""
    max_grad_norm: float = 5.0
    max_steps: int = 100_000
    time_budget_s: float = 2400.0
    """Training time (wall clock of the loop, val evaluations included, summed over sessions; the
    labelling before it excluded) after which the run stops."""
    eval_every_steps: int = 250
    eval_max_queries: int = 0
    """Val queries per set (0: all)."""
    expansion_weight: float = 0.01
    """Weight of the mean expansion share against exact A* in the combined val score."""
    fail_ratio: float = FAIL_RATIO
    keep_eval_weights: bool = True
    log_every: int = 50
    checkpoint_every_s: float = 300.0
    num_threads: int = 1
    time_limit_s: float = 60.0
    """Time limit of one val query's search."""

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def with_overrides(self, overrides: dict[str, str]) -> HeuristicConfig:
        """A copy with fields set from ``KEY=VALUE`` strings (:func:`lopa.train.common.apply_overrides`)."""
        return common.apply_overrides(self, overrides, HeuristicTrainError)

    def network_kwargs(self) -> dict[str, int]:
        """The :class:`~lopa.model.heuristic_net.HeuristicUNet` arguments (sidecar: ``network_kwargs``)."""
        return {"width": self.width, "depth": self.depth}

    def learning_rate_at(self, step: int, progress: float) -> float:
        """Linear warm-up, then a cosine from ``learning_rate`` to ``lr_final`` over ``progress``."""
        return common.warmup_cosine(step, progress, self.learning_rate, self.lr_final, self.warmup_steps)


# ----------------------------------------------------------------------------------- labels


@dataclass(frozen=True)
class Labels:
    """The labelled samples: sample ``i`` is goal ``goals[i]`` on map ``maps[map_index[i]]`` with
    correction factors ``cf[i]`` (float32, NaN where masked)."""

    maps: list[TerrainMap]
    map_index: np.ndarray
    goals: np.ndarray
    cf: np.ndarray

    def __len__(self) -> int:
        return len(self.map_index)


def goal_candidates(edges: EdgeCosts, terrain: TerrainMap) -> np.ndarray:
    """The cells a goal may be drawn from: not no-go, with at least one passable move, as (N, 2)."""
    return np.argwhere(edges.passable.any(axis=0) & ~terrain.nogo_mask)


def correction_factor(terrain: TerrainMap, goal: Cell, to_go: np.ndarray, model: PaperCost) -> np.ndarray:
    """``h_lb / h*`` per cell as float32; NaN where the goal is unreachable, at no-go cells, at the goal."""
    lower = cost_lower_bound(terrain, goal, model)
    keep = np.isfinite(to_go) & (to_go > 0) & ~terrain.nogo_mask
    cf = np.full(to_go.shape, np.nan, dtype=np.float32)
    cf[keep] = lower[keep] / to_go[keep]
    return cf


def make_labels(
    maps: list[TerrainMap], goals_per_map: int, rng: np.random.Generator, model: PaperCost
) -> Labels:
    """``goals_per_map`` random goals on every map of ``maps``, labelled (module docstring)."""
    index, goals, cfs = [], [], []
    for m, terrain in enumerate(maps):
        edges = model.edge_costs(terrain)
        candidates = goal_candidates(edges, terrain)
        picks = rng.choice(len(candidates), size=min(goals_per_map, len(candidates)), replace=False)
        for row, col in candidates[picks]:
            goal = (int(row), int(col))
            to_go = cost_to_go(terrain, goal, model, edges)
            index.append(m)
            goals.append(goal)
            cfs.append(correction_factor(terrain, goal, to_go, model))
    return Labels(maps, np.array(index), np.array(goals, dtype=np.int64), np.stack(cfs))


def dihedral(array: np.ndarray, k: int) -> np.ndarray:
    """``array`` (its last two axes) turned by element ``k`` (0..7) of the square's symmetry group:
    ``k % 4`` quarter turns, then a left-right flip when ``k >= 4``."""
    turned = np.rot90(array, k % 4, axes=(-2, -1))
    return np.ascontiguousarray(turned[..., ::-1] if k >= 4 else turned)


def training_sample(labels: Labels, i: int, k: int, model: PaperCost) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``i`` turned by symmetry ``k``: the planner's inputs of the turned map, and its labels."""
    terrain = labels.maps[labels.map_index[i]]
    marker = np.zeros(terrain.shape, dtype=bool)
    marker[tuple(labels.goals[i])] = True
    nogo = None if terrain.nogo is None else dihedral(terrain.nogo, k)
    turned = TerrainMap(dihedral(terrain.elevation, k), terrain.cell_size, terrain.name, nogo=nogo)
    row, col = np.argwhere(dihedral(marker, k))[0]
    return heuristic_inputs(turned, (int(row), int(col)), model), dihedral(labels.cf[i], k)


def heuristic_loss(cf: torch.Tensor, target: torch.Tensor, log_weight: float) -> torch.Tensor:
    """Mean squared error on ``cf`` plus ``log_weight`` times that on ``log cf``, over the cells where
    ``target`` is not NaN. ``cf``: ``(B, 1, H, W)`` predictions; ``target``: ``(B, H, W)``."""
    pred = cf[:, 0]
    keep = ~torch.isnan(target)
    p, t = pred[keep], target[keep]
    log_error = torch.log(p.clamp_min(1e-6)) - torch.log(t)
    return ((p - t) ** 2).mean() + log_weight * (log_error**2).mean()


# ----------------------------------------------------------------------------------- val


@dataclass(frozen=True)
class ValQuery:
    """One val query with what the score compares to: its optimum and exact A*'s expansions."""

    terrain: TerrainMap
    setup: MapSetup
    start: Cell
    goal: Cell
    optimum: float
    astar_expanded: int


def val_queries(name: str, limit: int | None, model: PaperCost, time_limit: float) -> list[ValQuery]:
    """The reachable queries of val set ``name`` (the first ``limit`` if given), each with its exact
    optimum (:func:`terrain.graph.cost_to_go`) and exact A*'s expansions (the ``astar`` planner's search)."""
    map_set = load_map_set(name)
    out = []
    setups: dict[str, tuple[TerrainMap, MapSetup]] = {}
    for query in map_set.queries[:limit]:
        if query.map not in setups:
            terrain = map_set.load(query.map)
            setups[query.map] = (terrain, MapSetup(model.edge_costs(terrain)))
        terrain, setup = setups[query.map]
        optimum = float(cost_to_go(terrain, query.goal, model, setup.edges)[query.start])
        if not math.isfinite(optimum):
            continue
        pricing = map_pricing(terrain, model, setup.edges)  # exact A*, on the table the planner reads
        lower = Heuristic.from_table(cost_lower_bound(terrain, query.goal, model))
        astar = best_first_search(pricing, lower, query.start, query.goal, time_limit)
        out.append(ValQuery(terrain, setup, query.start, query.goal, optimum, astar.expanded))
    return out


def evaluate_planner(
    network: HeuristicUNet, queries: list[ValQuery], model: PaperCost, time_limit: float, fail_ratio: float
) -> dict[str, float]:
    """The planner's result on ``queries``: success rate, mean ratio (solved queries) and mean
    penalised ratio, Opt, Exp, Hmean, the mean expansion share against A* and the median expansions."""
    success, ratios, shares, expanded = [], [], [], []
    options = PlanOptions(time_limit=time_limit, cost_model=model)
    for q in queries:
        result = guided_search(network, PlanningProblem(q.terrain, q.start, q.goal, q.setup, options))
        ok = result.path is not None
        if ok:
            try:
                validate_path(q.terrain, result.path, q.start, q.goal, model)
            except InvalidPathError:
                ok = False
        success.append(ok)
        ratios.append(path_metrics(q.terrain, result.path, model).cost / q.optimum if ok else math.nan)
        expanded.append(result.expanded or 0)
        shares.append(expanded[-1] / max(q.astar_expanded, 1))
    solved = np.array(success)
    ratio = np.array(ratios)
    share = np.array(shares)
    opt = float(np.mean(solved & (np.nan_to_num(ratio, nan=np.inf) <= OPTIMAL)))
    exp = float(np.mean(np.where(solved, np.maximum(0.0, 1.0 - share), 0.0)))
    return {
        "queries": len(queries),
        "success_rate": float(solved.mean()),
        "mean_ratio": float(np.nanmean(ratio)) if solved.any() else math.nan,
        "penalised_ratio": float(penalised_ratios(solved, ratio, fail_ratio).mean()),
        "opt": opt,
        "exp": exp,
        "hmean": 2 * opt * exp / (opt + exp) if opt + exp > 0 else 0.0,
        "expansion_share": float(share.mean()),
        "median_expanded": float(np.median(expanded)),
    }


def combined_score(val: dict[str, dict[str, float]], expansion_weight: float) -> float:
    """The combined val score of the module docstring (lower is better)."""
    excess = np.mean([v["penalised_ratio"] - 1.0 for v in val.values()])
    shares = np.mean([v["expansion_share"] for v in val.values()])
    return float(excess + expansion_weight * shares)


# ----------------------------------------------------------------------------------- the run


@dataclass
class Progress:
    step: int = 0
    samples: int = 0
    train_s: float = 0.0
    best_score: float = math.inf
    best_step: int = -1
    best_val: dict[str, Any] = field(default_factory=dict)


class HeuristicTrainer:
    """One training run of ``learned-astar``'s network into ``out``; see the module docstring."""

    def __init__(
        self,
        config: HeuristicConfig,
        train_sets: list[str],
        val_sets: list[str],
        out: str | Path,
        seed: int = 0,
        command: str = "",
    ) -> None:
        if config.batch_size < 1 or config.goals_per_map < 1:
            raise HeuristicTrainError("config fields batch_size and goals_per_map must be >= 1")
        self.config, self.out, self.seed, self.command = config, Path(out), seed, command
        self.train_sets, self.val_sets = train_sets, val_sets
        self.rng = common.seed_run(seed, config.num_threads)
        self.commit = git_commit()  # the code the run starts from (HEAD may move while it trains)
        ensure_compiled()
        self.model = PaperCost()
        maps, self.manifests = [], {}
        for name in train_sets:
            map_set = load_map_set(name)
            self.manifests[name] = map_set.manifest_sha256()
            maps += [map_set.load(m) for m in map_set.map_names()]
        if len({m.shape for m in maps}) != 1:
            raise HeuristicTrainError(f"train maps must share one shape (batches stack them): {train_sets}")
        started = time.perf_counter()
        self.labels = make_labels(maps, config.goals_per_map, np.random.default_rng([seed, 1]), self.model)
        self.label_s = time.perf_counter() - started
        limit = config.eval_max_queries or None
        self.val = {name: val_queries(name, limit, self.model, config.time_limit_s) for name in val_sets}
        try:
            self.network = HeuristicUNet(**config.network_kwargs())
        except ValueError as exc:
            raise HeuristicTrainError(str(exc)) from exc
        self.optimizer = torch.optim.AdamW(
            self.network.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
        )
        self.progress = Progress()
        self.train_log = CsvLog(self.out / "train.csv", TRAIN_FIELDS)
        val_fields = ["step", "train_s", "score", "best"]
        for name in val_sets:
            val_fields += [f"{name}.{k}" for k in VAL_KEYS]
        self.val_log = CsvLog(self.out / "val.csv", val_fields)

    @property
    def checkpoint_path(self) -> Path:
        return self.out / "checkpoint.pt"

    def progress_fraction(self) -> float:
        cfg = self.config
        return common.step_or_clock(
            self.progress.step, self.progress.train_s, cfg.max_steps, cfg.time_budget_s
        )

    def run(self, resume: bool = False) -> Progress:
        """Train until the step or time budget is spent (continuing a checkpoint if ``resume``)."""
        cfg = self.config
        self.out.mkdir(parents=True, exist_ok=True)
        if resume and self.checkpoint_path.exists():
            self.load()
        else:
            self.train_log.remove()
            self.val_log.remove()
        session_start, start_s = time.perf_counter(), self.progress.train_s
        last_checkpoint = session_start
        window: list[tuple[float, float]] = []
        while self.progress_fraction() < 1.0:
            lr = cfg.learning_rate_at(self.progress.step, self.progress_fraction())
            window.append(self.update(lr))
            self.progress.step += 1
            self.progress.samples += cfg.batch_size
            self.progress.train_s = start_s + time.perf_counter() - session_start
            p = self.progress
            if p.step % cfg.log_every == 0:
                loss, error = np.mean(window, axis=0)
                self.train_log.append({"step": p.step, "train_s": p.train_s, "samples": p.samples, "lr": lr,
                                       "loss": loss, "abs_log_error": error})  # fmt: skip
                window.clear()
            if p.step % cfg.eval_every_steps == 0 or self.progress_fraction() >= 1.0:
                self.evaluate()
                self.save()
                last_checkpoint = time.perf_counter()
            elif time.perf_counter() - last_checkpoint >= cfg.checkpoint_every_s:
                self.save()
                last_checkpoint = time.perf_counter()
        return self.progress

    def batch(self) -> tuple[torch.Tensor, torch.Tensor]:
        """A batch of turned samples: inputs ``(B, C, H, W)`` and labels ``(B, H, W)``."""
        cfg = self.config
        picks = self.rng.integers(len(self.labels), size=cfg.batch_size)
        turns = self.rng.integers(8, size=cfg.batch_size) if cfg.augment else np.zeros(cfg.batch_size, int)
        pairs = [
            training_sample(self.labels, int(i), int(k), self.model)
            for i, k in zip(picks, turns, strict=True)
        ]
        inputs, targets = zip(*pairs, strict=True)
        return torch.from_numpy(np.stack(inputs)), torch.from_numpy(np.stack(targets))

    def update(self, lr: float) -> tuple[float, float]:
        """One AdamW step on a fresh batch; returns the loss and the mean ``|log cf error|``."""
        inputs, targets = self.batch()
        common.set_learning_rate(self.optimizer, lr)
        self.network.train()
        cf = self.network(inputs)
        loss = heuristic_loss(cf, targets, self.config.log_weight)
        common.gradient_step(self.optimizer, loss, self.network.parameters(), self.config.max_grad_norm)
        with torch.no_grad():
            keep = ~torch.isnan(targets)
            error = (torch.log(cf[:, 0][keep].clamp_min(1e-6)) - torch.log(targets[keep])).abs().mean()
        return float(loss.item()), float(error.item())

    def evaluate(self) -> None:
        """The planner on every val set; the weights are kept when the combined score improves."""
        cfg = self.config
        val = {
            name: evaluate_planner(self.network, queries, self.model, cfg.time_limit_s, cfg.fail_ratio)
            for name, queries in self.val.items()
        }
        score = combined_score(val, cfg.expansion_weight)
        p = self.progress
        best = score < p.best_score
        if best:
            p.best_score, p.best_step, p.best_val = score, p.step, val
            self.save_weights(self.out / f"{NAME}.safetensors", score, val)
        if cfg.keep_eval_weights:
            self.save_weights(self.out / "evals" / f"step_{p.step}.safetensors", score, val)
        row = {"step": p.step, "train_s": p.train_s, "score": score, "best": best}
        for name, summary in val.items():
            row.update({f"{name}.{k}": summary[k] for k in VAL_KEYS})
        self.val_log.append(row)

    def save_weights(self, path: Path, score: float, val: dict[str, Any]) -> None:
        """The network's weights at ``path`` with the sidecar the planner reads and the run's facts."""
        p, cfg = self.progress, self.config
        sidecar = {
            "planner": NAME,
            "network_class": HeuristicUNet.__name__,
            "network_kwargs": cfg.network_kwargs(),
            "parameters": sum(t.numel() for t in self.network.parameters()),
            "method": METHOD,
            "config": cfg.to_dict(),
            "seed": self.seed,
            "torch_version": torch.__version__,
            "command": self.command,
            "git_commit": self.commit,
            "cost_model": "paper",
            "train_sets": self.train_sets,
            "train_manifest_sha256": self.manifests,
            "val_sets": self.val_sets,
            "labels": {"samples": len(self.labels), "goals_per_map": cfg.goals_per_map,
                       "label_s": round(self.label_s, 1)},
            "steps": p.step,
            "samples": p.samples,
            "wall_time_s": round(p.train_s, 1),
            "time_budget_s": cfg.time_budget_s,
            "device": "cpu",
            "num_threads": cfg.num_threads,
            "machine": {"cpu_count": os.cpu_count(), "load_average_5min": round(os.getloadavg()[1], 2)},
            "val": val,
            "val_score": score,
            "val_score_definition": "mean over val sets of (mean penalised ratio - 1) + expansion_weight * "
            "mean over val sets of (mean expansions / exact A*'s expansions)",
        }  # fmt: skip
        save_weights(path, self.network.state_dict(), sidecar)

    def save(self) -> None:
        """The checkpoint (:func:`lopa.train.common.save_run`): counters, config, RNGs, network, optimizer."""
        state = {"network": self.network.state_dict(), "optimizer": self.optimizer.state_dict()}
        common.save_run(self.checkpoint_path, self.progress, self.config, self.seed, self.rng, **state)

    def load(self) -> None:
        """Continue from the checkpoint; drops the rows logged after it."""
        self.progress, state = common.load_run(
            self.checkpoint_path, self.config, Progress, self.rng, HeuristicTrainError
        )
        self.network.load_state_dict(state["network"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.train_log.keep_until("step", self.progress.step)
        self.val_log.keep_until("step", self.progress.step)


def build_parser() -> argparse.ArgumentParser:
    return common.trainer_parser("lopa.train.heuristic", __doc__, "sets, comma-separated")


@exit_status(interrupted=RESUME_TRAINING)
def main(argv: list[str] | None = None) -> None:
    def train(args: argparse.Namespace, overrides: dict[str, str], command: str) -> dict[str, Any]:
        config = HeuristicConfig().with_overrides(overrides)
        maps, val = split_commas(args.maps), split_commas(args.val)
        trainer = HeuristicTrainer(config, maps, val, args.out, seed=args.seed, command=command)
        progress = trainer.run(args.resume)
        return {"steps": progress.step, "train_s": round(progress.train_s, 1), "score": progress.best_score,
                "best_step": progress.best_step, "val": progress.best_val}  # fmt: skip

    common.run_trainer("lopa.train.heuristic", build_parser(), argv, train)


if __name__ == "__main__":
    raise SystemExit(main())
