"""What the studies that drive the bench harness (``bench.studies.experiments``, ``bench.studies.scaling``,
``bench.studies.sensitivity``) share on the command line, spelled once: the options that reach
:class:`bench.run.BenchConfig` unchanged (:func:`add_harness_options`), the folders and time limit of
a study that keeps its rows (:func:`add_study_folders`), the check of an option that picks some of
a study's named things (:func:`is_choice_of`), and the lines it prints when it is done
(:func:`print_written`)."""

from __future__ import annotations

import argparse
from collections.abc import Collection, Sequence
from pathlib import Path


def add_harness_options(parser: argparse.ArgumentParser, workers_help: str | None = None) -> None:
    """Add ``--workers`` (default 1), ``--seed`` (default 0) and ``--no-progress`` to ``parser``.

    ``workers_help`` is the ``--workers`` help text, for a study where the number of workers
    matters to its results (timings).
    """
    parser.add_argument("--workers", type=int, default=1, help=workers_help)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-progress", action="store_true")


def add_study_folders(parser: argparse.ArgumentParser, study: str, time_limit: float) -> None:
    """Add ``--out`` (default ``results/<study>``, the study's outputs), ``--runs`` (default
    ``runs/<study>``, the harness's rows, which a rerun resumes) and ``--time-limit`` (seconds per
    planner and query, default ``time_limit``): how every study that keeps its rows is told where."""
    parser.add_argument("--out", type=Path, default=Path(f"results/{study}"), help=f"default results/{study}")
    parser.add_argument(
        "--runs", type=Path, default=Path(f"runs/{study}"), help=f"the harness's rows (default runs/{study})"
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=time_limit,
        help=f"seconds per planner and query (default {time_limit:g})",
    )


def is_choice_of(wanted: Sequence[str], known: Collection[str]) -> bool:
    """True when ``wanted`` names at least one of ``known`` and nothing else: whether an option that
    picks some of a study's named things (``--variants``, ``--methods``, ``--models``) can be used."""
    return bool(wanted) and all(name in known for name in wanted)


def print_written(summary: Path, written: Sequence[Path], out: Path, rows: Path) -> None:
    """Print a study's summary table (the Markdown file ``summary``), then the files it wrote to
    ``out`` and the folder ``rows`` that keeps the harness's rows (a rerun resumes from them)."""
    print(summary.read_text(encoding="utf-8").rstrip())
    print(f"\nwrote {', '.join(p.name for p in written)} to {out}/ (rows in {rows}/)")
