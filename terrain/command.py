"""How every command of the suite ends: its exit status, and one line on stderr when it fails.

A command's ``main(argv)`` does its work and returns nothing; :func:`exit_status` turns it into the
function that ``python -m ...`` and the tests call, so every command (``bench.run``, the studies, the
exports, the trainers, ``terrain.mapsets``) reports in the same way:

- it ends: exit status 0;
- a bad input (any :class:`terrain.errors.LopaBenchError`): one ``error: ...`` line, exit status 2;
- Ctrl-C: one line (the interruption's own message where it has one, e.g. how many rows a run kept),
  exit status 130.

Argument errors are argparse's (exit status 2) before ``main`` gets that far.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable, Sequence

from terrain.errors import LopaBenchError

INTERRUPTED = "interrupted"
"""The Ctrl-C line of an interruption without a message of its own."""


def exit_status(main: Callable[[Sequence[str] | None], None]) -> Callable[[Sequence[str] | None], int]:
    """``main`` as a command: 0 when it ends, 2 and one ``error: ...`` line (white space folded) on
    a :class:`LopaBenchError`, 130 and one line on Ctrl-C (module docstring)."""

    @functools.wraps(main)
    def command(argv: Sequence[str] | None = None) -> int:
        try:
            main(argv)
        except LopaBenchError as exc:
            print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
            return 2
        except KeyboardInterrupt as exc:
            print(str(exc) or INTERRUPTED, file=sys.stderr)
            return 130
        return 0

    return command
