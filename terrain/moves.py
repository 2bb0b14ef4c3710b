"""The 8 moves of the grid, and the action ids 0..7 used everywhere (contract section 1).

Action ``a`` moves from ``(row, col)`` to ``(row + MOVES[a][0], col + MOVES[a][1])``.
The order is clockwise from north (row -1 is "up" on a plotted map):

====  =====  ==========
 id   name   (dr, dc)
====  =====  ==========
 0    N      (-1,  0)
 1    NE     (-1, +1)
 2    E      ( 0, +1)
 3    SE     (+1, +1)
 4    S      (+1,  0)
 5    SW     (+1, -1)
 6    W      ( 0, -1)
 7    NW     (-1, -1)
====  =====  ==========
"""

import numpy as np

Cell = tuple[int, int]
"""A grid cell, ``(row, col)``."""

MOVES: tuple[Cell, ...] = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
N_ACTIONS = len(MOVES)

MOVE_ARRAY = np.array(MOVES, dtype=np.int64)
"""``MOVES`` as an (8, 2) integer array, for vectorized code."""

MOVE_LENGTH_CELLS = np.hypot(MOVE_ARRAY[:, 0], MOVE_ARRAY[:, 1])
"""Horizontal length of each move in cells: 1 for straight moves, sqrt(2) for diagonals."""

_ACTION_OF_DELTA = {delta: action for action, delta in enumerate(MOVES)}


def action_of(step_from: Cell, step_to: Cell) -> int:
    """The action id that moves from ``step_from`` to ``step_to``; ValueError if not a move."""
    delta = (int(step_to[0]) - int(step_from[0]), int(step_to[1]) - int(step_from[1]))
    try:
        return _ACTION_OF_DELTA[delta]
    except KeyError:
        raise ValueError(f"{step_from} -> {step_to} is not one of the 8 moves") from None


def line_cells(a: Cell, b: Cell) -> list[Cell]:
    """The 8-connected digital line from ``a`` to ``b``, both included.

    Step ``i`` of ``n = max(|dr|, |dc|)`` advances the major axis by one cell and rounds the
    minor one, so consecutive cells are always one of the 8 moves apart.
    """
    r0, c0 = a
    dr, dc = b[0] - r0, b[1] - c0
    n = max(abs(dr), abs(dc))
    if n == 0:
        return [(r0, c0)]
    two_n = 2 * n
    return [(r0 + (2 * i * dr + n) // two_n, c0 + (2 * i * dc + n) // two_n) for i in range(n + 1)]
