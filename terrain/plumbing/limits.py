"""The ceiling on a map's size, checked before anything of that size is allocated.

A file's header says how large its grid is (a TIFF page's shape, the ``.npy`` header inside an
``.npz``, an ``.asc`` header, a ``generated.json`` recipe), and so does a resample's arithmetic; a
crafted 258-byte file can claim 60 000 x 60 000 cells. Every reader compares that claim with
:func:`cell_limit` (:func:`check_cells`) before it reads or makes the grid, so a claim over the
ceiling is a one-line error, not tens of GB asked of the machine.

The ceiling is :data:`DEFAULT_CELL_LIMIT` cells (10 000 x 10 000 maps fit), ``$LOPA_BENCH_MAX_CELLS``
when set, or the ``--max-cells`` of the command (:func:`cell_limit_set`), which takes precedence.

Under the default ceiling a small file may still claim a large grid: a megabyte of deflated zeros
holds 1e8 cells, and reading it would take over 0.8 GB of elevations and several times that to
import. So a file's claim is also held to its size, as Pillow's decompression-bomb check holds an
image's (:func:`check_cells` with ``file_bytes``): a grid of more than :data:`BOMB_FREE_CELLS`
cells needs a byte of file for every :data:`CELLS_PER_BYTE` cells. No real elevation file comes
near it: every shipped map and every large-family, scaling-study and real-DEM map file holds at
most 0.70 cells a byte, an ``.hgt`` 0.5 (two bytes a cell), an ``.asc`` at most 0.5, the deflated
3000 x 3000 float32 GeoTIFF of the import's memory test 0.3. A file under 1 MiB thus claims at
most 8 Mi cells (a 2896 x 2896 map, which imports within 1.5 GB). A ceiling given explicitly
(``--max-cells`` or ``$LOPA_BENCH_MAX_CELLS``) is the user's word on what a file may claim: it
lifts this check (a mostly empty ocean tile compresses far better than land).
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from terrain.plumbing.errors import LopaBenchError, MapError

CELL_LIMIT_ENV = "LOPA_BENCH_MAX_CELLS"
"""The environment variable that sets the ceiling (a whole number of cells)."""

DEFAULT_CELL_LIMIT = 100_000_000
"""10 000 x 10 000 cells: the largest maps the scaling study asks for fit, a 12 000 x 12 000 does not."""

BOMB_FREE_CELLS = 1 << 23
"""The most cells a file may claim whatever its size: 8 Mi (a 2896 x 2896 grid; a map made from a
``generated.json`` recipe of a few hundred bytes may be this large, the shipped ``large_2000`` is 4 M)."""

CELLS_PER_BYTE = 8
"""Above :data:`BOMB_FREE_CELLS`, the most cells a file may claim per byte of its size (11 times the
densest map file the suite knows)."""

_override: list[int] = []
"""The ceilings :func:`cell_limit_set` put in force, innermost last (a command's ``--max-cells``)."""


def cell_limit_explicit() -> bool:
    """Whether the ceiling in force was given (``--max-cells`` or ``$LOPA_BENCH_MAX_CELLS``), which
    lifts the file-size check of :func:`check_cells`."""
    return bool(_override) or bool(os.environ.get(CELL_LIMIT_ENV, "").strip())


def cell_limit() -> int:
    """The ceiling in force, in cells: ``--max-cells``, else ``$LOPA_BENCH_MAX_CELLS``, else the default."""
    if _override:
        return _override[-1]
    text = os.environ.get(CELL_LIMIT_ENV, "").strip()
    if not text:
        return DEFAULT_CELL_LIMIT
    try:
        limit = int(text)
    except ValueError:
        limit = 0
    if limit < 1:
        raise LopaBenchError(f"${CELL_LIMIT_ENV}={text!r} is not a whole number of cells >= 1")
    return limit


@contextmanager
def cell_limit_set(limit: int | None) -> Iterator[None]:
    """Within the block, :func:`cell_limit` is ``limit`` (``None``: left as it is); processes forked
    inside it (a run's workers) inherit it."""
    if limit is None:
        yield
        return
    if limit < 1:
        raise LopaBenchError(f"--max-cells must be at least 1, got {limit}")
    _override.append(int(limit))
    try:
        yield
    finally:
        _override.pop()


def add_max_cells(parser: argparse.ArgumentParser) -> None:
    """The ``--max-cells`` option of a command that reads maps; the command runs its work inside
    ``cell_limit_set(args.max_cells)``."""
    parser.add_argument(
        "--max-cells",
        type=int,
        default=None,
        help=f"the most cells a map may have (default ${CELL_LIMIT_ENV}, else {DEFAULT_CELL_LIMIT:,})",
    )


def check_cells(shape: Sequence[int], where: str, what: str = "grid", file_bytes: int | None = None) -> None:
    """Raise a one-line :class:`MapError` when a grid of ``shape`` would hold more cells than the
    ceiling (or has a negative side); ``where`` names the file, ``what`` the grid.

    With ``file_bytes`` (the size of the file that claims the grid), also when the claim is more
    than :data:`BOMB_FREE_CELLS` cells and more than :data:`CELLS_PER_BYTE` a byte of the file,
    unless the ceiling was given explicitly (see the module docstring)."""
    sides = [int(side) for side in shape]
    if any(side < 0 for side in sides):
        raise MapError(f"{where}: {what} has a negative side, {' x '.join(map(str, sides))}")
    cells, limit = math.prod(sides), cell_limit()
    size = f"{' x '.join(map(str, sides))} = {cells:,} cells"
    if cells > limit:
        raise MapError(
            f"{where}: {what} of {size} is over the limit of {limit:,} cells "
            f"(raise it with --max-cells or ${CELL_LIMIT_ENV})"
        )
    if file_bytes is None or cells <= max(BOMB_FREE_CELLS, CELLS_PER_BYTE * file_bytes):
        return
    if cell_limit_explicit():
        return
    raise MapError(
        f"{where}: {what} of {size} from a file of {file_bytes:,} bytes is "
        f"{cells / max(file_bytes, 1):,.0f} cells a byte, over the {CELLS_PER_BYTE} a byte that a claim of "
        f"more than {BOMB_FREE_CELLS:,} cells may have (a decompression bomb? a mostly flat or no-go map "
        "compresses like this too); if the file is meant, "
        f"allow it with --max-cells {cells} or ${CELL_LIMIT_ENV}={cells}"
    )
