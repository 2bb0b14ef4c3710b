"""Every input a row depends on, recorded beside the row, and what changed since.

A row of ``runs.csv`` is a function of: the map file's bytes, the query's start and goal
cells, the planner's parameter values and model files (weights, their sidecars), a plug-in
planner's source file (the project's own planners are the git commit in ``meta.json``), the
seed, the time limit and the cost model. :func:`row_inputs` writes these down
(``inputs.jsonl``); a resume keeps a stored row only where its record equals the present
inputs, and :func:`first_change` names the first input that differs, for the one-line error
that refuses the resume.

Records hold plain JSON values (lists, not tuples), so a record read back from disk
compares equal to a freshly built one.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

from terrain.cost import CostModel

SHARED_FIELDS: tuple[str, ...] = ("map_sha256", "start", "goal", "seed", "time_limit", "cost_model")
"""Inputs every planner's rows of one query share."""

PLANNER_FIELDS: tuple[str, ...] = ("params", "model_files", "source")
"""Inputs that belong to the row's planner."""


def plain(value: Any) -> Any:
    """``value`` as JSON would give it back (tuples become lists, paths and numpy scalars text or numbers)."""
    return json.loads(json.dumps(value, default=_json_default, sort_keys=True))


def _json_default(value: Any) -> Any:
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    return str(value)


def row_inputs(
    *,
    map_sha256: str,
    start: tuple[int, int],
    goal: tuple[int, int],
    seed: int,
    time_limit: float,
    cost_model: CostModel,
    params: Mapping[str, Any],
    model_files: Mapping[str, str],
    source: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """The fingerprint of one row (see the module docstring); ``model_files`` and ``source``
    (a plug-in planner's module; None for the project's own): file name -> sha256."""
    return plain(
        {
            **({"source": dict(source)} if source else {}),
            "map_sha256": map_sha256,
            "start": [int(start[0]), int(start[1])],
            "goal": [int(goal[0]), int(goal[1])],
            "seed": int(seed),
            "time_limit": float(time_limit),
            "cost_model": asdict(cost_model),
            "params": dict(params),
            "model_files": dict(model_files),
        }
    )


def first_change(
    stored: Mapping[str, Any], now: Mapping[str, Any], fields: tuple[str, ...], where: tuple[str, str, str]
) -> str | None:
    """What differs between a stored record and the present inputs, in words; None if nothing.

    ``where`` is the row's ``(map, query, planner)``, named in the message.
    """
    map_name, query, planner = where
    for name in fields:
        old, new = stored.get(name), now.get(name)
        if old == new:
            continue
        if name == "map_sha256":
            return f"map {map_name}'s file changed (sha256 {_short(old)} then, {_short(new)} now)"
        if name in ("start", "goal"):
            return f"query {query} on map {map_name} has {name} {_cell(new)} now, {_cell(old)} then"
        if name == "seed":
            return _now_then("--seed", new, old)
        if name == "time_limit":
            return _now_then("--time-limit", f"{new:g} s", f"{old if old is None else format(old, 'g')} s")
        key = _first_key(old, new)
        if name == "cost_model":
            return _now_then(f"cost model's {key}", _get(new, key), _get(old, key))
        if name == "params":
            return _now_then(f"planner {planner}'s parameter {key}", _get(new, key), _get(old, key))
        kind = "source file" if name == "source" else "model file"
        old_sha, new_sha = _short(_get(old, key)), _short(_get(new, key))
        return f"planner {planner}'s {kind} {key} changed (sha256 {old_sha} then, {new_sha} now)"
    return None


def _now_then(what: str, new: Any, old: Any) -> str:
    """The words of a changed setting: ``--seed is 5 now, 0 then``."""
    return f"{what} is {new} now, {old} then"


def _first_key(old: Any, new: Any) -> str:
    old, new = old if isinstance(old, dict) else {}, new if isinstance(new, dict) else {}
    return next(k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k))


def _get(record: Any, key: str) -> Any:
    return record.get(key, "unset") if isinstance(record, dict) else "unset"


def _short(digest: Any) -> str:
    return f"{digest[:12]}..." if isinstance(digest, str) and len(digest) > 12 else str(digest)


def _cell(cell: Any) -> str:
    return f"({cell[0]}, {cell[1]})" if isinstance(cell, list) and len(cell) == 2 else str(cell)
