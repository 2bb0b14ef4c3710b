"""``meta.json``: what a result depends on, so anyone can tell whether two runs are comparable.

It records the command line, seed and options, package versions, the git commit of the code,
the CPU and the timing protocol (timings mean nothing without them), and the sha256 of every map
file and model file the run read. Package versions come from the installed distributions'
metadata, so no heavy package (torch) is imported just to ask its version.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import platform
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from bench.harness.memory import allowed_cores, pinning_in_force
from bench.harness.runner import TIMING_PROTOCOL
from terrain.plumbing.files import atomic_write_text, sha256_file
from terrain.plumbing.provenance import git_commit

PACKAGES: tuple[str, ...] = ("numpy", "scipy", "numba", "torch", "gymnasium", "ompl", "pandas", "matplotlib")
REPO_ROOT = Path(__file__).resolve().parents[2]
"""The checkout this code runs from: paths inside it are recorded relative to it."""


def portable_path(path: str | Path) -> str:
    """``path`` relative to the checkout when it lies inside it (so a committed ``meta.json``
    names no machine's directories), else absolute."""
    resolved = Path(path).resolve()
    try:
        return resolved.relative_to(REPO_ROOT).as_posix()
    except ValueError:
        return str(resolved)


def python_executable() -> str:
    """The interpreter that ran: relative to the checkout when it lies inside it (``.venv/bin/python``,
    its symlink not followed), else its file name alone, so that no machine's directories are named."""
    executable = Path(sys.executable).absolute()
    try:
        return executable.relative_to(REPO_ROOT).as_posix()
    except ValueError:
        return executable.name


def package_versions(packages: Iterable[str] = PACKAGES) -> dict[str, str | None]:
    """Installed version of each package (``None`` if not installed), plus ``python``."""
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in packages:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def cpu_model() -> str:
    """The CPU's model name from ``/proc/cpuinfo``, else what :mod:`platform` knows."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


PROJECT_PACKAGES: tuple[str, ...] = ("terrain", "planners", "lopa", "bench")
"""The project's own packages: their code is ``git_commit``, not a per-planner source hash."""


def source_files(planner_class: type) -> dict[str, str]:
    """A plug-in planner's module file name -> sha256 (so a resume sees its code change); empty
    for the project's own planners and for a class whose module has no file."""
    module = sys.modules.get(planner_class.__module__)
    path = getattr(module, "__file__", None)
    if planner_class.__module__.split(".")[0] in PROJECT_PACKAGES or not path or not Path(path).is_file():
        return {}
    return {Path(path).name: sha256_file(path)}


def build_meta(
    *,
    command: list[str],
    options: dict[str, Any],
    map_files: dict[str, str],
    planners: dict[str, dict[str, Any]],
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``meta.json`` object.

    ``map_files`` maps a map file to its sha256; ``planners`` maps a planner to the
    ``params`` and ``model_files`` (file -> sha256) its rows were computed with. Both come
    from the rows' own input records, so they describe every row in the folder, resumed or not.
    """
    return {
        "command": command,
        "options": options,
        "seed": options.get("seed"),
        "packages": package_versions(),
        "git_commit": git_commit(),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python_executable": python_executable(),
        "map_files": dict(sorted(map_files.items())),
        "planners": {name: planners[name] for name in sorted(planners)},
        "model_files": {name: planners[name].get("model_files", {}) for name in sorted(planners)},
        "timing": {
            **TIMING_PROTOCOL,
            "allowed_cores": allowed_cores(),
            "pinned": not options.get("scheduler") and pinning_in_force(int(options.get("workers") or 1)),
        },
        **(extra or {}),
    }


def write_meta(path: str | Path, meta: dict[str, Any]) -> Path:
    """Write ``meta`` as indented, key-sorted JSON, atomically."""
    return atomic_write_text(path, json.dumps(meta, indent=2, sort_keys=True, default=str) + "\n")
