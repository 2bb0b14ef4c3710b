"""Map importers: ESRI ASCII grids (``.asc``) and bare ``.npy`` arrays, as :class:`TerrainMap`.

Real elevation models come as ESRI ASCII grids or raw arrays; these turn them into the
same in-memory map that the contract's ``.npz`` gives (contract section 3), so every planner and
the evaluator work on them unchanged. :func:`import_map` picks the reader by suffix.

An ``.asc`` file's first data row is its northernmost row, and it stays row 0: a map
is always indexed ``[row, col]`` with row 0 at the top, as it is plotted.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from terrain.errors import MapError
from terrain.maps import TerrainMap, load_map

_ASC_REQUIRED = ("ncols", "nrows", "cellsize")
_ASC_KEYS = ("ncols", "nrows", "xllcorner", "xllcenter", "yllcorner", "yllcenter", "cellsize", "nodata_value")
SUPPORTED_SUFFIXES = (".npz", ".asc", ".npy")


def load_asc(path: str | Path) -> TerrainMap:
    """Read an ESRI ASCII grid; NODATA cells, a bad header or a wrong value count raise MapError."""
    path = Path(path)
    try:
        text = path.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise MapError(f"{path}: cannot read ESRI ASCII grid ({exc})") from exc
    lines = text.splitlines()
    header: dict[str, str] = {}
    n_header = 0
    for line in lines:
        fields = line.split()
        if not fields:
            n_header += 1
            continue
        key = fields[0].lower()
        if key not in _ASC_KEYS:
            break
        if len(fields) != 2:
            raise MapError(f"{path}: header line {n_header + 1} {line.strip()!r} is not 'key value'")
        header[key] = fields[1]
        n_header += 1
    missing = [k for k in _ASC_REQUIRED if k not in header]
    if missing:
        raise MapError(f"{path}: ESRI ASCII header is missing {', '.join(missing)} (truncated or not .asc?)")
    try:
        ncols, nrows = int(header["ncols"]), int(header["nrows"])
        cell_size = float(header["cellsize"])
        nodata = float(header["nodata_value"]) if "nodata_value" in header else None
        x_ll = float(header.get("xllcorner", header.get("xllcenter", "0")))
        y_ll = float(header.get("yllcorner", header.get("yllcenter", "0")))
    except ValueError as exc:
        raise MapError(f"{path}: bad ESRI ASCII header value ({exc})") from exc
    if ncols < 1 or nrows < 1:
        raise MapError(f"{path}: ncols and nrows must be positive, got {ncols} x {nrows}")
    tokens = " ".join(lines[n_header:]).split()
    if len(tokens) != nrows * ncols:
        raise MapError(
            f"{path}: header says {nrows} x {ncols} = {nrows * ncols} values, file has {len(tokens)}"
        )
    try:
        values = np.array([float(t) for t in tokens], dtype=np.float64).reshape(nrows, ncols)
    except ValueError as exc:
        raise MapError(f"{path}: non-numeric elevation value ({exc})") from exc
    if nodata is not None:
        holes = int((values == nodata).sum())
        if holes:
            raise MapError(
                f"{path}: {holes} NODATA cells (value {header['nodata_value']}); "
                "maps must be complete: fill or crop them first"
            )
    metadata = {
        "format": "esri-ascii",
        "xll": x_ll,
        "yll": y_ll,
        "xll_is_center": "xllcenter" in header,
        "source": str(path),
    }
    return TerrainMap(values, cell_size, name=path.stem, metadata=metadata, source=str(path))


def load_npy(path: str | Path, cell_size: float) -> TerrainMap:
    """Read a bare 2-D ``.npy`` elevation array (metres) with the given cell size (metres)."""
    path = Path(path)
    try:
        elevation = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy raises OSError, ValueError or EOFError for bad files
        raise MapError(f"{path}: not a readable .npy array ({type(exc).__name__}: {exc})") from exc
    if not isinstance(elevation, np.ndarray) or elevation.dtype.kind not in "biuf":
        raise MapError(
            f"{path}: .npy must hold a numeric array, got {getattr(elevation, 'dtype', type(elevation))}"
        )
    metadata = {"format": "npy", "source": str(path)}
    return TerrainMap(elevation, cell_size, name=path.stem, metadata=metadata, source=str(path))


def import_map(path: str | Path, cell_size: float | None = None) -> TerrainMap:
    """Read a map by suffix: ``.npz`` (the contract's format), ``.asc`` or ``.npy`` (needs ``cell_size``).

    ``.npz`` and ``.asc`` files carry their own cell size; a ``cell_size`` that contradicts
    it is an error rather than silently ignored.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        if cell_size is None:
            raise MapError(f"{path}: a .npy map needs a cell size (metres)")
        return load_npy(path, cell_size)
    if suffix == ".npz":
        terrain = load_map(path)
    elif suffix == ".asc":
        terrain = load_asc(path)
    else:
        raise MapError(f"{path}: unknown map format {suffix!r} (supported: {', '.join(SUPPORTED_SUFFIXES)})")
    if cell_size is not None and float(cell_size) != terrain.cell_size:
        raise MapError(f"{path}: file says cell size {terrain.cell_size:g} m, but {cell_size:g} m was given")
    return terrain
