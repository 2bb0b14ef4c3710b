"""Train LOPA: ``python -m lopa.train --maps train --val val --config cpu --out DIR --seed 0``.

The loop steps ``n_envs`` environments together (one batched forward pass picks the network
actions of all of them), stores compact transitions in prioritized replay (plus a small
buffer of transitions that reach the target, see :mod:`lopa.config`), runs a training round
of ``batches_per_training`` Double-DQN steps each time ``train_every_episodes`` more
episodes have finished, and every ``eval_every_episodes`` rolls the greedy policy out on the
validation queries. The best validation score (success rate, then mean Cost/optimum) is
kept as ``DIR/<name>.safetensors`` + ``DIR/<name>.json``; the test set is never read.

Files in ``DIR``: ``checkpoint.pt`` (networks, optimizer, counters, RNG states and both
replay buffers, so a resumed run trains on the transitions it had; written atomically every
``checkpoint_every_s`` and after each evaluation), ``episodes.csv`` (one row per episode),
``eval.csv`` (one row per evaluation), ``curve.png`` (the training curve, redrawn at each
checkpoint).

``--resume`` continues from ``DIR/checkpoint.pt`` when it exists (else starts afresh): the
networks, optimizer, counters and the exploration/replay generator continue; episodes logged
after the checkpoint are dropped from the CSV and replayed; the environments are reseeded
from the seed and the episode count, so a resumed run is a faithful continuation, not a
bit-identical replay.
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from lopa.agent import STATE_DIM, AgentSpec, DQNAgent, MapTable, compact_states, lopa_spec
from lopa.config import RESUMABLE_CHANGES, ConfigError, TrainConfig, get_config
from lopa.evaluate import EvalResult, QueryEvaluator
from lopa.exploration import (
    NETWORK,
    ExplorationProbs,
    expert_action,
    exploration_probs,
    greedy_action,
    hybrid_actions,
)
from lopa.replay import PrioritizedReplayBuffer
from lopa.weights import save_weights
from terrain.cost import CostModel, EdgeCosts
from terrain.env import TerrainEnv
from terrain.errors import LopaBenchError
from terrain.graph import best_moves, cost_to_go
from terrain.mapsets import load_map_set

EPISODE_FIELDS = [
    "episode", "map", "return", "steps", "success", "path_cost", "optimum", "ratio",
    "p_random", "p_heuristic", "p_network", "network_share", "loss", "updates", "wall_s",
]  # fmt: skip
EVAL_FIELDS = ["episode", "updates", "wall_s", "n_queries", "success_rate", "mean_ratio", "best"]


@dataclass
class EpisodeState:
    """What one environment's running episode has gathered so far."""

    optimum: float
    best: np.ndarray | None
    ret: float = 0.0
    network_steps: int = 0


@dataclass
class Progress:
    """Counters that a checkpoint saves."""

    episode: int = 0
    env_steps: int = 0
    wall_s: float = 0.0
    best_score: list[float] = field(default_factory=lambda: [-1.0, -np.inf])
    best_val: dict[str, float] = field(default_factory=dict)


class Trainer:
    """One training run into ``out``; see the module docstring."""

    def __init__(
        self,
        config: TrainConfig,
        train_maps: str,
        val_maps: str,
        out: str | Path,
        seed: int = 0,
        spec: AgentSpec | None = None,
        command: str = "",
    ) -> None:
        self.config = config
        self.spec = spec or lopa_spec()
        self.out = Path(out)
        self.seed = seed
        self.command = command
        torch.set_num_threads(config.num_threads)
        torch.manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self.model = CostModel()
        train_set = load_map_set(train_maps)
        self.train_manifest = train_set.manifest_sha256()
        self.maps = [train_set.load(name) for name in train_set.map_names()]
        self.table = MapTable.from_maps(self.maps)
        self.edges: list[EdgeCosts] = [self.model.edge_costs(m) for m in self.maps]
        self.evaluator = QueryEvaluator(load_map_set(val_maps), config.eval_max_queries, self.model)
        self.agent = DQNAgent(self.spec, config)
        self.replay = PrioritizedReplayBuffer(config.replay_capacity, STATE_DIM, alpha=config.per_alpha)
        self.goal_replay = PrioritizedReplayBuffer(
            config.target_replay_capacity, STATE_DIM, alpha=config.per_alpha
        )
        self.envs = [
            TerrainEnv(self.maps, max_steps=config.max_steps, cost_model=self.model)
            for _ in range(config.n_envs)
        ]
        self.progress = Progress()
        self.losses: list[float] = []

    # ------------------------------------------------------------------ checkpoints

    @property
    def checkpoint_path(self) -> Path:
        return self.out / "checkpoint.pt"

    def save_checkpoint(self) -> None:
        """Atomic ``torch.save`` of tensors and plain values only (loadable with weights_only)."""
        state = {
            "agent": self.agent.state_dict(),
            "episode": self.progress.episode,
            "env_steps": self.progress.env_steps,
            "wall_s": self.progress.wall_s,
            "best_score": list(self.progress.best_score),
            "best_val": dict(self.progress.best_val),
            "rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "config": self.config.to_dict(),
            "seed": self.seed,
            "replay": self.replay.state_dict(),
            "goal_replay": self.goal_replay.state_dict(),
        }
        tmp = self.checkpoint_path.with_name("checkpoint.pt.tmp")
        torch.save(state, tmp)
        tmp.replace(self.checkpoint_path)
        self.plot_curve()

    def load_checkpoint(self) -> None:
        try:
            state = torch.load(self.checkpoint_path, weights_only=True)
        except Exception as exc:  # torch raises several types for a corrupt file
            raise LopaBenchError(
                f"{self.checkpoint_path}: cannot resume, corrupt checkpoint ({exc})"
            ) from exc
        current = {k: v for k, v in self.config.to_dict().items() if k not in RESUMABLE_CHANGES}
        # a field newer than the checkpoint takes its current value (the checkpoint ran without it)
        saved = {k: state["config"].get(k, v) for k, v in current.items()}
        if saved != current:
            changed = sorted(k for k in current if saved.get(k) != current[k])
            raise ConfigError(f"{self.checkpoint_path}: config differs from the checkpoint's in {changed}")
        self.agent.load_state_dict(state["agent"])
        self.progress = Progress(
            episode=int(state["episode"]),
            env_steps=int(state["env_steps"]),
            wall_s=float(state["wall_s"]),
            best_score=[float(x) for x in state["best_score"]],
            best_val=dict(state["best_val"]),
        )
        if "replay" in state:  # checkpoints written before the buffers were saved refill them instead
            self.replay.load_state_dict(state["replay"])
            self.goal_replay.load_state_dict(state["goal_replay"])
        self.rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        _truncate_csv(self.out / "episodes.csv", self.progress.episode)
        _truncate_csv(self.out / "eval.csv", self.progress.episode)

    # ------------------------------------------------------------------ logging

    def _log(self, name: str, fields: list[str], row: dict[str, Any]) -> None:
        path = self.out / name
        new = not path.exists()
        with path.open("a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=fields)
            if new:
                writer.writeheader()
            writer.writerow({k: _fmt(row.get(k, "")) for k in fields})

    def plot_curve(self) -> None:
        """``curve.png``: rolling success, Cost/optimum and return per episode, and val evaluations."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import pandas as pd

        episodes_csv, eval_csv = self.out / "episodes.csv", self.out / "eval.csv"
        if not episodes_csv.exists():
            return
        df = pd.read_csv(episodes_csv)
        window = max(1, min(200, len(df) // 10))
        fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
        axes[0].plot(df["episode"], df["success"].astype(float).rolling(window).mean(), label="train")
        axes[1].plot(df["episode"], df["ratio"].rolling(window, min_periods=1).median(), label="train")
        axes[2].plot(df["episode"], df["return"].rolling(window).mean())
        if eval_csv.exists():
            ev = pd.read_csv(eval_csv)
            axes[0].plot(ev["episode"], ev["success_rate"], "o-", label="val (greedy)")
            axes[1].plot(ev["episode"], ev["mean_ratio"], "o-", label="val (greedy)")
        axes[0].set_ylabel("success rate")
        axes[1].set_ylabel("Cost / optimum")
        axes[2].set_ylabel(f"return (mean of {window})")
        axes[2].set_xlabel("episode")
        for ax in axes[:2]:
            ax.legend()
        fig.suptitle(f"{self.spec.name} training ({self.out.name})")
        fig.tight_layout()
        fig.savefig(self.out / "curve.png.tmp.png", dpi=100)
        plt.close(fig)
        (self.out / "curve.png.tmp.png").replace(self.out / "curve.png")

    # ------------------------------------------------------------------ the loop

    def _start_episode(self, i: int, seed: int | None = None) -> EpisodeState:
        env = self.envs[i]
        env.reset(seed=seed)
        terrain = self.maps[env.map_index]
        edges = self.edges[env.map_index]
        to_go = cost_to_go(terrain, env.target, self.model, edges)
        best = best_moves(terrain, to_go, self.model, edges) if self.config.heuristic == "expert" else None
        return EpisodeState(optimum=float(to_go[env.agent]), best=best)

    def _heuristic_actions(self, episodes: list[EpisodeState]) -> tuple[np.ndarray, np.ndarray]:
        passable = np.empty((len(self.envs), 8), dtype=bool)
        heuristic = np.empty(len(self.envs), dtype=np.int64)
        for i, env in enumerate(self.envs):
            r, c = env.agent
            edges = self.edges[env.map_index]
            passable[i] = edges.passable[:, r, c]
            if episodes[i].best is not None:
                heuristic[i] = expert_action(episodes[i].best, env.agent)
            else:
                heuristic[i] = greedy_action(passable[i], edges.cost[:, r, c], env.agent, env.target)
        return passable, heuristic

    def _states(self) -> np.ndarray:
        return compact_states(
            np.array([env.map_index for env in self.envs]),
            np.array([env.agent for env in self.envs]),
            np.array([env.target for env in self.envs]),
        )

    def train_round(self, progress_fraction: float) -> None:
        """``batches_per_training`` gradient steps on prioritized samples, target experiences mixed in."""
        config = self.config
        beta = config.per_beta_start + (1.0 - config.per_beta_start) * min(1.0, progress_fraction)
        self.agent.set_learning_rate(config.learning_rate_at(progress_fraction))
        for _ in range(config.batches_per_training):
            n_goal = min(config.target_batch_size, len(self.goal_replay))
            parts = [(self.replay, self.replay.sample(config.batch_size - n_goal, beta, self.rng))]
            if n_goal:
                parts.append((self.goal_replay, self.goal_replay.sample(n_goal, beta, self.rng)))
            stats = self.agent.update(
                self.table,
                np.concatenate([p.states for _, p in parts]),
                np.concatenate([p.actions for _, p in parts]),
                np.concatenate([p.rewards for _, p in parts]),
                np.concatenate([p.next_states for _, p in parts]),
                np.concatenate([p.terminated for _, p in parts]),
                np.concatenate([p.weights for _, p in parts]),
            )
            offset = 0
            for buffer, sample in parts:
                k = len(sample.indices)
                buffer.update_priorities(sample.indices, stats.td_errors[offset : offset + k])
                offset += k
            self.losses.append(stats.loss)

    def evaluate(self) -> EvalResult:
        """Greedy rollouts on val; keeps the weights when they beat the best so far."""
        result = self.evaluator.evaluate(self.agent.q_values)
        best = list(result.score()) > self.progress.best_score
        if best:
            self.progress.best_score = list(result.score())
            self.progress.best_val = result.summary()
            self.save_best_weights(result)
        self._log(
            "eval.csv",
            EVAL_FIELDS,
            {
                "episode": self.progress.episode,
                "updates": self.agent.updates,
                "wall_s": self.progress.wall_s,
                **result.summary(),
                "best": best,
            },
        )
        return result

    def save_best_weights(self, result: EvalResult) -> None:
        sidecar = {
            "planner": self.spec.name,
            "network_class": self.spec.network_class.__name__,
            "network_kwargs": self.spec.network_kwargs,
            "config": self.config.to_dict(),
            "seed": self.seed,
            "train_manifest_sha256": self.train_manifest,
            "episodes": self.progress.episode,
            "updates": self.agent.updates,
            "env_steps": self.progress.env_steps,
            "wall_time_s": round(self.progress.wall_s, 1),
            "device": str(self.agent.device),
            "torch_version": torch.__version__,
            "val": result.summary(),
            "command": self.command,
        }
        save_weights(self.out / f"{self.spec.name}.safetensors", self.agent.online.state_dict(), sidecar)

    def run(self, resume: bool = False) -> Progress:
        """Train to ``config.episodes`` (continuing a checkpoint if ``resume``); returns the counters."""
        config = self.config
        self.out.mkdir(parents=True, exist_ok=True)
        if resume and self.checkpoint_path.exists():
            self.load_checkpoint()
        else:
            for stale in ("episodes.csv", "eval.csv"):
                (self.out / stale).unlink(missing_ok=True)
        base_seed = self.seed * 1_000_003 + self.progress.episode
        episodes = [self._start_episode(i, seed=base_seed + i) for i in range(len(self.envs))]
        start_wall = time.perf_counter() - self.progress.wall_s
        last_checkpoint = time.perf_counter()
        next_train = self.progress.episode + config.train_every_episodes
        next_eval = (self.progress.episode // config.eval_every_episodes + 1) * config.eval_every_episodes
        bar = tqdm(total=config.episodes, initial=self.progress.episode, desc=self.spec.name, unit="ep")
        while self.progress.episode < config.episodes:
            probs = exploration_probs(config, self.progress.episode)
            states = self._states()
            passable, heuristic = self._heuristic_actions(episodes)
            actions, sources = hybrid_actions(
                probs,
                self.rng,
                passable,
                heuristic,
                lambda idx, s=states: self.agent.greedy_actions(self.table, s[idx]),
            )
            finished = self._step_envs(states, actions, sources, episodes, probs, start_wall, bar)
            if finished == 0:
                continue
            if self.progress.episode >= next_train:
                if len(self.replay) >= max(config.learning_starts, config.batch_size):
                    self.train_round(self.progress.episode / config.episodes)
                next_train = self.progress.episode + config.train_every_episodes
            self.progress.wall_s = time.perf_counter() - start_wall
            if self.progress.episode >= next_eval or self.progress.episode >= config.episodes:
                result = self.evaluate()
                bar.set_postfix(
                    val_success=f"{result.success_rate:.2f}", val_ratio=f"{result.mean_ratio:.3f}"
                )
                next_eval += config.eval_every_episodes
                self.save_checkpoint()
                last_checkpoint = time.perf_counter()
            elif time.perf_counter() - last_checkpoint >= config.checkpoint_every_s:
                self.save_checkpoint()
                last_checkpoint = time.perf_counter()
        bar.close()
        self.progress.wall_s = time.perf_counter() - start_wall
        self.save_checkpoint()
        return self.progress

    def _step_envs(
        self,
        states: np.ndarray,
        actions: np.ndarray,
        sources: np.ndarray,
        episodes: list[EpisodeState],
        probs: ExplorationProbs,
        start_wall: float,
        bar: tqdm,
    ) -> int:
        """Step every environment once, store the transitions, log and restart finished episodes."""
        finished = 0
        for i, env in enumerate(self.envs):
            _, reward, terminated, truncated, info = env.step(int(actions[i]))
            next_state = compact_states(
                np.array([env.map_index]), np.array([env.agent]), np.array([env.target])
            )
            self.replay.add(states[i], int(actions[i]), float(reward), next_state[0], bool(terminated))
            if terminated:
                self.goal_replay.add(states[i], int(actions[i]), float(reward), next_state[0], True)
            episode = episodes[i]
            episode.ret += float(reward)
            episode.network_steps += int(sources[i] == NETWORK)
            self.progress.env_steps += 1
            if not (terminated or truncated):
                continue
            success = bool(info["is_success"])
            ratio = info["path_cost"] / episode.optimum if success and episode.optimum > 0 else ""
            self._log(
                "episodes.csv",
                EPISODE_FIELDS,
                {
                    "episode": self.progress.episode,
                    "map": info["map_name"],
                    "return": episode.ret,
                    "steps": env.steps,
                    "success": success,
                    "path_cost": info["path_cost"] if success else "",
                    "optimum": episode.optimum,
                    "ratio": ratio,
                    "p_random": probs.random,
                    "p_heuristic": probs.heuristic,
                    "p_network": probs.network,
                    "network_share": episode.network_steps / max(1, env.steps),
                    "loss": float(np.mean(self.losses)) if self.losses else "",
                    "updates": self.agent.updates,
                    "wall_s": time.perf_counter() - start_wall,
                },
            )
            self.losses.clear()
            self.progress.episode += 1
            finished += 1
            bar.update(1)
            episodes[i] = self._start_episode(i)
        return finished


def _fmt(value: Any) -> Any:
    return f"{value:.6g}" if isinstance(value, float) else value


def _truncate_csv(path: Path, episodes_done: int) -> None:
    """Drop rows logged after the checkpoint (episode > episodes_done in eval.csv, >= in
    episodes.csv, whose ``episode`` is the 0-based index of the episode); they will be redone."""
    if not path.exists():
        return
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        fields = list(reader.fieldnames or [])
        rows = list(reader)
    limit = episodes_done + 1 if path.name == "eval.csv" else episodes_done
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows(row for row in rows if int(row["episode"]) < limit)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m lopa.train", description=__doc__.splitlines()[0])
    parser.add_argument("--maps", default="train", help="training map set (name or folder)")
    parser.add_argument("--val", default="val", help="validation map set, for picking the best weights")
    parser.add_argument("--config", default="cpu", help="preset: paper or cpu")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--agent", default="lopa", choices=("lopa", "dqn", "ldqn"), help="agent to train (default lopa)"
    )
    parser.add_argument("--episodes", type=int, help="override the preset's episode count")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a config field"
    )
    parser.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt if present")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    try:
        if any("=" not in item for item in args.set):
            raise ConfigError(f"--set takes KEY=VALUE, got {args.set}")
        overrides = dict(item.split("=", 1) for item in args.set)
        if args.episodes is not None:
            overrides["episodes"] = str(args.episodes)
        config = get_config(args.config).with_overrides(overrides)
        reproduce = [a for a in argv if a != "--resume"]
        command = shlex.join(["python", "-m", "lopa.train", *reproduce])
        from lopa.baselines import agent_spec

        spec = agent_spec(args.agent)
        trainer = Trainer(config, args.maps, args.val, args.out, seed=args.seed, spec=spec, command=command)
        progress = trainer.run(resume=args.resume)
    except LopaBenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(
        json.dumps({"episodes": progress.episode, "wall_s": round(progress.wall_s, 1), **progress.best_val})
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
