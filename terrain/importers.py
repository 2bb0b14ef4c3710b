"""Map importers: ESRI ASCII grids (``.asc``) and bare ``.npy`` arrays, as :class:`TerrainMap`.

Real elevation models come as ESRI ASCII grids or raw arrays; these turn them into the
same in-memory map that the contract's ``.npz`` gives (contract section 3), so every planner and
the evaluator work on them unchanged. :func:`import_map` picks the reader by suffix.

An ``.asc`` file's first data row is its northernmost row, and it stays row 0: a map
is always indexed ``[row, col]`` with row 0 at the top, as it is plotted.

Holes become no-go cells (contract section 3): an ``.asc`` file's NODATA cells, and the cells of
a ``.npy`` importer's mask. Their elevation is filled with the nearest valid cell's (finite, so
the map is well-formed; no move ever enters a no-go cell, so no path's cost uses it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.ndimage

from terrain.errors import MapError
from terrain.maps import TerrainMap, load_map

_ASC_REQUIRED = ("ncols", "nrows", "cellsize")
_ASC_KEYS = ("ncols", "nrows", "xllcorner", "xllcenter", "yllcorner", "yllcenter", "cellsize", "nodata_value")
SUPPORTED_SUFFIXES = (".npz", ".asc", ".npy")


def load_asc(path: str | Path) -> TerrainMap:
    """Read an ESRI ASCII grid; NODATA cells become no-go cells; a bad header, a wrong value count or
    a grid of NODATA only raise MapError naming the file."""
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
    holes = values == nodata if nodata is not None else np.zeros(values.shape, dtype=bool)
    if holes.all():
        raise MapError(f"{path}: every cell is NODATA (value {header['nodata_value']})")
    metadata = {
        "format": "esri-ascii",
        "xll": x_ll,
        "yll": y_ll,
        "xll_is_center": "xllcenter" in header,
        "source": str(path),
    }
    if holes.any():
        metadata["nodata_cells"] = int(holes.sum())
    elevation = fill_holes(values, holes)
    return TerrainMap(elevation, cell_size, name=path.stem, metadata=metadata, source=str(path), nogo=holes)


def load_npy(path: str | Path, cell_size: float, nogo: np.ndarray | str | Path | None = None) -> TerrainMap:
    """Read a bare 2-D ``.npy`` elevation array (metres) with the given cell size (metres).

    ``nogo`` is an optional no-go mask: a bool array of the elevation's shape, or the path of a
    ``.npy`` file holding one. Cells under the mask may hold NaN (they are filled); NaN elsewhere
    is an error.
    """
    path = Path(path)
    elevation = _read_npy(path, "elevation")
    if elevation.dtype.kind not in "biuf":
        raise MapError(f"{path}: .npy must hold a numeric array, got {elevation.dtype}")
    metadata: dict[str, object] = {"format": "npy", "source": str(path)}
    mask = None
    if nogo is not None:
        where = path
        if isinstance(nogo, (str, Path)):
            where = Path(nogo)
            nogo = _read_npy(where, "mask")
            metadata["nogo_source"] = str(where)
        mask = np.asarray(nogo)
        if mask.dtype != np.bool_:
            raise MapError(f"{where}: no-go mask must be a bool array, got dtype {mask.dtype}")
        if mask.shape != elevation.shape:
            raise MapError(f"{where}: no-go mask has shape {mask.shape}, {path} has shape {elevation.shape}")
        if mask.all():
            raise MapError(f"{where}: the no-go mask covers every cell of {path}")
        elevation = fill_holes(elevation.astype(np.float64), mask)
    return TerrainMap(elevation, cell_size, name=path.stem, metadata=metadata, source=str(path), nogo=mask)


def _read_npy(path: Path, what: str) -> np.ndarray:
    try:
        array = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy raises OSError, ValueError or EOFError for bad files
        raise MapError(f"{path}: not a readable .npy {what} array ({type(exc).__name__}: {exc})") from exc
    if not isinstance(array, np.ndarray):
        raise MapError(f"{path}: .npy must hold one array, got {type(array).__name__}")
    return array


def fill_holes(elevation: np.ndarray, holes: np.ndarray) -> np.ndarray:
    """``elevation`` with every ``holes`` cell set to the nearest other cell's value (a copy)."""
    if not holes.any():
        return elevation
    nearest = scipy.ndimage.distance_transform_edt(holes, return_distances=False, return_indices=True)
    return elevation[nearest[0], nearest[1]]


def import_map(
    path: str | Path, cell_size: float | None = None, nogo: np.ndarray | str | Path | None = None
) -> TerrainMap:
    """Read a map by suffix: ``.npz`` (the contract's format), ``.asc`` or ``.npy`` (needs ``cell_size``;
    takes an optional no-go mask ``nogo``, see :func:`load_npy`).

    ``.npz`` and ``.asc`` files carry their own cell size; a ``cell_size`` that contradicts
    it is an error rather than silently ignored.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        if cell_size is None:
            raise MapError(f"{path}: a .npy map needs a cell size (metres)")
        return load_npy(path, cell_size, nogo)
    if nogo is not None:
        raise MapError(f"{path}: a no-go mask can only be given for a .npy map (this file carries its own)")
    if suffix == ".npz":
        terrain = load_map(path)
    elif suffix == ".asc":
        terrain = load_asc(path)
    else:
        raise MapError(f"{path}: unknown map format {suffix!r} (supported: {', '.join(SUPPORTED_SUFFIXES)})")
    if cell_size is not None and float(cell_size) != terrain.cell_size:
        raise MapError(f"{path}: file says cell size {terrain.cell_size:g} m, but {cell_size:g} m was given")
    return terrain
