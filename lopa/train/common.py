"""What both trainers (:mod:`lopa.train.dqn`, :mod:`lopa.train.clone`) share around their loops.

* **the command line**: ``--maps``, ``--val``, ``--out``, ``--seed``, ``--set KEY=VALUE`` and
  ``--resume`` (:func:`trainer_parser`; :func:`run_trainer` prints the result, and errors are
  one line as in every command, :mod:`terrain.plumbing.command`), the ``--set`` values read into a config
  (:func:`apply_overrides`: ``KEY`` is a field, ``SECTION.KEY`` a field of a nested config;
  values are parsed to the field's type) and the command recorded in the weights' sidecar
  (:func:`command_line`);
* **checkpoints in one format**: the run's counters (its ``Progress`` dataclass, field by field),
  ``config`` (a dict), ``seed``, the numpy and torch RNG states, plus what the algorithm adds
  (networks, optimizer, replay). :func:`load_run` refuses a checkpoint whose config differs in a
  field outside the config's ``RESUMABLE`` list (the fields a resumed run may change: its length
  and how it uses the machine), and still reads the checkpoints of ``lopa.train.clone`` written
  before this format (config and best val results as JSON strings);
* **the weights' sidecar** (:func:`weights_sidecar`): what the planner needs to build the
  network, and how the weights were trained;
* **the gradient step** (:func:`set_learning_rate`, :func:`gradient_step`): Adam's step size set by
  the schedule, and one step on a loss with the gradient's norm clipped.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import shlex
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
from torch import nn

from lopa.model.spec import AgentSpec
from lopa.train.runlog import load_checkpoint, save_checkpoint
from terrain.plumbing.command import OneLineParser, parse_command
from terrain.plumbing.errors import LopaBenchError
from terrain.plumbing.provenance import git_commit
from terrain.plumbing.text import parse_bool

C = TypeVar("C")
P = TypeVar("P")


class ConfigError(LopaBenchError, ValueError):
    """A training configuration is inconsistent or names an unknown field or preset."""


# ----------------------------------------------------------------------------------- the CLI


def add_set_option(parser: argparse.ArgumentParser, example: str = "") -> None:
    """Add the repeatable ``--set KEY=VALUE`` option that overrides a config field (every trainer CLI)."""
    text = "override a config field" + (f", e.g. {example}" if example else "") + "; repeatable"
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=text)


def trainer_parser(module: str, doc: str, sets: str, set_example: str = "") -> argparse.ArgumentParser:
    """The command line every trainer shares: ``--maps`` and ``--val`` (``sets`` says how many),
    ``--out``, ``--seed``, ``--set`` and ``--resume``; ``doc``'s first line describes it."""
    parser = OneLineParser(prog=f"python -m {module}", description=doc.splitlines()[0])
    parser.add_argument("--maps", default="train", help=f"training map {sets}")
    parser.add_argument("--val", default="val", help=f"validation map {sets}, for picking the best weights")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--seed", type=int, default=0)
    add_set_option(parser, set_example)
    parser.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt if present")
    return parser


def run_trainer(
    module: str,
    parser: argparse.ArgumentParser,
    argv: Sequence[str] | None,
    train: Callable[[argparse.Namespace, dict[str, str], str], dict[str, Any]],
) -> None:
    """A trainer CLI (``python -m module``, its ``main`` decorated with
    :func:`terrain.plumbing.command.exit_status`): parse ``argv`` (default: the process's arguments), call
    ``train(args, overrides, command)`` with the ``--set`` values (:func:`parse_set_options`) and the
    sidecar's command (:func:`command_line`) and print what it returns as JSON."""
    args, command = parse_command(parser, module, argv)
    print(json.dumps(train(args, parse_set_options(args.set), command_line(command))))


def parse_set_options(items: Sequence[str]) -> dict[str, str]:
    """The ``--set`` values as ``{KEY: VALUE}``; :class:`ConfigError` naming an item without ``=``."""
    bad = [item for item in items if "=" not in item]
    if bad:
        raise ConfigError(f"--set takes KEY=VALUE, got {bad[0]!r}")
    return dict(item.split("=", 1) for item in items)


def apply_overrides(config: C, overrides: Mapping[str, str], error: type[Exception] = ConfigError) -> C:
    """A copy of the frozen dataclass ``config`` with fields set from ``KEY=VALUE`` strings.

    ``SECTION.KEY`` sets a field of the nested dataclass ``SECTION``; a value is parsed to its
    field's type (:func:`terrain.plumbing.text.parse_bool` for a bool). ``error`` names the field."""
    top: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for key, text in overrides.items():
        section, _, name = key.rpartition(".")
        target = getattr(config, section, None) if section else config
        names = {f.name for f in dataclasses.fields(target)} if dataclasses.is_dataclass(target) else set()
        names -= {n for n in names if dataclasses.is_dataclass(getattr(target, n))}
        if name not in names:
            raise error(f"unknown config field {key!r}; fields: {', '.join(sorted(names))}")
        kind = type(getattr(target, name))
        try:
            value = parse_bool(text) if kind is bool else kind(text)
        except ValueError as exc:
            raise error(f"config field {key}: cannot read {text!r} as {kind.__name__}") from exc
        (nested.setdefault(section, {}) if section else top)[name] = value
    for section, values in nested.items():
        top[section] = dataclasses.replace(getattr(config, section), **values)
    return dataclasses.replace(config, **top)


def command_line(command: Sequence[str]) -> str:
    """The command that trains these weights from scratch, for the sidecar: ``command``
    (:func:`terrain.plumbing.command.parse_command`'s) without ``--resume``."""
    return shlex.join(a for a in command if a != "--resume")


# ----------------------------------------------------------------------------------- checkpoints


def seed_run(seed: int, num_threads: int) -> np.random.Generator:
    """Start a run: torch's thread count and seed set, and the run's numpy generator from ``seed``
    (the two RNGs a checkpoint saves and :func:`load_run` restores)."""
    torch.set_num_threads(num_threads)
    torch.manual_seed(seed)
    return np.random.default_rng(seed)


def save_run(
    path: Path, progress: Any, config: Any, seed: int, rng: np.random.Generator, **state: Any
) -> None:
    """Write the run's checkpoint (module docstring): ``progress``'s fields, the config, the seed,
    both RNG states and the algorithm's ``state``."""
    save_checkpoint(
        path,
        {
            **dataclasses.asdict(progress),
            "config": config.to_dict(),
            "seed": seed,
            "rng": rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            **state,
        },
    )


SUPERVISED_RESUMABLE: tuple[str, ...] = (
    "max_steps", "time_budget_s", "num_threads", "checkpoint_every_s", "eval_every_steps",
)  # fmt: skip
"""The ``RESUMABLE`` fields of the step-or-clock supervised trainers (:mod:`lopa.train.clone`,
:mod:`lopa.train.heuristic`): a resumed run may change its length and how it uses the machine."""


def warmup_cosine(
    step: int, progress: float, learning_rate: float, lr_final: float, warmup_steps: int
) -> float:
    """The supervised trainers' learning rate: a linear warm-up over ``warmup_steps``, then a cosine
    from ``learning_rate`` to ``lr_final`` as ``progress`` (0..1, clipped) goes to 1."""
    if step < warmup_steps:
        return learning_rate * (step + 1) / warmup_steps
    p = min(1.0, max(0.0, progress))
    return lr_final + 0.5 * (learning_rate - lr_final) * (1.0 + math.cos(math.pi * p))


def step_or_clock(step: int, train_s: float, max_steps: int, time_budget_s: float) -> float:
    """A run's progress: the larger of its share of the step budget and of the clock budget."""
    return max(step / max_steps, train_s / time_budget_s)


def views_state(spec: AgentSpec) -> dict[str, Any]:
    """``{"view_encoding": ...}`` for a checkpoint of an agent with LOPA's views, else nothing."""
    return {"view_encoding": spec.view_encoding.to_dict()} if spec.view_encoding is not None else {}


def checkpoint_config(state: Mapping[str, Any]) -> dict[str, Any]:
    """The config a checkpoint was written with (a JSON string in early ``lopa.train.clone`` ones)."""
    config = state["config"]
    return json.loads(config) if isinstance(config, str) else dict(config)


def load_run(
    path: Path,
    config: Any,
    progress_type: type[P],
    rng: np.random.Generator,
    error: type[Exception] = ConfigError,
    views: dict[str, str] | None = None,
) -> tuple[P, dict[str, Any]]:
    """Read the checkpoint at ``path`` for a run of ``config``: restores both RNGs, returns the
    counters as ``progress_type`` and the whole state (for the algorithm's own parts).

    ``error`` (naming the file and the fields) when the configs differ outside ``config.RESUMABLE``
    (a field the checkpoint does not know, added since it was written, had its default then), or
    when the checkpoint's ``view_encoding`` (saved by the trainers in its state) is not ``views``,
    the agent's encoding now: a resumed run never changes the views it trains on."""
    state = load_checkpoint(path)
    saved = {**type(config)().to_dict(), **checkpoint_config(state)}
    current = config.to_dict()
    changed = sorted(k for k in current if k not in config.RESUMABLE and saved.get(k) != current[k])
    if changed:
        raise error(f"{path}: config differs from the checkpoint's in {changed}")
    rng.bit_generator.state = state["rng"]
    torch.set_rng_state(state["torch_rng"])
    counters = {f.name: state[f.name] for f in dataclasses.fields(progress_type)}
    trained = state.get("view_encoding")  # checkpoints since 2026-12-22 name the views they train on
    if views is not None and trained is not None and dict(trained) != views:
        raise error(f"{path}: the run trained on views {dict(trained)}; this one would show {views}")
    if isinstance(counters.get("best_val"), str):  # early lopa.train.clone checkpoints
        counters["best_val"] = json.loads(counters["best_val"])
    return progress_type(**counters), state


# ----------------------------------------------------------------------------------- the gradient step


def set_learning_rate(optimizer: torch.optim.Optimizer, learning_rate: float) -> None:
    """Set the step size of every parameter group of ``optimizer`` (the trainers follow a schedule)."""
    for group in optimizer.param_groups:
        group["lr"] = learning_rate


def gradient_step(
    optimizer: torch.optim.Optimizer,
    loss: torch.Tensor,
    parameters: Iterable[torch.Tensor],
    max_grad_norm: float,
) -> None:
    """One ``optimizer`` step down ``loss``'s gradient, its norm over ``parameters`` clipped to
    ``max_grad_norm``: the update both trainers make, written once so they cannot drift apart."""
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    nn.utils.clip_grad_norm_(parameters, max_grad_norm)
    optimizer.step()


# ----------------------------------------------------------------------------------- the sidecar


def weights_sidecar(spec: AgentSpec, method: str, config: Any, seed: int, command: str, **run: Any) -> dict:
    """The sidecar of weights trained for ``spec``'s agent: how to build its network, ``method`` in
    words, the config, seed, torch version, command and the git commit of the code that trained them
    (``-dirty`` when it had local changes), and the run's own facts (``run``)."""
    return {
        "planner": spec.name,
        "network_class": spec.network_class.__name__,
        "network_kwargs": spec.network_kwargs,
        "method": method,
        "config": config.to_dict(),
        "seed": seed,
        "torch_version": torch.__version__,
        "command": command,
        "git_commit": git_commit(),
        **({"view_encoding": spec.view_encoding.to_dict()} if spec.view_encoding is not None else {}),
        **run,
    }
