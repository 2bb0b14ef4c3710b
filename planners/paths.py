"""Loop erasure: the one helper that turns a walk on the grid into a simple path.

Both the learned planners' greedy rollouts (which may step back out of a dead end) and the
sampling planners (whose segments, rasterised to cells, may cross or retrace each other) walk
cells that come again; the path they return is the walk with those loops cut out.
"""

from __future__ import annotations

from collections.abc import Iterable

from terrain.moves import Cell


def erase_loops(walk: Iterable[Cell]) -> list[Cell]:
    """``walk`` with every loop cut out (chronological loop erasure): when a cell comes again, the
    cells since its first visit are dropped. The result is a simple path with the same ends."""
    path: list[Cell] = []
    index: dict[Cell, int] = {}
    for cell in walk:
        if cell in index:
            for dropped in path[index[cell] + 1 :]:
                del index[dropped]
            del path[index[cell] + 1 :]
        else:
            index[cell] = len(path)
            path.append(cell)
    return path
