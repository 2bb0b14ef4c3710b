"""Train LOPA from the exact expert: behaviour cloning with soft labels, plus DAgger.

``python -m lopa.train.clone --maps train,rugged-train,canyon-train --val val,rugged-val,canyon-val
--out runs/lopa_clone --resume``

The paper's network (:class:`lopa.model.network.DualChannelQNetwork`, the paper's views) is trained
as a policy: its 8 outputs, with the impassable moves masked out, are logits, fitted by
cross-entropy to the soft expert labels of :mod:`lopa.train.demonstrations`. The rollout of the
trained network is the agent's planner's (greedy over the passable, unvisited moves); the
network itself is unchanged, so the weights load wherever that agent's do.

``--set loss=dqfd`` fine-tunes with DQfD's losses instead of cross-entropy (:mod:`lopa.train.dqfd`:
a large margin toward the expert's move, each move's regret its margin, plus 1-step TD with a
target network on the expert's and the network's own moves), e.g. from the cloned weights with
``--set init_weights=lopa/weights/lopa.safetensors``; ``td_weight=0`` keeps the margin loss alone.

``--set agent=NAME`` trains another learned agent of :data:`lopa.planner.agents.LEARNED_AGENTS` the same
way (``lopa-wide``, ``ldqn``, ``dqn``: the baselines on equal terms; ``dqn``'s canvas is the
largest train map's side), and ``--set init_weights=FILE`` starts from a weights file whose
tensors fit the agent's network (e.g. ``lopa-wide`` from LOPA's, whose network it shares).

One loop, top to bottom: label states (expert demonstrations of fresh goals; from
``dagger_start`` on, also the cells the current policy visits on its own greedy rollouts,
labelled by the expert: DAgger) -> store them in a ring buffer -> one gradient step on a
uniform batch -> every ``eval_every_steps`` greedy rollouts on every val set's queries, and the
weights are kept when the combined val score improves -> a checkpoint every
``checkpoint_every_s`` and after each evaluation. The test sets are never read.

Combined val score (:func:`lopa.evaluation.scores.combined_score`, lower is better): over the val
sets, the mean of ``mean_ratio - 1`` plus ``worst_weight`` times the mean of ``worst_ratio - 1``,
where a failed query counts as a ratio of ``fail_ratio``: failures and long detours both cost,
on every family.

The learning rate warms up linearly for ``warmup_steps``, then follows a cosine to
``lr_final`` as ``progress = max(step / max_steps, train_s / time_budget_s)`` goes to 1, so a
run limited by the clock still ends on a small step size; it stops at progress 1.

Files in ``OUT``: ``checkpoint.pt`` (network, optimizer, counters, RNG states, the sample
buffer), ``train.csv`` (every ``log_every`` steps), ``val.csv`` (each evaluation),
``<agent>.safetensors`` + ``<agent>.json`` (the best weights and their sidecar), ``evals/step_<N>.*``
(each evaluation's weights, to choose from with :mod:`lopa.train.select`). ``--resume``
continues from the checkpoint and drops the rows logged after it.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd
import torch
from torch import nn

from lopa.evaluation.evaluate import evaluate_network
from lopa.evaluation.rollout import QueryEvaluator, greedy_rollouts
from lopa.evaluation.scores import FAIL_RATIO, combined_score
from lopa.model.attention import ViewEncoding
from lopa.model.inference import q_function
from lopa.model.spec import AgentSpec, MapTable
from lopa.model.weights import load_tensors, load_weights, save_weights
from lopa.planner.agents import LEARNED_NAMES, training_spec
from lopa.train import common
from lopa.train.demonstrations import Demos, DemoSampler, SamplerConfig, label_cells
from lopa.train.dqfd import expert_actions, margin_loss, td_loss, transitions
from lopa.train.replay import RingCursor
from lopa.train.runlog import CsvLog, draw_val_curves
from terrain.cost import PaperCost
from terrain.mapsets import load_map_set
from terrain.plumbing.command import RESUME_TRAINING, exit_status
from terrain.plumbing.files import save_figure
from terrain.plumbing.text import split_commas

LEVERS = (
    "behaviour cloning from the exact cost-to-go (terrain.graph.cost_to_go)",
    "soft labels from the per-move regret (temperature in flat moves)",
    "impassable moves masked in the loss (and, as always, in the rollout)",
    "oversampling near optimal paths, near the goal and near map edges",
    "DAgger: states visited by the learned policy's own greedy rollouts, labelled by the expert",
    "equal sampling weight per terrain family",
    "linear warm-up and cosine learning-rate decay over the step or time budget",
)
LOSSES = ("cross_entropy", "dqfd")
TRAIN_FIELDS = [
    "step",
    "train_s",
    "samples",
    "lr",
    "loss",
    "top1",
    "regret",
    "dagger_success",
    "dagger_ratio",
]


class CloneError(common.ConfigError):
    """A bad behaviour-cloning option."""


@dataclass(frozen=True)
class CloneConfig:
    """Every knob of a behaviour-cloning run."""

    RESUMABLE: ClassVar[tuple[str, ...]] = common.SUPERVISED_RESUMABLE

    agent: str = "lopa"
    """The learned agent to train (:data:`lopa.planner.agents.LEARNED_NAMES`)."""
    init_weights: str = ""
    """Weights file to start from (empty: a fresh network)."""
    terrain_encoding: str = "relative"
    """How the views write terrain (:class:`lopa.model.attention.ViewEncoding`): ``relative``
    (unbounded, the default) or ``tanh`` (bounded, the ablation); no-go cells are walls either way."""
    loss: str = "cross_entropy"
    """``cross_entropy`` (behaviour cloning on the soft labels) or ``dqfd`` (:mod:`lopa.train.dqfd`)."""
    q_scale: float = 0.03
    """dqfd: flat moves per network output unit (the soft-label temperature: cloned logits are then
    advantages in flat moves)."""
    margin_cap: float = 1.0
    """dqfd: a move's margin is its regret, at most this many flat moves."""
    td_weight: float = 1.0
    """dqfd: weight of the 1-step TD loss (0: the margin loss alone)."""
    gamma: float = 1.0
    """dqfd: discount of the TD target (1: the Cost is undiscounted)."""
    target_sync_steps: int = 500
    """dqfd: the TD target network is the online network copied every this many steps."""
    batch_size: int = 128
    learning_rate: float = 1e-3
    lr_final: float = 5e-5
    warmup_steps: int = 200
    max_steps: int = 60_000
    time_budget_s: float = 3600.0
    """Training time (wall clock, summed over sessions) after which the run stops."""
    max_grad_norm: float = 10.0
    buffer_capacity: int = 16_384
    goals_per_step: int = 2
    """Fresh expert goals labelled per gradient step (each gives about 64 samples)."""
    dagger_start: int = 3_000
    """Step from which the policy's own rollouts are labelled too."""
    dagger_every: int = 50
    dagger_rollouts: int = 16
    dagger_cells: int = 48
    """At most this many visited cells of one rollout are labelled."""
    eval_every_steps: int = 1_500
    eval_max_queries: int = 0
    """Val queries per set (0: all)."""
    rollout_max_steps: int = 0
    """Step limit of the val and DAgger rollouts (0: the planner's step limit)."""
    fail_ratio: float = FAIL_RATIO
    worst_weight: float = 0.1
    keep_eval_weights: bool = True
    """Also write each evaluation's weights to ``OUT/evals/step_<N>.safetensors``
    (for :mod:`lopa.train.select`)."""
    log_every: int = 100
    checkpoint_every_s: float = 300.0
    num_threads: int = 2
    sampler: SamplerConfig = field(default_factory=SamplerConfig)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def with_overrides(self, overrides: dict[str, str]) -> CloneConfig:
        """A copy with fields set from ``KEY=VALUE`` strings; ``sampler.NAME`` sets a sampler field
        (:func:`lopa.train.common.apply_overrides`)."""
        return common.apply_overrides(self, overrides, CloneError)

    def learning_rate_at(self, step: int, progress: float) -> float:
        return common.warmup_cosine(step, progress, self.learning_rate, self.lr_final, self.warmup_steps)


class DemoBuffer:
    """A ring buffer of labelled states; batches are drawn uniformly from what it holds."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.data = Demos(
            np.zeros((capacity, 5), np.int64),
            np.zeros((capacity, 8), np.float32),
            np.zeros((capacity, 8), bool),
            np.zeros((capacity, 8), np.float32),
        )
        self.ring = RingCursor(capacity)

    def __len__(self) -> int:
        return self.ring.count

    def add(self, demos: Demos) -> None:
        n = min(len(demos), self.capacity)
        slots = (self.ring.claim(n) + np.arange(n)) % self.capacity
        for name in Demos.__dataclass_fields__:
            getattr(self.data, name)[slots] = getattr(demos, name)[-n:]

    def sample(self, batch_size: int, rng: np.random.Generator) -> Demos:
        idx = rng.integers(self.ring.count, size=batch_size)
        return Demos(*(getattr(self.data, name)[idx] for name in Demos.__dataclass_fields__))

    def state_dict(self) -> dict[str, Any]:
        n = self.ring.count
        arrays = {
            name: torch.from_numpy(getattr(self.data, name)[:n].copy()) for name in Demos.__dataclass_fields__
        }
        return {**arrays, "next": self.ring.next}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        n = int(state["states"].shape[0])
        for name in Demos.__dataclass_fields__:
            getattr(self.data, name)[:n] = state[name].numpy()
        self.ring.restore(n, int(state["next"]))


def clone_loss(logits: torch.Tensor, targets: torch.Tensor, passable: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of the soft ``targets`` against the logits with impassable moves masked out."""
    masked = logits.masked_fill(~passable, -1e9)
    return -(targets * torch.log_softmax(masked, dim=1)).sum(dim=1).mean()


@dataclass
class Progress:
    step: int = 0
    samples: int = 0
    train_s: float = 0.0
    best_score: float = math.inf
    best_val: dict[str, Any] = field(default_factory=dict)


class CloneTrainer:
    """One behaviour-cloning run into ``out``; see the module docstring."""

    def __init__(
        self,
        config: CloneConfig,
        train_sets: list[str],
        val_sets: list[str],
        out: str | Path,
        seed: int = 0,
        command: str = "",
    ) -> None:
        if config.loss not in LOSSES:
            raise CloneError(f"config field loss: {config.loss!r} is not one of {', '.join(LOSSES)}")
        self.config, self.out, self.seed, self.command = config, Path(out), seed, command
        self.train_sets, self.val_sets = train_sets, val_sets
        self.rng = common.seed_run(seed, config.num_threads)
        self.model = PaperCost()
        maps, weights, self.manifests = [], [], {}
        for name in train_sets:
            map_set = load_map_set(name)
            self.manifests[name] = map_set.manifest_sha256()
            family = [map_set.load(m) for m in map_set.map_names()]
            maps += family
            weights += [1.0 / len(family)] * len(family)  # every family drawn equally often
        self.maps = maps
        self.spec = clone_spec(config.agent, maps, config.terrain_encoding)
        self.table = MapTable.from_maps(maps)
        self.edges = [self.model.edge_costs(m) for m in maps]
        self.passable = [e.passable for e in self.edges]
        self.sampler = DemoSampler(maps, self.edges, np.array(weights), config.sampler, self.model)
        limit = config.eval_max_queries or None
        self.evaluators = {name: QueryEvaluator(load_map_set(name), limit, self.model) for name in val_sets}
        self.network = self.spec.build_network()
        if config.init_weights:
            initial_weights(self.network, Path(config.init_weights), self.spec.view_encoding)
        self.target_network = copy.deepcopy(self.network).eval() if self.uses_td else None
        self.optimizer = torch.optim.Adam(self.network.parameters(), lr=config.learning_rate)
        self.buffer = DemoBuffer(config.buffer_capacity)
        self.progress = Progress()
        self.train_log = CsvLog(self.out / "train.csv", TRAIN_FIELDS)
        val_fields = ["step", "train_s", "samples", "score", "best"]
        for name in val_sets:
            val_fields += [f"{name}.{k}" for k in ("success_rate", "mean_ratio", "worst_ratio")]
        self.val_log = CsvLog(self.out / "val.csv", val_fields)

    # ------------------------------------------------------------------ the loop

    def run(self, resume: bool = False) -> Progress:
        """Train until the step or time budget is spent (continuing a checkpoint if ``resume``)."""
        cfg = self.config
        self.out.mkdir(parents=True, exist_ok=True)
        if resume and self.checkpoint_path.exists():
            self.load()
        else:
            self.train_log.remove()
            self.val_log.remove()
        while len(self.buffer) < min(cfg.buffer_capacity, 16 * cfg.batch_size):
            self.buffer.add(self.sampler.sample(self.rng))
        session_start, start_s = time.perf_counter(), self.progress.train_s
        last_checkpoint = time.perf_counter()
        window: list[tuple[float, float, float]] = []
        dagger = (math.nan, math.nan)
        while self.progress_fraction() < 1.0:
            # collect: fresh expert goals, and the policy's own states from time to time
            for _ in range(cfg.goals_per_step):
                self.buffer.add(self.sampler.sample(self.rng))
            step = self.progress.step
            if step >= cfg.dagger_start and step % cfg.dagger_every == 0:
                demos, dagger = self.dagger_demos()
                self.buffer.add(demos)
            # train
            if self.target_network is not None and step % cfg.target_sync_steps == 0:
                self.target_network.load_state_dict(self.network.state_dict())
            lr = cfg.learning_rate_at(step, self.progress_fraction())
            window.append(self.update(self.buffer.sample(cfg.batch_size, self.rng), lr))
            self.progress.step += 1
            self.progress.samples += cfg.batch_size
            self.progress.train_s = start_s + time.perf_counter() - session_start
            if self.progress.step % cfg.log_every == 0:
                loss, top1, regret = np.mean(window, axis=0)
                p = self.progress
                self.train_log.append(
                    {"step": p.step, "train_s": p.train_s, "samples": p.samples, "lr": lr, "loss": loss,
                     "top1": top1, "regret": regret, "dagger_success": dagger[0], "dagger_ratio": dagger[1]}
                )  # fmt: skip
                window.clear()
            # evaluate, checkpoint
            done = self.progress_fraction() >= 1.0
            if self.progress.step % cfg.eval_every_steps == 0 or done:
                self.evaluate()
                self.save()
                last_checkpoint = time.perf_counter()
            elif time.perf_counter() - last_checkpoint >= cfg.checkpoint_every_s:
                self.save()
                last_checkpoint = time.perf_counter()
        return self.progress

    @property
    def uses_td(self) -> bool:
        """Whether the loss has a TD term, and so a target network."""
        return self.config.loss == "dqfd" and self.config.td_weight > 0

    def progress_fraction(self) -> float:
        cfg = self.config
        return common.step_or_clock(
            self.progress.step, self.progress.train_s, cfg.max_steps, cfg.time_budget_s
        )

    def update(self, batch: Demos, lr: float) -> tuple[float, float, float]:
        """One Adam step on ``batch``.

        Returns the loss, the top-1 agreement with the expert and the mean regret of the
        network's choice, in flat moves."""
        common.set_learning_rate(self.optimizer, lr)
        self.network.train()
        logits = self.network(*self.spec.encoder(self.table, batch.states))
        passable = torch.as_tensor(batch.passable)
        if self.config.loss == "dqfd":
            loss = self.dqfd_loss(logits, batch)
        else:
            loss = clone_loss(logits, torch.as_tensor(batch.targets), passable)
        common.gradient_step(self.optimizer, loss, self.network.parameters(), self.config.max_grad_norm)
        chosen = logits.detach().masked_fill(~passable, -1e9).argmax(dim=1).numpy()
        rows = np.arange(len(chosen))
        top1 = float(np.mean(chosen == batch.targets.argmax(axis=1)))
        return float(loss.item()), top1, float(np.mean(batch.regret[rows, chosen]))

    def dqfd_loss(self, logits: torch.Tensor, batch: Demos) -> torch.Tensor:
        """:mod:`lopa.train.dqfd`'s margin loss plus ``td_weight`` times the 1-step TD loss on the moves
        of the expert and of the network's own greedy choice from every state of ``batch``."""
        cfg = self.config
        q = logits * cfg.q_scale
        passable = torch.as_tensor(batch.passable)
        loss = margin_loss(q, torch.as_tensor(batch.regret), passable, cfg.margin_cap)
        if self.target_network is None:
            return loss
        greedy = q.detach().masked_fill(~passable, -torch.inf).argmax(dim=1).numpy()
        states = np.concatenate([batch.states, batch.states])
        moves = transitions(states, np.concatenate([expert_actions(batch.regret), greedy]), self.edges,
                            self.sampler.units)  # fmt: skip
        with torch.no_grad():
            next_q = self.target_network(*self.spec.encoder(self.table, moves.next_states)) * cfg.q_scale
        return loss + cfg.td_weight * td_loss(torch.cat([q, q]), moves, next_q, cfg.gamma)

    def dagger_demos(self) -> tuple[Demos, tuple[float, float]]:
        """Greedy rollouts of the current policy on fresh train queries, their cells labelled by the expert.

        Returns the labels and the rollouts' (success rate, mean Cost/optimum over successes).
        """
        cfg = self.config
        goals = [self.sampler.goal(self.rng) for _ in range(cfg.dagger_rollouts)]
        starts = [self.sampler.far_start(self.rng, m, to_go, goal, 50) for m, goal, to_go, _ in goals]
        rollouts = greedy_rollouts(
            q_function(self.spec, self.network),
            self.table,
            self.passable,
            [m for m, *_ in goals],
            starts,
            [goal for _, goal, *_ in goals],
            max_steps=cfg.rollout_max_steps or None,
        )
        parts, ratios, wins = [], [], 0
        for (m, goal, to_go, values), start, rollout in zip(goals, starts, rollouts, strict=True):
            cells = np.unique(np.asarray(rollout.walk[:-1] if rollout.success else rollout.walk), axis=0)
            if len(cells) > cfg.dagger_cells:
                cells = cells[self.rng.choice(len(cells), cfg.dagger_cells, replace=False)]
            cells = cells[
                np.isfinite(to_go[cells[:, 0], cells[:, 1]]) & (to_go[cells[:, 0], cells[:, 1]] > 0)
            ]
            parts.append(
                label_cells(
                    m, goal, cells, values, self.edges[m], self.sampler.units[m], cfg.sampler.temperature
                )
            )
            if rollout.success:
                wins += 1
                ratios.append(_path_cost(self.edges[m], rollout.path) / to_go[start])
        return Demos.concat(parts), (wins / len(goals), float(np.mean(ratios)) if ratios else math.nan)

    def evaluate(self) -> None:
        """Greedy rollouts on every val set; the weights are kept when the combined score improves."""
        cfg = self.config
        limit = cfg.rollout_max_steps or None
        results = evaluate_network(self.spec, self.network, self.evaluators, max_steps=limit)
        score = combined_score(results, cfg.fail_ratio, cfg.worst_weight)
        best = score < self.progress.best_score
        val = {name: r.summary() for name, r in results.items()}
        if best:
            self.progress.best_score, self.progress.best_val = score, val
            self.save_best_weights(self.out / f"{self.spec.name}.safetensors", score, val)
        if cfg.keep_eval_weights:
            self.save_best_weights(self.out / "evals" / f"step_{self.progress.step}.safetensors", score, val)
        row = {"step": self.progress.step, "train_s": self.progress.train_s, "samples": self.progress.samples,
               "score": score, "best": best}  # fmt: skip
        for name, summary in val.items():
            row.update({f"{name}.{k}": summary[k] for k in ("success_rate", "mean_ratio", "worst_ratio")})
        self.val_log.append(row)
        title = f"{self.spec.name} behaviour cloning ({self.out.name})"
        curves = draw_val_curves({self.out.name: pd.read_csv(self.val_log.path)}, title)
        save_figure(curves, self.out / "val_curve.png")

    # ------------------------------------------------------------------ files

    @property
    def checkpoint_path(self) -> Path:
        return self.out / "checkpoint.pt"

    def save_best_weights(self, path: Path, score: float, val: dict[str, Any]) -> None:
        p, init = self.progress, self.config.init_weights
        sidecar = common.weights_sidecar(
            self.spec, self.method, self.config, self.seed, self.command,
            levers=list(LEVERS) + ([f"initialised from {init}"] if init else []),
            train_sets=self.train_sets, train_manifest_sha256=self.manifests, val_sets=self.val_sets,
            steps=p.step, samples=p.samples, wall_time_s=round(p.train_s, 1), device="cpu",
            num_threads=self.config.num_threads, val=val, val_score=score,
        )  # fmt: skip
        save_weights(path, self.network.state_dict(), sidecar)

    @property
    def method(self) -> str:
        """How the weights are trained, in words, for the sidecar."""
        if self.config.loss == "cross_entropy":
            return "behaviour cloning from the exact expert with DAgger (lopa.train.clone)"
        td = f" plus 1-step TD (weight {self.config.td_weight})" if self.uses_td else ""
        return (
            f"DQfD-style: large-margin loss on the exact expert's regret{td}, with DAgger (lopa.train.clone)"
        )

    def _target_state(self) -> dict[str, Any]:
        """The TD target network's tensors for the checkpoint (none without a TD loss)."""
        return {} if self.target_network is None else {"target_network": self.target_network.state_dict()}

    def save(self) -> None:
        """The checkpoint (:func:`lopa.train.common.save_run`): counters, config, RNGs, networks,
        optimizer and the sample buffer."""
        state = {
            "network": self.network.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "buffer": self.buffer.state_dict(),
            **self._target_state(),
        }
        state |= common.views_state(self.spec)
        common.save_run(self.checkpoint_path, self.progress, self.config, self.seed, self.rng, **state)

    def load(self) -> None:
        """Continue from the checkpoint; drops the rows logged after it."""
        path = self.checkpoint_path
        views = common.views_state(self.spec).get("view_encoding")
        self.progress, state = common.load_run(path, self.config, Progress, self.rng, CloneError, views)
        self.network.load_state_dict(state["network"])
        if self.target_network is not None:
            self.target_network.load_state_dict(state["target_network"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.buffer.load_state_dict(state["buffer"])
        self.train_log.keep_until("step", self.progress.step)
        self.val_log.keep_until("step", self.progress.step)


def clone_spec(agent: str, maps: list, terrain_encoding: str = "relative") -> AgentSpec:
    """The spec of learned agent ``agent`` for these train maps (``dqn``'s canvas: the largest side),
    its views' terrain written as ``terrain_encoding``."""
    if agent not in LEARNED_NAMES:
        known = ", ".join(LEARNED_NAMES)
        raise CloneError(f"config field agent: {agent!r} is not a learned agent; known: {known}")
    try:
        encoding = ViewEncoding(terrain=terrain_encoding)
    except ValueError as exc:
        raise CloneError(f"config field terrain_encoding: {exc}") from exc
    return training_spec(agent, max(max(m.elevation.shape) for m in maps), encoding)


def initial_weights(network: nn.Module, path: Path, encoding: ViewEncoding | None = None) -> None:
    """Load ``path``'s tensors into ``network``; :class:`CloneError` naming the file if they do not fit,
    or if they were trained on other views than ``encoding`` (the run's): fine-tuning weights that
    read no-go cells as level ground onto views that show them as walls would start the run from a
    network that has learned the wrong meaning of those inputs, an unstated mix of two encodings."""
    if not path.is_file():
        raise CloneError(f"{path}: init_weights file not found")
    tensors, sidecar = load_weights(path)
    trained = ViewEncoding.from_sidecar(sidecar)
    if encoding is not None and trained != encoding:
        raise CloneError(
            f"{path}: init_weights trained on views {trained.to_dict()}, this run trains on "
            f"{encoding.to_dict()}; start from weights of the same encoding"
        )
    load_tensors(network, tensors, path)


def _path_cost(edges, path: list[tuple[int, int]]) -> float:
    """Cost of a path of moves from the priced edges (the moves of a rollout are all passable)."""
    from terrain.moves import action_of

    return float(sum(edges.cost[action_of(a, b), a[0], a[1]] for a, b in zip(path, path[1:], strict=False)))


def build_parser() -> argparse.ArgumentParser:
    return common.trainer_parser("lopa.train.clone", __doc__, "sets, comma-separated")


@exit_status(interrupted=RESUME_TRAINING)
def main(argv: list[str] | None = None) -> None:
    def train(args: argparse.Namespace, overrides: dict[str, str], command: str) -> dict[str, Any]:
        config = CloneConfig().with_overrides(overrides)
        maps, val = split_commas(args.maps), split_commas(args.val)
        progress = CloneTrainer(config, maps, val, args.out, seed=args.seed, command=command).run(args.resume)
        return {"steps": progress.step, "train_s": round(progress.train_s, 1), "score": progress.best_score,
                "val": progress.best_val}  # fmt: skip

    common.run_trainer("lopa.train.clone", build_parser(), argv, train)


if __name__ == "__main__":
    raise SystemExit(main())
