"""Classic netCDF DEMs (``.nc``): one 2-D elevation variable on a regular latitude-longitude or metre grid.

GEBCO, SRTM15+, ETOPO and many national grids come as netCDF. This reads the classic formats
(CDF-1 and CDF-2, 64-bit offsets) with ``scipy.io.netcdf_file``, memory-mapped, so that only the
elevation variable is ever read and the header's shape is checked against the cell ceiling
(:mod:`terrain.plumbing.limits`) before it is. netCDF-4 files are HDF5 inside, which scipy cannot
read: they are refused with one line that says how to convert them (``nccopy -k classic``).

What it takes from the file (CF conventions):

- the one 2-D variable whose two dimensions have coordinate variables (1-D variables named as the
  dimensions), stored ``(y, x)``: latitude then longitude, or northing then easting;
- the axes from the coordinates' ``units``: ``degrees_north`` / ``degrees_east`` (a geographic grid,
  turned into metres as :mod:`terrain.geogrid` says) or metres (a projected grid); evenly spaced;
- the elevation's ``units`` (metres, or none), ``_FillValue`` / ``missing_value`` (holes, as are
  non-finite values) and ``scale_factor`` / ``add_offset`` (applied).

Rows are flipped where latitude (or northing) increases down the file, so that row 0 is the north
edge as everywhere in the suite; columns where longitude decreases.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from terrain.geogrid import cell_metres
from terrain.plumbing.errors import MapError
from terrain.plumbing.limits import check_cells

CLASSIC_MAGIC = (b"CDF\x01", b"CDF\x02")
HDF5_MAGIC = b"\x89HDF"
CONVERT_HINT = "convert it with: nccopy -k classic FILE OUT.nc"
_METRES = {"m", "metre", "metres", "meter", "meters"}
_NORTH = {"degrees_north", "degree_north", "degrees_n", "degree_n"}
_EAST = {"degrees_east", "degree_east", "degrees_e", "degree_e"}
_REGULAR = 1e-6
"""Largest relative difference of a coordinate step from the mean step: a grid is evenly spaced."""


@dataclass(frozen=True)
class NetcdfGrid:
    """A netCDF DEM read north up: elevation (metres, float64), holes, (north-south, east-west) cell
    size in metres, and what was found (the reader's metadata)."""

    elevation: np.ndarray
    holes: np.ndarray
    size_m: tuple[float, float]
    metadata: dict[str, Any]


def read_netcdf(path: str | Path) -> NetcdfGrid:
    """The DEM of a classic netCDF file; MapError naming the file on anything it cannot use."""
    path = Path(path)
    _check_magic(path)
    from scipy.io import netcdf_file

    try:
        with warnings.catch_warnings(), netcdf_file(path, "r", mmap=True, maskandscale=False) as nc:
            # a refusal's traceback still holds views of the mapped file when it closes: the map is
            # released with them, which is all scipy's warning says
            warnings.filterwarnings("ignore", "Cannot close a netcdf_file", RuntimeWarning)
            name = _elevation_variable(path, nc.variables)
            variable = nc.variables[name]
            y_dim, x_dim = variable.dimensions
            y = _axis(path, nc.variables[y_dim], y_dim)
            x = _axis(path, nc.variables[x_dim], x_dim)
            check_cells(variable.shape, str(path), f"variable {name!r}")  # before its data is read
            kinds = (_kind(path, nc.variables[y_dim], "y"), _kind(path, nc.variables[x_dim], "x"))
            attributes = {key: _value(v) for key, v in variable._attributes.items()}
            rows = slice(None, None, -1) if y.step > 0 else slice(None)  # row 0 north
            cols = slice(None, None, -1) if x.step < 0 else slice(None)  # column 0 west
            raw = variable.data[rows, cols]
            elevation, holes = _elevation(path, name, raw, attributes)
            del raw, variable  # no view of the mapped file may outlive it
    except (MapError, MemoryError):
        raise
    except Exception as exc:  # scipy raises TypeError, ValueError or OSError for bad files
        raise MapError(f"{path}: not a readable classic netCDF file ({type(exc).__name__}: {exc})") from exc
    metadata: dict[str, Any] = {
        "format": "netcdf",
        "source": str(path),
        "variable": name,
        "pixel_scale": [abs(x.step), abs(y.step)],
    }
    if kinds == ("north", "east"):
        bottom, top = y.edges()
        if not -90.0 - 1e-9 <= bottom < top <= 90.0 + 1e-9:
            raise MapError(f"{path}: the grid spans latitudes {bottom:g} to {top:g}, not within -90..90")
        latitude = (top + bottom) / 2.0
        size_m = cell_metres((abs(y.step), abs(x.step)), latitude)
        metadata |= {"crs": "geographic", "latitude": round(latitude, 6), "west": x.edges()[0]}
    elif kinds == ("metres", "metres"):
        size_m = (abs(y.step), abs(x.step))
        metadata |= {"crs": "projected", "origin": [x.edges()[0], y.edges()[1]]}
    else:
        raise MapError(
            f"{path}: coordinates {y_dim!r} and {x_dim!r} are in {kinds[0]} and {kinds[1]}; "
            "a DEM needs (degrees_north, degrees_east) or (m, m), stored latitude/northing first"
        )
    return NetcdfGrid(elevation, holes, size_m, metadata)


def _check_magic(path: Path) -> None:
    """Refuse what is not classic netCDF, from its first four bytes."""
    try:
        with open(path, "rb") as handle:
            magic = handle.read(4)
    except OSError as exc:
        raise MapError(f"{path}: cannot read ({exc})") from exc
    if magic.startswith(HDF5_MAGIC):
        raise MapError(f"{path}: is netCDF-4 (HDF5), which is not read (only classic netCDF): {CONVERT_HINT}")
    if magic == b"CDF\x05":
        raise MapError(f"{path}: is netCDF CDF-5 (64-bit data), which is not read; {CONVERT_HINT}")
    if magic not in CLASSIC_MAGIC:
        raise MapError(f"{path}: not a netCDF file (it starts with {magic!r}, not CDF)")


def _value(value: Any) -> Any:
    """An attribute as Python: bytes as text, a one-element array as its number."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace").strip("\x00 ")
    array = np.asarray(value)
    return array.item() if array.size == 1 else array


def _elevation_variable(path: Path, variables: dict[str, Any]) -> str:
    """The name of the one 2-D variable whose dimensions both have coordinate variables."""
    axes = {name for name, v in variables.items() if len(v.shape) == 1}
    names = [name for name, v in variables.items() if len(v.dimensions) == 2 and set(v.dimensions) <= axes]
    if len(names) != 1:
        found = ", ".join(names) if names else "none"
        raise MapError(f"{path}: needs exactly one 2-D variable on coordinate axes (found: {found})")
    return names[0]


@dataclass(frozen=True)
class _Axis:
    """An evenly spaced coordinate axis: first value, step (signed) and length."""

    first: float
    step: float
    count: int

    def edges(self) -> tuple[float, float]:
        """The low and high edge of the axis's outer cells (coordinates are cell centres)."""
        last = self.first + self.step * (self.count - 1)
        low, high = min(self.first, last), max(self.first, last)
        half = abs(self.step) / 2.0
        return low - half, high + half


def _axis(path: Path, variable: Any, name: str) -> _Axis:
    """A coordinate variable, checked: at least 2 finite values, evenly spaced (one direction)."""
    values = np.asarray(variable.data, dtype=np.float64)
    if values.size < 2 or not np.isfinite(values).all():
        raise MapError(f"{path}: coordinate {name!r} needs at least 2 finite values, has {values.size}")
    step = (values[-1] - values[0]) / (values.size - 1)
    if step == 0 or np.abs(np.diff(values) - step).max() > _REGULAR * abs(step):
        raise MapError(f"{path}: coordinate {name!r} is not evenly spaced (a DEM needs a regular grid)")
    return _Axis(float(values[0]), float(step), int(values.size))


def _kind(path: Path, variable: Any, axis: str) -> str:
    """What a coordinate measures, from its ``units``: ``north``, ``east``, ``metres`` or the units."""
    units = _value(variable._attributes.get("units", b""))
    text = str(units).strip().lower()
    if text in _NORTH:
        return "north"
    if text in _EAST:
        return "east"
    if text in _METRES:
        return "metres"
    return repr(units) if text else f"no units ({axis})"


def _elevation(
    path: Path, name: str, raw: np.ndarray, attributes: dict[str, Any]
) -> tuple[np.ndarray, np.ndarray]:
    """The variable's values as float64 metres (scale and offset applied) and its holes (fill values,
    non-finite)."""
    if raw.dtype.kind not in "iuf":
        raise MapError(f"{path}: variable {name!r} holds {raw.dtype}, not numbers")
    units = str(attributes.get("units", "m")).strip().lower()
    if units and units not in _METRES:
        raise MapError(f"{path}: variable {name!r} is in {attributes['units']!r}; elevations must be metres")
    elevation = raw.astype(np.float64)
    holes = ~np.isfinite(elevation)
    for key in ("_FillValue", "missing_value"):
        if key in attributes:
            for fill in np.atleast_1d(attributes[key]):
                holes |= elevation == float(fill)
    scale, offset = attributes.get("scale_factor"), attributes.get("add_offset")
    if scale is not None:
        elevation *= float(scale)
    if offset is not None:
        elevation += float(offset)
    return elevation, holes
