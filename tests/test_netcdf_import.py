"""Classic netCDF DEMs (terrain.netcdf) through terrain.importers and `terrain.mapsets import`, on small
files written here with scipy.io.netcdf_file: geometry, holes, scale and offset, and the refusals."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.io import netcdf_file

from terrain.geogrid import cell_metres, resampled_count
from terrain.importers import import_map
from terrain.mapsets import load_map_set
from terrain.mapsets.__main__ import main as mapsets_main
from terrain.plumbing.errors import MapError
from terrain.plumbing.limits import CELL_LIMIT_ENV

STEP = 15.0 / 3600.0  # 15 arc-seconds, GEBCO's grid
FILL = -32767


def write_nc(
    path: Path,
    values: np.ndarray,
    y: np.ndarray,
    x: np.ndarray,
    *,
    axis_units: tuple[str, str] = ("degrees_north", "degrees_east"),
    attributes: dict | None = None,
    version: int = 1,
    extra_variable: bool = False,
) -> Path:
    """A classic netCDF DEM as GEBCO writes one: coordinate variables ``lat`` and ``lon`` (named so
    whatever their units), one 2-D ``elevation`` variable stored (lat, lon)."""
    with netcdf_file(path, "w", version=version) as nc:
        nc.createDimension("lat", len(y))
        nc.createDimension("lon", len(x))
        for name, coord, units in (("lat", y, axis_units[0]), ("lon", x, axis_units[1])):
            variable = nc.createVariable(name, "d", (name,))
            variable[:] = coord
            if units:
                variable.units = units
        elevation = nc.createVariable("elevation", values.dtype.char, ("lat", "lon"))
        elevation[:] = values
        for key, value in (attributes or {"units": "m"}).items():
            setattr(elevation, key, value)
        if extra_variable:
            other = nc.createVariable("slope", "f", ("lat", "lon"))
            other[:] = values
    return path


def geographic(rows: int = 12, cols: int = 20, south: float = 40.0, west: float = 70.0) -> tuple:
    """Heights (int16, row 0 the southernmost, as GEBCO stores them) and their latitudes and longitudes."""
    r, c = np.mgrid[0:rows, 0:cols]
    values = (1000 + 37 * r + 11 * c).astype(np.int16)
    lat = south + STEP * (0.5 + np.arange(rows))
    lon = west + STEP * (0.5 + np.arange(cols))
    return values, lat, lon


def test_a_geographic_grid_is_read_north_up_on_square_metre_cells(tmp_path):
    values, lat, lon = geographic()
    terrain = import_map(write_nc(tmp_path / "dem.nc", values, lat, lon))
    middle = 40.0 + STEP * 12 / 2
    ns, ew = cell_metres((STEP, STEP), middle)
    assert terrain.cell_size == round(ew, 2) and ew < ns
    # the north-south axis is interpolated onto the east-west spacing; the columns stay as they are
    assert terrain.shape == (resampled_count(12, ns, round(ew, 2)), 20)
    assert terrain.elevation[0, 0] == values[-1, 0]  # row 0 is the north edge
    assert terrain.elevation[-1, 0] > values[0, 0] - 1e-9  # the south edge is reached, not passed
    np.testing.assert_array_equal(terrain.elevation[0], values[-1].astype(float))
    meta = terrain.metadata
    assert meta["format"] == "netcdf" and meta["variable"] == "elevation" and meta["crs"] == "geographic"
    assert meta["latitude"] == pytest.approx(middle) and meta["west"] == pytest.approx(70.0)
    assert meta["source_cell_m"] == [round(ns, 4), round(ew, 4)]
    assert not terrain.nogo_mask.any()


def test_fill_values_become_no_go_cells_and_scale_and_offset_apply(tmp_path):
    rows, cols = 6, 7
    raw = np.arange(rows * cols, dtype=np.int16).reshape(rows, cols)
    raw[2, 3] = FILL
    y = 5000.0 - 30.0 * np.arange(rows)  # northing falls down the file: already north up
    x = 1000.0 + 30.0 * np.arange(cols)
    attributes = {"units": "metres", "_FillValue": np.int16(FILL), "scale_factor": 0.5, "add_offset": 100.0}
    path = write_nc(tmp_path / "utm.nc", raw, y, x, axis_units=("m", "m"), attributes=attributes)
    terrain = import_map(path)
    assert terrain.shape == (rows, cols) and terrain.cell_size == 30.0
    assert terrain.metadata["crs"] == "projected" and terrain.metadata["origin"] == [985.0, 5015.0]
    assert terrain.nogo_mask[2, 3] and terrain.nogo_mask.sum() == 1
    want = 0.5 * raw.astype(float) + 100.0
    ok = ~terrain.nogo_mask
    np.testing.assert_array_equal(terrain.elevation[ok], want[ok])
    assert terrain.elevation[2, 3] in {want[1, 3], want[3, 3], want[2, 2], want[2, 4]}  # filled nearby


def test_a_falling_longitude_is_flipped_so_column_0_is_west(tmp_path):
    values, lat, lon = geographic(rows=4, cols=5, south=0.0)
    terrain = import_map(write_nc(tmp_path / "east.nc", values[:, ::-1], lat, lon[::-1], version=2))
    assert terrain.elevation[0, 0] == pytest.approx(values[-1, 0])  # 64-bit offsets (CDF-2) read too
    assert terrain.metadata["west"] == pytest.approx(70.0)


def test_import_writes_a_map_set_of_a_netcdf_file(tmp_path, capsys):
    values, lat, lon = geographic(rows=40, cols=50)
    path = write_nc(tmp_path / "dem.nc", values, lat, lon)
    out = tmp_path / "set"
    assert mapsets_main(["import", str(path), "--out", str(out), "--queries", "2", "--name", "dem"]) == 0
    map_set = load_map_set(out)
    terrain = map_set.load("dem")
    direct = import_map(path)
    np.testing.assert_array_equal(terrain.elevation, direct.elevation)
    assert terrain.cell_size == direct.cell_size
    generator = terrain.metadata["generator"]
    assert generator["format"] == "netcdf" and generator["source"] == "dem.nc"
    assert json.loads((out / "import.json").read_text())["sources"][0]["file"] == "dem.nc"
    assert len(map_set.queries) == 2 and (out / "pictures" / "dem.png").is_file()


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(64)), r"netCDF-4 \(HDF5\).*nccopy -k classic"),
        (lambda p: p.write_bytes(b"CDF\x05" + bytes(64)), r"CDF-5 .*nccopy -k classic"),
        (lambda p: p.write_bytes(b"GIF89a" + bytes(64)), r"not a netCDF file \(it starts with"),
        (lambda p: p.write_bytes(b"CDF\x01\x00\x00"), r"not a readable classic netCDF file"),
    ],
)
def test_what_is_not_classic_netcdf_is_refused_in_one_line(tmp_path, capsys, make, message):
    path = tmp_path / "bad.nc"
    make(path)
    with pytest.raises(MapError, match=message):
        import_map(path)
    assert mapsets_main(["import", str(path), "--out", str(tmp_path / "set")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and str(path) in err[0]


def test_grids_it_cannot_use_are_refused(tmp_path):
    values, lat, lon = geographic()
    uneven = lon.copy()
    uneven[5] += STEP / 3
    cases = {
        "uneven": (write_nc(tmp_path / "uneven.nc", values, lat, uneven), "'lon' is not evenly spaced"),
        "two": (write_nc(tmp_path / "two.nc", values, lat, lon, extra_variable=True), "elevation, slope"),
        "feet": (
            write_nc(tmp_path / "feet.nc", values, lat, lon, attributes={"units": "ft"}),
            "'elevation' is in 'ft'; elevations must be metres",
        ),
        "no units": (
            write_nc(tmp_path / "bare.nc", values, lat, lon, axis_units=("", "")),
            "are in no units \\(y\\) and no units \\(x\\)",
        ),
        "mixed": (
            write_nc(tmp_path / "mixed.nc", values, lat, lon, axis_units=("degrees_north", "m")),
            "are in north and metres",
        ),
        "pole": (write_nc(tmp_path / "pole.nc", values, lat + 50.0, lon), "spans latitudes .* not within"),
    }
    for path, message in cases.values():
        with pytest.raises(MapError, match=message):
            import_map(path)


def test_the_cell_ceiling_is_checked_on_the_header_shape(tmp_path, monkeypatch):
    """The variable is memory-mapped, not read, when its header's shape is compared with the ceiling."""
    values, lat, lon = geographic(rows=30, cols=40)
    path = write_nc(tmp_path / "big.nc", values, lat, lon)
    monkeypatch.setenv(CELL_LIMIT_ENV, str(30 * 40 - 1))
    with pytest.raises(MapError, match=r"variable 'elevation' of 30 x 40 = 1,200 cells is over the limit"):
        import_map(path)


def test_the_resampled_side_of_a_far_north_grid_is_checked_against_the_ceiling_too(tmp_path, monkeypatch):
    values, lat, lon = geographic(rows=10, cols=10, south=80.0)
    path = write_nc(tmp_path / "north.nc", values, lat, lon)
    ns, ew = cell_metres((STEP, STEP), 80.0 + STEP * 5)
    made = resampled_count(10, ns, round(ew, 2))
    assert made > 4 * 10 and math.isclose(ns / ew, 1 / math.cos(math.radians(80.0 + STEP * 5)))
    monkeypatch.setenv(CELL_LIMIT_ENV, str(10 * made - 1))
    with pytest.raises(MapError, match="grid made square of"):
        import_map(path)
