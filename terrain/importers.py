"""Map importers: GeoTIFF (``.tif``), SRTM ``.hgt``, classic netCDF (``.nc``), ESRI ASCII grids
(``.asc``) and bare ``.npy`` arrays, as :class:`TerrainMap`.

Real elevation models come as GeoTIFF (SRTM, Copernicus, AW3D30, USGS 3DEP), SRTM ``.hgt`` tiles,
netCDF (GEBCO, SRTM15+; read by :mod:`terrain.netcdf`), ESRI ASCII grids or raw arrays; these turn
them into the same in-memory map that the contract's ``.npz`` gives (contract section 3), so every
planner and the evaluator work on them unchanged. :func:`import_map` picks the reader by suffix.
GeoTIFF needs the optional ``tifffile`` package (``pip install lopa-bench[geo]``); the other formats
need nothing beyond numpy and scipy.

A file's first data row is its northernmost row, and it stays row 0: a map is always indexed
``[row, col]`` with row 0 at the top, as it is plotted.

Cell sizes are metres. A geographic grid (degrees: every ``.hgt``, a GeoTIFF in a geographic CRS, a
netCDF file on latitude and longitude)
and non-square pixels become square cells as :mod:`terrain.geogrid` says (the shorter side; the
longer axis interpolated).

Holes become no-go cells (contract section 3): NODATA cells (a GeoTIFF's ``GDAL_NODATA`` value and
non-finite values, an ``.hgt`` file's -32768 voids, a netCDF variable's ``_FillValue`` and
``missing_value``, an ``.asc`` file's ``NODATA_value``) and the
cells of a ``.npy`` importer's mask. Their elevation is filled with the nearest valid cell's (finite,
so the map is well-formed; no move ever enters a no-go cell, so no path's cost uses it).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import scipy.ndimage

from terrain.geogrid import cell_metres, square_cells
from terrain.maps import TerrainMap, load_map, npy_header
from terrain.netcdf import read_netcdf
from terrain.plumbing.errors import MapError
from terrain.plumbing.limits import check_cells

_ASC_REQUIRED = ("ncols", "nrows", "cellsize")
_ASC_KEYS = ("ncols", "nrows", "xllcorner", "xllcenter", "yllcorner", "yllcenter", "cellsize", "nodata_value")
SUPPORTED_SUFFIXES = (".npz", ".tif", ".tiff", ".hgt", ".nc", ".asc", ".npy")
CELL_SIZE_HINT = "python -m terrain.mapsets import FILE --cell-size METRES --out SET"
"""How a user gives the cell size of a file that carries none (a ``.npy``, a plain TIFF)."""

HGT_VOID = -32768
HGT_SIDES = {1201: 3, 3601: 1}
"""Cells a side of an SRTM ``.hgt`` tile -> its arc-seconds per cell (SRTM3 and SRTM1)."""
_HGT_NAME = re.compile(r"^([NS])(\d{2})([EW])(\d{3})", re.IGNORECASE)

# GeoTIFF tags (TIFF tag codes) and GeoKeys (GeoTIFF 1.1, OGC 19-008r4) that the reader uses.
_TAG_PIXEL_SCALE = 33550
_TAG_TIEPOINT = 33922
_TAG_TRANSFORMATION = 34264
_TAG_GEOKEYS = 34735
_TAG_GDAL_NODATA = 42113
_KEY_MODEL_TYPE = 1024
_KEY_ANGULAR_UNITS = 2054
_KEY_LINEAR_UNITS = 3076
_MODEL_PROJECTED, _MODEL_GEOGRAPHIC = 1, 2
_DEGREE = 9102
_METRES_PER_LINEAR_UNIT = {9001: 1.0, 9002: 0.3048, 9003: 1200.0 / 3937.0}
"""EPSG linear units: metre, foot, US survey foot."""


def load_geotiff(path: str | Path, cell_size: float | None = None) -> TerrainMap:
    """Read a single-band GeoTIFF DEM (metres of elevation); MapError naming the file on anything
    it cannot use (no georeferencing and no ``cell_size``, a rotated grid, an angular unit other
    than degrees, ...).

    The cell size comes from ``ModelPixelScale``; a geographic CRS (``GTModelTypeGeoKey`` 2)
    is converted to metres at the grid's middle latitude, found from ``ModelTiepoint``. A plain
    TIFF (neither tag) takes square cells of ``cell_size`` metres, as a ``.npy`` does.
    """
    path = Path(path)
    try:
        import tifffile
    except ImportError:
        raise MapError(f"{path}: reading GeoTIFF needs tifffile: pip install 'lopa-bench[geo]'") from None
    try:
        with tifffile.TiffFile(path) as tif:
            if len(tif.pages) != 1:
                raise MapError(f"{path}: holds {len(tif.pages)} pages (images); a DEM is one")
            page = tif.pages[0]
            tags = {tag.code: tag.value for tag in page.tags.values()}
            shape = tuple(side for side in page.shape if side != 1)  # a band axis of 1 is squeezed away
            if len(shape) != 2 or np.dtype(page.dtype).kind not in "iuf":
                raise MapError(f"{path}: a DEM must be one band of numbers, not {page.shape} of {page.dtype}")
            check_cells(shape, str(path), "raster", path.stat().st_size)  # from the header, before inflating
            plain = not ({_TAG_TRANSFORMATION, _TAG_PIXEL_SCALE, _TAG_TIEPOINT} & tags.keys())
            if not (plain and cell_size is not None):
                scale, tie = _georeference(path, tags, plain)
            values = page.asarray()
    except (MapError, MemoryError):
        raise
    except Exception as exc:  # tifffile raises TiffFileError, ValueError or OSError for bad files
        raise MapError(f"{path}: not a readable GeoTIFF ({type(exc).__name__}: {exc})") from exc
    values = np.squeeze(values)
    if plain and cell_size is not None:
        elevation = values.astype(np.float64)
        metadata = {"format": "tiff", "source": str(path)}
        return _dem_map(path, elevation, ~np.isfinite(elevation), (cell_size, cell_size), metadata)
    scale_x, scale_y = scale
    keys = _geokeys(tags.get(_TAG_GEOKEYS, ()))
    elevation = values.astype(np.float64)
    del values
    holes = ~np.isfinite(elevation)
    nodata = str(tags.get(_TAG_GDAL_NODATA, "")).strip("\x00 ")
    if nodata:
        try:
            holes |= elevation == float(nodata)
        except ValueError as exc:
            raise MapError(f"{path}: GDAL_NODATA {nodata!r} is not a number") from exc
    metadata: dict[str, Any] = {"format": "geotiff", "source": str(path), "pixel_scale": [scale_x, scale_y]}
    model = keys.get(_KEY_MODEL_TYPE, _MODEL_PROJECTED)
    if model == _MODEL_GEOGRAPHIC:
        if keys.get(_KEY_ANGULAR_UNITS, _DEGREE) != _DEGREE:
            raise MapError(f"{path}: geographic CRS in angular unit {keys[_KEY_ANGULAR_UNITS]}, only degrees")
        top = tie[4] + tie[1] * scale_y  # latitude of raster row 0 (the tiepoint may sit at any pixel)
        bottom = top - scale_y * elevation.shape[0]
        if not -90.0 <= bottom < top <= 90.0:
            raise MapError(f"{path}: the grid spans latitudes {bottom:g} to {top:g}, not within -90..90")
        latitude = (top + bottom) / 2.0
        size_m = cell_metres((scale_y, scale_x), latitude)
        west = tie[3] - tie[0] * scale_x
        metadata |= {"crs": "geographic", "latitude": round(latitude, 6), "west": west}
    elif model == _MODEL_PROJECTED:
        unit = keys.get(_KEY_LINEAR_UNITS, 9001)
        if unit not in _METRES_PER_LINEAR_UNIT:
            raise MapError(f"{path}: projected CRS in linear unit {unit}, known: metre, foot, US survey foot")
        size_m = (scale_y * _METRES_PER_LINEAR_UNIT[unit], scale_x * _METRES_PER_LINEAR_UNIT[unit])
        metadata |= {"crs": "projected", "origin": [tie[3], tie[4]]}
    else:
        raise MapError(f"{path}: GTModelTypeGeoKey {model} is neither projected (1) nor geographic (2)")
    return _dem_map(path, elevation, holes, size_m, metadata)


def _georeference(path: Path, tags: dict[int, Any], plain: bool) -> tuple[tuple[float, float], list[float]]:
    """``ModelPixelScale``'s (x, y) and ``ModelTiepoint``'s first six values, checked: both present,
    of the right length, finite, the scale > 0; MapError naming the file otherwise (and, for a
    ``plain`` TIFF, one without any georeferencing, the option that gives its cell size)."""
    if _TAG_TRANSFORMATION in tags or _TAG_PIXEL_SCALE not in tags or _TAG_TIEPOINT not in tags:
        raise MapError(
            f"{path}: needs ModelPixelScale and ModelTiepoint georeferencing "
            "(rotated grids with ModelTransformation are not supported)"
            + (f"; without any, give its cell size: {CELL_SIZE_HINT}" if plain else "")
        )
    scale, tie = tags[_TAG_PIXEL_SCALE], tags[_TAG_TIEPOINT]
    try:
        scale = [float(v) for v in (scale if isinstance(scale, (tuple, list)) else [scale])]
        tie = [float(v) for v in (tie if isinstance(tie, (tuple, list)) else [tie])]
    except (TypeError, ValueError) as exc:
        raise MapError(f"{path}: ModelPixelScale or ModelTiepoint is not numbers ({exc})") from exc
    if len(scale) < 2 or len(tie) < 6:
        raise MapError(
            f"{path}: ModelPixelScale has {len(scale)} values and ModelTiepoint {len(tie)}; "
            "they need at least 2 and 6"
        )
    if not all(np.isfinite(scale[:2])) or min(scale[:2]) <= 0 or not all(np.isfinite(tie[:6])):
        raise MapError(f"{path}: ModelPixelScale {scale[:2]} must be finite and > 0, ModelTiepoint finite")
    return (scale[0], scale[1]), tie[:6]


def _geokeys(directory: Any) -> dict[int, int]:
    """The SHORT-valued GeoKeys of a GeoKeyDirectory (key id -> value); others are not needed here."""
    entries = [int(v) for v in directory]
    return {
        entries[i]: entries[i + 3]
        for i in range(4, len(entries) - 3, 4)
        if entries[i + 1] == 0  # TIFFTagLocation 0: the value is the entry itself
    }


def load_hgt(path: str | Path) -> TerrainMap:
    """Read an SRTM ``.hgt`` tile: big-endian int16 metres, 1201 or 3601 cells a side, its south-west
    corner in the file name (``N36W084.hgt``); -32768 voids become no-go cells."""
    path = Path(path)
    match = _HGT_NAME.match(path.name)
    if match is None:
        raise MapError(f"{path}: an .hgt file's name must start with its corner, like N36W084.hgt")
    south = int(match[2]) * (1 if match[1].upper() == "N" else -1)
    west = int(match[4]) * (1 if match[3].upper() == "E" else -1)
    if not (-90 <= south < 90 and -180 <= west < 180):
        raise MapError(f"{path}: corner {south} N {west} E is not on the globe (-90..89 N, -180..179 E)")
    try:
        size = path.stat().st_size
        sides = [side for side in HGT_SIDES if side * side * 2 == size]  # before a byte is read
        if not sides:
            raise MapError(f"{path}: {size} bytes is not a 1201 or 3601 square SRTM tile of int16")
        side = sides[0]
        values = np.fromfile(path, dtype=">i2").reshape(side, side)
    except OSError as exc:
        raise MapError(f"{path}: cannot read ({exc})") from exc
    step = HGT_SIDES[side] / 3600.0
    size_m = cell_metres((step, step), south + 0.5)
    metadata = {"format": "srtm-hgt", "source": str(path), "arc_seconds": HGT_SIDES[side],
                "latitude": south + 0.5, "longitude": west + 0.5}  # fmt: skip
    return _dem_map(path, values.astype(np.float64), values == HGT_VOID, size_m, metadata)


def load_netcdf(path: str | Path) -> TerrainMap:
    """Read a classic netCDF DEM (:mod:`terrain.netcdf`); its holes become no-go cells."""
    path = Path(path)
    grid = read_netcdf(path)
    return _dem_map(path, grid.elevation, grid.holes, grid.size_m, grid.metadata)


def _dem_map(
    path: Path,
    elevation: np.ndarray,
    holes: np.ndarray,
    size_m: tuple[float, float],
    metadata: dict[str, Any],
) -> TerrainMap:
    """A DEM's map on square cells, its holes filled and no-go; MapError if it has no valid cell."""
    if holes.all():
        raise MapError(f"{path}: every cell is NODATA")
    if not all(np.isfinite(size_m)) or min(size_m) <= 0:
        raise MapError(f"{path}: cell size {size_m} m is not positive")
    filled = fill_holes(elevation, holes)
    elevation, holes, cell = square_cells(filled, holes, size_m, str(path), path.stat().st_size)
    metadata |= {"source_cell_m": [round(v, 4) for v in size_m]}
    if holes.any():
        metadata["nodata_cells"] = int(holes.sum())
    return TerrainMap(elevation, cell, name=path.stem, metadata=metadata, source=str(path), nogo=holes)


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
        if key in header:
            raise MapError(f"{path}: header line {n_header + 1} gives {key} a second time")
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
    check_cells((nrows, ncols), str(path), "grid", len(text))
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
    """A bare ``.npy`` array, its header's shape checked against the cell ceiling before its data is read."""
    try:
        with open(path, "rb") as handle:
            shape, _ = npy_header(handle, str(path))
    except OSError as exc:
        raise MapError(f"{path}: not a readable .npy {what} array ({type(exc).__name__}: {exc})") from exc
    check_cells(shape, str(path), f"{what} array", path.stat().st_size)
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
    """Read a map by suffix: ``.npz`` (the contract's format), ``.tif`` / ``.tiff`` (GeoTIFF), ``.hgt``,
    ``.nc`` (classic netCDF), ``.asc`` or ``.npy`` (needs ``cell_size``; takes an optional no-go mask
    ``nogo``, see :func:`load_npy`).

    Every format but ``.npy`` and a plain TIFF (no georeferencing tags: it needs ``cell_size``)
    carries its own cell size; a ``cell_size`` that contradicts it is an error rather than
    silently ignored.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        if cell_size is None:
            raise MapError(f"{path}: a .npy map needs a cell size (metres): {CELL_SIZE_HINT}")
        return load_npy(path, cell_size, nogo)
    if nogo is not None:
        raise MapError(f"{path}: a no-go mask can only be given for a .npy map (this file carries its own)")
    if suffix == ".npz":
        terrain = load_map(path)
    elif suffix == ".asc":
        terrain = load_asc(path)
    elif suffix in (".tif", ".tiff"):
        terrain = load_geotiff(path, cell_size)
    elif suffix == ".hgt":
        terrain = load_hgt(path)
    elif suffix == ".nc":
        terrain = load_netcdf(path)
    else:
        raise MapError(f"{path}: unknown map format {suffix!r} (supported: {', '.join(SUPPORTED_SUFFIXES)})")
    if cell_size is not None and float(cell_size) != terrain.cell_size:
        raise MapError(f"{path}: file says cell size {terrain.cell_size:g} m, but {cell_size:g} m was given")
    return terrain
