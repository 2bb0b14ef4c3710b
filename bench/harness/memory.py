"""A worker's peak resident memory and its core: the two facts of the timing protocol about the process.

``peak_rss_mb`` is what ``runs.csv``'s column of that name holds (contract section 5.1): the
largest resident set the calling process has had since it started, in MB (2**20 bytes), from
``getrusage``. A worker is forked from the harness, so its figure counts the pages it shares with
the harness (the imported libraries, the planners built before the fork, the maps of the run's
jobs at that moment) as well as its own, and a worker serves query after query: the figure of a
row is the worker's peak up to and including that row, never less than an earlier row's.

``pin_to_core`` binds a worker to one core of those the harness may use, worker ``i`` to the
``i``-th of them, so that a worker's times do not move between cores mid-query. The pool pins only
when it has no more workers than allowed cores (:func:`pinning_in_force`), so two of its workers
never share a core. Two harnesses started side by side both pin from the first allowed core: give
each its own cores (``taskset -c 1 python -m bench.run ...``; :func:`allowed_cores` respects it).
"""

from __future__ import annotations

import os
import resource
import sys

_RSS_UNIT_BYTES = 1 if sys.platform == "darwin" else 1024
"""``ru_maxrss`` is in bytes on macOS and in KiB on Linux and the BSDs."""


def peak_rss_mb() -> float:
    """The peak resident set of this process since it started, MB, to 0.1 MB."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * _RSS_UNIT_BYTES
    return round(peak / 2**20, 1)


def allowed_cores() -> list[int]:
    """The cores this process may run on, in order (every core where the platform cannot say)."""
    if hasattr(os, "sched_getaffinity"):
        return sorted(os.sched_getaffinity(0))
    return list(range(os.cpu_count() or 1))


def pinning_in_force(workers: int) -> bool:
    """Whether a pool of ``workers`` local workers pins them (one core each: no more workers than
    allowed cores, on a platform with ``sched_setaffinity``)."""
    return hasattr(os, "sched_setaffinity") and 0 < workers <= len(allowed_cores())


def pin_to_core(index: int, cores: list[int]) -> int | None:
    """Bind this process to ``cores[index % len(cores)]`` and return that core; None where the
    platform has no ``sched_setaffinity`` (macOS, Windows), which leaves the process unpinned."""
    if not hasattr(os, "sched_setaffinity") or not cores:
        return None
    core = cores[index % len(cores)]
    os.sched_setaffinity(0, {core})
    return core
