"""Geographic grids onto the suite's square metre cells.

A map has one ``cell_size`` (contract section 1), but a DEM on a geographic grid (SRTM, Copernicus,
AW3D30: cells of so many arc-seconds) has cells longer north-south than east-west away from the
equator, and a projected DEM may have non-square pixels. Both become maps the same way, the way the
shipped ``real-test`` Jacksboro crops were made (:mod:`terrain.realdem`):

- degrees become metres on a sphere of :data:`METRES_PER_DEGREE` per degree of latitude, and
  ``METRES_PER_DEGREE * cos(latitude)`` per degree of longitude at the grid's middle latitude
  (one cell size for the whole map: on a 1-degree SRTM tile at 36.5 N the east-west size varies by
  1.3 % from the south edge to the north edge);
- the square cell is the shorter side (rounded to 1 cm), so no detail is lost, and the longer axis
  is linearly interpolated onto that spacing (:func:`resample_axis`); a resampled cell is a no-go
  cell when either source cell it is interpolated from is one.
"""

from __future__ import annotations

import math

import numpy as np

from terrain.plumbing.errors import MapError
from terrain.plumbing.limits import check_cells

METRES_PER_DEGREE = 111_200.0
"""Metres per degree of latitude: the figure matplotlib's "Topographic hillshading" example uses
(a sphere of 6371 km gives 111 195 m)."""


def cell_metres(step_deg: tuple[float, float], latitude_deg: float) -> tuple[float, float]:
    """(north-south, east-west) size in metres of a cell ``step_deg = (d_lat, d_lon)`` degrees
    at ``latitude_deg``."""
    d_lat, d_lon = step_deg
    return METRES_PER_DEGREE * d_lat, METRES_PER_DEGREE * d_lon * math.cos(math.radians(latitude_deg))


def resampled_count(n: int, source_m: float, target_m: float) -> int:
    """How many samples :func:`resample_axis` makes of ``n`` at ``source_m`` spacing onto ``target_m``."""
    return int((n - 1) * source_m / target_m) + 1


def resample_axis(values: np.ndarray, axis: int, source_m: float, target_m: float) -> np.ndarray:
    """``values`` (2-D) linearly interpolated along ``axis`` from ``source_m`` to ``target_m`` spacing.

    The first sample stays where it is; the result has ``int((n - 1) * source_m / target_m) + 1``
    samples along ``axis``. A bool array (a no-go mask) is resampled conservatively: True where
    either neighbour with a non-zero weight is True.
    """
    moved = np.moveaxis(values, axis, 0)
    n = moved.shape[0]
    count = resampled_count(n, source_m, target_m)
    position = np.arange(count, dtype=np.float64) * (target_m / source_m)  # in source samples
    below = np.minimum(np.floor(position).astype(np.int64), n - 2)
    weight = (position - below)[:, None]
    if moved.dtype == np.bool_:
        out = (moved[below] & (weight < 1.0)) | (moved[below + 1] & (weight > 0.0))
    else:
        out = moved[below] * (1.0 - weight) + moved[below + 1] * weight
    return np.moveaxis(out, 0, axis)


def square_cells(
    elevation: np.ndarray,
    holes: np.ndarray,
    size_m: tuple[float, float],
    where: str = "grid",
    file_bytes: int | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """A grid of ``size_m = (north-south, east-west)`` metre cells on square cells of the shorter
    side, rounded to 1 cm: (elevation, holes, cell size). Square input is returned as it is.

    The resampled grid's shape is checked against the cell ceiling (:mod:`terrain.plumbing.limits`)
    before it is made (and, given the size of the file it came from, ``file_bytes``, against that
    size: :func:`~terrain.plumbing.limits.check_cells`): a pixel scale of (10 000, 0.01) would turn
    100 x 100 cells into 10^10. MapError naming ``where`` (the file) otherwise."""
    cell = round(min(size_m), 2)
    if cell <= 0:
        raise MapError(f"{where}: cells of {size_m[0]:g} x {size_m[1]:g} m round to no square cell of 1 cm")
    shape = [
        resampled_count(n, side, cell) if round(side, 2) != cell else n
        for n, side in zip(elevation.shape, size_m, strict=True)
    ]
    check_cells(shape, where, f"{elevation.shape[0]} x {elevation.shape[1]} grid made square", file_bytes)
    for axis, side in enumerate(size_m):
        if round(side, 2) != cell:
            elevation = resample_axis(elevation, axis, side, cell)
            holes = resample_axis(holes, axis, side, cell)
    return elevation, holes, cell
