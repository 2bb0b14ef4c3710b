"""Ctrl-C while ``python -m bench.run`` is still importing its modules: one line, not a traceback.

The harness's imports (numpy, scipy, pandas, matplotlib, the planners) take a second or two;
:func:`quiet_interrupt_while_starting` is installed before them, and :func:`started` hands
Ctrl-C back to Python's own handler, which the command then catches as it runs.
"""

from __future__ import annotations

import os
import signal
import sys

STARTING_EXIT_STATUS = 130
"""What a shell reports for a command ended by Ctrl-C (128 + SIGINT)."""


def _interrupted_while_starting(signum: int, frame: object) -> None:
    """Exit at once: nothing is written yet, and an exception raised here could be swallowed
    (a handler runs wherever the main thread is, a finalizer included)."""
    print("interrupted while starting; nothing was run", file=sys.stderr, flush=True)
    os._exit(STARTING_EXIT_STATUS)


def quiet_interrupt_while_starting() -> None:
    """From now until :func:`started`, Ctrl-C ends the process with one line and exit status 130."""
    signal.signal(signal.SIGINT, _interrupted_while_starting)


def started() -> None:
    """The command runs: Ctrl-C raises KeyboardInterrupt again (if this module had changed it)."""
    if signal.getsignal(signal.SIGINT) is _interrupted_while_starting:
        signal.signal(signal.SIGINT, signal.default_int_handler)
