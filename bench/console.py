"""The ``lopa-bench`` console script: ``lopa-bench run ...`` is ``python -m bench.run ...`` and
``lopa-bench export ...`` is ``python -m bench.export ...``."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

USAGE = "usage: lopa-bench {run,export} ... (lopa-bench run --help for a command's options)"


def _command(name: str) -> Callable[[Sequence[str]], int] | None:
    if name == "run":
        from bench.run import main

        return main
    if name == "export":
        from bench.export.__main__ import main

        return main
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch to the named command; an unknown or missing one is one ``error:`` line, status 2."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0
    command = _command(argv[0]) if argv else None
    if command is None:
        given = f"unknown command {argv[0]!r}" if argv else "no command given"
        print(f"error: {given}; {USAGE}", file=sys.stderr)
        return 2
    return command(argv[1:])
