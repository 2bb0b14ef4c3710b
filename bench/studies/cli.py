"""Command-line options shared by the studies that drive the bench harness (``bench.studies.experiments``,
``bench.studies.scaling``): they reach :class:`bench.run.BenchConfig` unchanged, so they are spelled once."""

from __future__ import annotations

import argparse


def add_harness_options(parser: argparse.ArgumentParser, workers_help: str | None = None) -> None:
    """Add ``--workers`` (default 1), ``--seed`` (default 0) and ``--no-progress`` to ``parser``.

    ``workers_help`` is the ``--workers`` help text, for a study where the number of workers
    matters to its results (timings).
    """
    parser.add_argument("--workers", type=int, default=1, help=workers_help)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-progress", action="store_true")
