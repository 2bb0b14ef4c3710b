"""Crafted and damaged inputs (issue 34): no file escapes its folder, nothing allocates without a
ceiling, no writer overwrites what it did not make, and no damaged input passes as a silent wrong
number. Each test is one case of the issue; where a case could allocate much memory, the command
runs in a subprocess under an address-space limit, or the test checks that the error comes first."""

from __future__ import annotations

import csv
import errno
import io
import json
import math
import os
import re
import shutil
import subprocess
import sys
import textwrap
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from conftest import made_on_first_use_set, one_error_line, read_csv, tiny_set

from bench.export.__main__ import main as export_main
from bench.run import main as bench_main
from planners.registry import register_planner
from terrain.env import TerrainEnv
from terrain.importers import import_map
from terrain.maps import TerrainMap, load_map
from terrain.mapsets import SHIPPED_SETS_DIR, load_map_set
from terrain.mapsets.__main__ import main as mapsets_main
from terrain.plumbing.command import exit_status
from terrain.plumbing.errors import EnvError, LopaBenchError, ManifestError, MapError, QueryError
from terrain.plumbing.files import folder_lock, sha256_file
from terrain.plumbing.limits import CELL_LIMIT_ENV, DEFAULT_CELL_LIMIT, cell_limit
from terrain.plumbing.names import check_name, file_name

tifffile = pytest.importorskip("tifffile", reason="GeoTIFF needs the geo extra")


def _rewrite_column(path: Path, column: str, old: str, new: str) -> None:
    """Replace ``old`` by ``new`` in ``column`` of the CSV file ``path`` (a crafted manifest)."""
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    fields = list(rows[0])
    for row in rows:
        row[column] = new if row[column] == old else row[column]
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fields)
        writer.writeheader()
        writer.writerows(rows)


# --- 1. names that reach a path ------------------------------------------------------------------


@pytest.mark.parametrize("name", ["../../escape", "/tmp/abs", ".hidden", "a/b", "a b", "x|y", "", "-opt"])
def test_name_rule_refuses_what_could_leave_a_folder(name):
    with pytest.raises(LopaBenchError, match="not file-safe"):
        check_name(name, "map", "here")
    with pytest.raises(LopaBenchError, match="not file-safe"):
        file_name(name, suffix=".map")


def test_name_rule_keeps_the_shipped_names():
    for name in ("test_000", "rugged-test_000", "case1", "q0", "lopa-wide", "real-test", "N36W084_r0c1"):
        assert check_name(name, "map", "here") == name
    assert file_name("m", "case1", suffix=".md") == "m_case1.md"


@pytest.mark.parametrize("bad", ["../../../escaped", "/tmp/escaped_abs"])
def test_manifest_map_name_that_escapes_is_refused_before_any_write(tmp_path, capsys, bad):
    root = tiny_set(tmp_path / "sets")
    for name in ("manifest.csv", "queries.csv"):
        _rewrite_column(root / name, "map", "a", bad)
    with pytest.raises(ManifestError, match="map name .* is not file-safe"):
        load_map_set(root)
    out = tmp_path / "deep" / "er" / "scen"
    assert export_main(["scen", str(root), "--out", str(out)]) == 2
    assert "not file-safe" in one_error_line(capsys)
    assert not list(tmp_path.rglob("*.map")) and not list(tmp_path.rglob("*.scen"))
    assert not Path("/tmp/escaped_abs.map").exists()


def test_query_id_with_a_separator_is_refused(tmp_path):
    root = tiny_set(tmp_path / "sets")
    _rewrite_column(root / "queries.csv", "query", "q1", "../case1")
    with pytest.raises(QueryError, match="query name '../case1' is not file-safe"):
        load_map_set(root)


def test_planner_name_with_a_bar_is_refused():
    with pytest.raises(LopaBenchError, match="planner name 'a|b' is not file-safe"):
        register_planner("a|b")


# --- 2. a size ceiling before any allocation ------------------------------------------------------

BOUND_BYTES = 1536 << 20
"""The address space a child that reads a crafted file may have (1.5 GB): a regression fails, it never
takes the machine's memory."""


def bounded(code: str) -> tuple[int, str, float]:
    """Run the Python ``code`` in a child under :data:`BOUND_BYTES` of address space; returns its exit
    status, its stderr and its peak resident memory in MB (``VmHWM``, the last line it prints on
    stdout: ``ru_maxrss`` would be the forking test process's own, which exec keeps)."""
    child = "\n".join(
        [
            "import resource, sys",
            f"resource.setrlimit(resource.RLIMIT_AS, ({BOUND_BYTES}, {BOUND_BYTES}))",
            "try:",
            textwrap.indent(textwrap.dedent(code), "    "),
            "finally:",
            "    status = open('/proc/self/status').read().split('VmHWM:')[1]",
            "    print(status.split()[0])",
        ]
    )
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, "-c", child], capture_output=True, text=True, env=env, timeout=120,
        cwd=Path(__file__).resolve().parents[1],
    )  # fmt: skip
    return done.returncode, done.stderr, float(done.stdout.strip().splitlines()[-1]) / 1024


def _import_command(*argv: str) -> str:
    return f"from terrain.mapsets.__main__ import main\nsys.exit(main({list(argv)!r}))"


def _lying_tiff(path: Path, claimed: tuple[int, int], scale: tuple[float, float] = (100.0, 100.0)) -> Path:
    """A deflated 16 x 16 projected GeoTIFF whose header then claims ``claimed`` cells: under 1 KB."""
    tags = [(33550, "d", 3, (*scale, 0.0), False), (33922, "d", 6, (0.0,) * 6, False)]
    tifffile.imwrite(path, np.zeros((16, 16), np.int16), compression="zlib", rowsperstrip=16, extratags=tags)
    if claimed != (16, 16):
        with tifffile.TiffFile(path, mode="r+b") as tif:
            tags_of = tif.pages[0].tags
            tags_of["ImageLength"].overwrite(claimed[0])
            tags_of["ImageWidth"].overwrite(claimed[1])
            tags_of["RowsPerStrip"].overwrite(claimed[0])
    return path


def test_tiff_claiming_60000_squared_cells_is_refused_from_its_header(tmp_path):
    tif = _lying_tiff(tmp_path / "bomb.tif", (60_000, 60_000))
    assert tif.stat().st_size < 1000
    status, err, peak_mb = bounded(_import_command("import", str(tif), "--out", str(tmp_path / "set")))
    assert status == 2 and err.count("\n") == 1 and "over the limit" in err, err
    assert peak_mb < 400
    assert not (tmp_path / "set").exists()


def test_pixel_scale_that_would_resample_to_1e10_cells_is_refused_first(tmp_path):
    tif = _lying_tiff(tmp_path / "stretched.tif", (16, 16), scale=(10_000.0, 0.01))
    status, err, peak_mb = bounded(_import_command("import", str(tif), "--out", str(tmp_path / "set")))
    assert status == 2 and "made square" in err and "over the limit" in err, err
    assert peak_mb < 400


def test_the_ceiling_is_set_by_flag_and_by_environment(tmp_path, capsys, monkeypatch):
    tif = _lying_tiff(tmp_path / "small.tif", (16, 16))
    out = tmp_path / "set"
    assert mapsets_main(["import", str(tif), "--out", str(out), "--max-cells", "100"]) == 2
    assert "256 cells is over the limit of 100 cells" in one_error_line(capsys)
    monkeypatch.setenv(CELL_LIMIT_ENV, "255")
    assert mapsets_main(["import", str(tif), "--out", str(out)]) == 2
    assert "over the limit of 255 cells" in one_error_line(capsys)
    assert cell_limit() == 255
    monkeypatch.delenv(CELL_LIMIT_ENV)
    assert cell_limit() == DEFAULT_CELL_LIMIT >= 10_000 * 10_000


def _deflated_zeros_npz(path: Path, shape: tuple[int, int]) -> Path:
    """A map file of ``shape`` zeros written in pieces (never held in memory), plus a cell size."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        with archive.open("elevation.npy", "w", force_zip64=True) as handle:
            np.lib.format.write_array_header_1_0(
                handle, {"descr": "<f8", "fortran_order": False, "shape": shape}
            )
            block = bytes(8 << 20)
            left = shape[0] * shape[1] * 8
            while left:
                handle.write(block[: min(left, len(block))])
                left -= min(left, len(block))
        buffer = io.BytesIO()
        np.lib.format.write_array(buffer, np.float64(100.0))
        archive.writestr("cell_size.npy", buffer.getvalue())
    return path


def test_npz_of_12000_squared_zeros_is_refused_before_it_is_inflated(tmp_path):
    bomb = _deflated_zeros_npz(tmp_path / "zeros.npz", (12_000, 12_000))
    assert bomb.stat().st_size < 2 << 20
    status, err, peak_mb = bounded(f"from terrain.maps import load_map\nload_map({str(bomb)!r})")
    assert status == 1 and "MapError" in err and "over the limit" in err, err
    assert peak_mb < 400


def test_npz_larger_than_its_manifest_row_is_refused_before_it_is_inflated(tmp_path):
    root = tiny_set(tmp_path / "sets")
    manifest = (root / "manifest.csv").read_text()
    bomb = _deflated_zeros_npz(root / "a.npz", (2_800, 2_800))  # under the ceiling and the size guard
    digest = sha256_file(bomb)
    lines = [
        ",".join([*line.split(",")[:5], digest]) if line.startswith("a,") else line
        for line in manifest.splitlines()
    ]
    (root / "manifest.csv").write_text("\n".join(lines) + "\n")
    code = f"from terrain.mapsets import load_map_set\nload_map_set({str(root)!r}).load('a')"
    status, err, peak_mb = bounded(code)
    assert status == 1 and "ManifestError" in err and "2800x2800 cells, manifest says 16x16" in err, err
    assert peak_mb < 400


def test_edited_generated_json_is_refused_before_the_map_is_made(tmp_path, monkeypatch):
    monkeypatch.setenv("LOPA_BENCH_CACHE", str(tmp_path / "cache"))
    root, _, _ = made_on_first_use_set(tmp_path / "set", 40, 10)
    shutil.rmtree(tmp_path / "cache")
    recipes = json.loads((root / "generated.json").read_text())
    for recipe in recipes.values():
        recipe["generator"] |= {"rows": 20_000, "cols": 20_000}
    (root / "generated.json").write_text(json.dumps(recipes))
    with pytest.raises(ManifestError, match="makes 20000x20000 cells, .* says 40x40"):
        load_map_set(root).load("g1")
    manifest = (root / "manifest.csv").read_text().replace(",40,40,", ",20000,20000,")
    (root / "manifest.csv").write_text(manifest)
    with pytest.raises(MapError, match="20000 x 20000 = 400,000,000 cells is over the limit"):
        load_map_set(root)


# --- 2 (continued). a small file's claim held to its size: the decompression-bomb guard --------------

PEAK_WRAPPER = """
import resource, subprocess, sys
limit = int(sys.argv[1])
done = subprocess.run(
    sys.argv[2:], capture_output=True, text=True,
    preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit)),
)
sys.stderr.write(done.stderr)
print(done.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""
"""Runs a command as the only child of a small Python process and prints its exit status and peak
resident memory (``RUSAGE_CHILDREN`` of that process: the test process's own memory, which a child
forked from it would report, is not counted)."""


def command_peak(*argv: str, address_space: int = 2 * BOUND_BYTES) -> tuple[int, str, float]:
    """Run ``python -m <argv>`` under ``address_space`` bytes (so a regression fails, never takes the
    machine); returns its exit status, its stderr and its peak resident memory in MB."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
    env.pop(CELL_LIMIT_ENV, None)
    done = subprocess.run(
        [sys.executable, "-c", PEAK_WRAPPER, str(address_space), sys.executable, "-m", *argv],
        capture_output=True, text=True, env=env, timeout=600, cwd=Path(__file__).resolve().parents[1],
    )  # fmt: skip
    status, peak_kb = done.stdout.split()
    return int(status), done.stderr, int(peak_kb) / 1024


def _assert_bomb_refused(status: int, err: str, peak_mb: float, path: Path) -> None:
    """Exit 2, one line naming the file, the ratio and how to allow it, in well under 1.5 GB."""
    assert status == 2 and err.startswith("error: ") and err.count("\n") == 1, err
    assert str(path) in err and "cells a byte, over the 8 a byte" in err, err
    assert "--max-cells" in err and CELL_LIMIT_ENV in err, err
    assert peak_mb < 1536, peak_mb


BOMB_SIDE = 7000
"""49 M cells: under the 1e8 ceiling, so only the file-size guard stands between a file of a few
hundred kilobytes and 0.4 GB of elevations (several GB to import)."""


def test_tiff_bomb_under_the_ceiling_is_refused_by_its_size(tmp_path):
    tif = _lying_tiff(tmp_path / "bomb.tif", (BOMB_SIDE, BOMB_SIDE))
    assert tif.stat().st_size < 1 << 20
    argv = ["import", str(tif), "--out", str(tmp_path / "s")]
    _assert_bomb_refused(*command_peak("terrain.mapsets", *argv), tif)
    assert not (tmp_path / "s").exists()


def test_npz_bomb_under_the_ceiling_is_refused_by_its_size(tmp_path):
    bomb = _deflated_zeros_npz(tmp_path / "zeros.npz", (BOMB_SIDE, BOMB_SIDE))
    assert bomb.stat().st_size < 1 << 20
    argv = ["--maps", str(bomb), "--planners", "straight", "--out", str(tmp_path / "run"), "--no-progress"]
    _assert_bomb_refused(*command_peak("bench.run", *argv), bomb)


def test_npy_bomb_under_the_ceiling_is_refused_by_its_size(tmp_path):
    bomb = tmp_path / "claims.npy"
    with open(bomb, "wb") as handle:
        np.lib.format.write_array_header_1_0(
            handle, {"descr": "<f8", "fortran_order": False, "shape": (BOMB_SIDE, BOMB_SIDE)}
        )
        handle.write(bytes(4096))
    argv = ["import", str(bomb), "--cell-size", "10", "--out", str(tmp_path / "s")]
    _assert_bomb_refused(*command_peak("terrain.mapsets", *argv), bomb)


def test_asc_header_claiming_more_than_its_text_is_refused_by_its_size(tmp_path):
    asc = tmp_path / "claims.asc"
    asc.write_text(f"ncols {BOMB_SIDE}\nnrows {BOMB_SIDE}\ncellsize 10\n" + "1 2\n3 4\n" * 1000)
    argv = ["import", str(asc), "--out", str(tmp_path / "s")]
    _assert_bomb_refused(*command_peak("terrain.mapsets", *argv), asc)


def test_generated_json_recipe_over_the_free_size_is_refused_before_it_is_made(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("LOPA_BENCH_CACHE", str(cache))  # the child's too
    root, _, _ = made_on_first_use_set(tmp_path / "set", 40, 10)
    shutil.rmtree(cache)
    recipes = json.loads((root / "generated.json").read_text())
    for recipe in recipes.values():
        recipe["generator"] |= {"rows": 4000, "cols": 4000}
    (root / "generated.json").write_text(json.dumps(recipes))
    (root / "manifest.csv").write_text((root / "manifest.csv").read_text().replace(",40,40,", ",4000,4000,"))
    argv = ["--maps", str(root), "--planners", "straight", "--out", str(tmp_path / "run"), "--no-progress"]
    status, err, peak_mb = command_peak("bench.run", *argv)
    _assert_bomb_refused(status, err, peak_mb, root / "generated.json")
    assert "recipe of g1.npz of 4000 x 4000 = 16,000,000 cells" in err
    assert not cache.exists()


def _zeros_tiff(path: Path, side: int) -> Path:
    """A deflated ``side x side`` projected GeoTIFF of zeros: a real file, about 200 cells a byte."""
    tags = [(33550, "d", 3, (100.0, 100.0, 0.0), False), (33922, "d", 6, (0.0,) * 6, False)]
    tifffile.imwrite(path, np.zeros((side, side), np.int16), compression="zlib", extratags=tags)
    return path


def test_an_explicit_ceiling_lifts_the_size_guard(tmp_path, monkeypatch):
    from terrain.plumbing import limits

    tif = _zeros_tiff(tmp_path / "ocean.tif", 300)
    monkeypatch.setattr(limits, "BOMB_FREE_CELLS", 10_000)  # a file of 90 000 cells at 8 a byte: 11 KB
    assert 8 * tif.stat().st_size < 90_000
    with pytest.raises(MapError, match=r"ocean.tif: raster of 300 x 300 = 90,000 cells from a file of"):
        import_map(tif)
    with limits.cell_limit_set(90_000):
        assert import_map(tif).shape == (300, 300)
    monkeypatch.setenv(CELL_LIMIT_ENV, str(DEFAULT_CELL_LIMIT))
    assert import_map(tif).shape == (300, 300)


def test_every_shipped_map_file_is_far_from_the_size_guard():
    from terrain.maps import map_file_shape
    from terrain.plumbing.limits import CELLS_PER_BYTE

    files = sorted(SHIPPED_SETS_DIR.glob("*/*.npz"))
    assert len(files) > 100
    densest = max(math.prod(map_file_shape(f)) / f.stat().st_size for f in files)
    assert densest < CELLS_PER_BYTE / 10


def _geotiff_3000(path: Path) -> Path:
    """A 3000 x 3000 float32 projected GeoTIFF of rolling relief (30 m cells) with a NODATA hole, as a
    user's DEM tile: 30 MB deflated."""
    import scipy.ndimage

    side = 3000
    r, c = np.mgrid[0:side, 0:side].astype(np.float32)
    noise = scipy.ndimage.gaussian_filter(np.random.default_rng(0).normal(size=(side, side)), 8)
    values = (300 + 40 * (np.sin(r / 60) + np.cos(c / 70)) + 400 * noise).astype(np.float32)
    values[100:140, 200:260] = -9999.0
    geokeys = (1, 1, 0, 1, 1024, 0, 1, 1)
    tags = [
        (33550, "d", 3, (30.0, 30.0, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, 500000.0, 4000000.0, 0.0), False),
        (34735, "H", len(geokeys), geokeys, False),
        (42113, "s", 0, "-9999", False),
    ]
    tifffile.imwrite(path, values, compression="zlib", extratags=tags)
    return path


@pytest.mark.slow
def test_import_of_a_3000_squared_geotiff_stays_under_1_5_gb(tmp_path):
    tif = _geotiff_3000(tmp_path / "dem3000.tif")
    status, err, peak_mb = command_peak(
        "terrain.mapsets", "import", str(tif), "--out", str(tmp_path / "s"), address_space=4 * BOUND_BYTES
    )
    assert status == 0, err
    assert peak_mb < 1536, peak_mb
    assert load_map_set(tmp_path / "s").load("dem3000").shape == (3000, 3000)


# --- 8. inputs that passed silently ------------------------------------------------------------------


def test_asc_header_key_given_twice_is_refused(tmp_path):
    asc = tmp_path / "twice.asc"
    asc.write_text("ncols 2\nnrows 2\ncellsize 10\ncellsize 30\n1 2\n3 4\n")
    with pytest.raises(MapError, match="gives cellsize a second time"):
        import_map(asc)


def test_asc_header_over_the_ceiling_is_refused_before_its_values_are_read(tmp_path):
    asc = tmp_path / "huge.asc"
    asc.write_text("ncols 60000\nnrows 60000\ncellsize 10\n1 2\n3 4\n")
    with pytest.raises(MapError, match="over the limit"):
        import_map(asc)


def test_two_page_tiff_is_refused(tmp_path):
    tif = tmp_path / "two.tif"
    tags = [(33550, "d", 3, (100.0, 100.0, 0.0), False), (33922, "d", 6, (0.0,) * 6, False)]
    with tifffile.TiffWriter(tif) as writer:
        for _ in range(2):
            writer.write(np.zeros((8, 8), np.float32), extratags=tags)
    with pytest.raises(MapError, match="holds 2 pages"):
        import_map(tif)


def test_crop_zero_is_refused(tmp_path, capsys):
    tif = _lying_tiff(tmp_path / "small.tif", (16, 16))
    assert mapsets_main(["import", str(tif), "--out", str(tmp_path / "set"), "--crop", "0"]) == 2
    assert "--crop 0 must be from 2" in one_error_line(capsys)


@pytest.mark.parametrize("dtype", ["datetime64[D]", [("a", "f8")], "complex128", "bool"])
def test_npz_of_non_numbers_is_refused_as_elevation(tmp_path, dtype):
    path = tmp_path / "odd.npz"
    np.savez(path, elevation=np.zeros((4, 4), dtype=dtype), cell_size=np.float64(10.0))
    with pytest.raises(MapError, match="real numbers"):
        load_map(path)


@pytest.mark.parametrize(
    ("scale", "tie", "message"),
    [
        ((100.0,), (0.0,) * 6, "ModelPixelScale has 1 values"),
        ((100.0, 100.0, 0.0), (0.0, 0.0, 0.0), "ModelTiepoint 3"),
        ((0.0, 100.0, 0.0), (0.0,) * 6, "must be finite and > 0"),
    ],
)
def test_malformed_georeferencing_tags_are_one_line(tmp_path, scale, tie, message):
    tif = tmp_path / "tags.tif"
    tags = [(33550, "d", len(scale), scale, False), (33922, "d", len(tie), tie, False)]
    tifffile.imwrite(tif, np.zeros((8, 8), np.float32), extratags=tags)
    with pytest.raises(MapError, match=message):
        import_map(tif)


@pytest.mark.parametrize("top", [90.0, 95.0])
def test_geographic_grid_off_the_globe_is_refused(tmp_path, top):
    tif = tmp_path / "pole.tif"
    tags = [
        (33550, "d", 3, (0.001, 0.001, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, 10.0, top + 0.004, 0.0), False),
        (34735, "H", 8, (1, 1, 0, 1, 1024, 0, 1, 2), False),
    ]
    tifffile.imwrite(tif, np.zeros((8, 8), np.float32), extratags=tags)
    with pytest.raises(MapError, match="not within -90..90"):
        import_map(tif)


def test_hgt_corner_off_the_globe_is_refused(tmp_path):
    hgt = tmp_path / "N95E010.hgt"
    np.zeros((1201, 1201), ">i2").tofile(hgt)
    with pytest.raises(MapError, match="not on the globe"):
        import_map(hgt)


# --- 9. the environment after its episode ends; one line for what the system refuses ---------------


def test_env_refuses_step_after_termination_until_reset(small_map):
    env = TerrainEnv([small_map])
    env.reset(options={"start": (0, 0), "goal": (0, 1)})
    _, reward, terminated, _, _ = env.step(2)  # east, onto the goal
    assert terminated
    for _ in range(3):
        with pytest.raises(EnvError, match="episode ended at the target; call reset"):
            env.step(6)
    env.reset(options={"start": (0, 0), "goal": (0, 1)})
    assert env.step(2)[1] == reward


def test_env_reset_with_options_that_are_no_dict_is_one_line(small_map):
    env = TerrainEnv([small_map])
    with pytest.raises(EnvError, match="reset options must be a dict or None, got 5"):
        env.reset(options=5)


@pytest.mark.parametrize(
    "exc",
    [OSError(errno.ENOSPC, "No space left on device", "runs/x/runs.csv"), MemoryError()],
    ids=["disk-full", "memory"],
)
def test_os_and_memory_errors_are_one_line_exit_2(capsys, exc):
    @exit_status
    def failing(argv):
        raise exc

    assert failing([]) == 2
    line = one_error_line(capsys)
    assert ("runs/x/runs.csv: No space left on device" in line) or ("out of memory" in line)


def test_out_that_is_a_file_is_one_line(tmp_path, capsys):
    tif = _lying_tiff(tmp_path / "small.tif", (16, 16))
    (tmp_path / "file").write_text("not a folder")
    assert mapsets_main(["import", str(tif), "--out", str(tmp_path / "file" / "set")]) == 2
    assert "Not a directory" in one_error_line(capsys)


# --- 3 and 7. cost models checked once per map; the oracle under the time limit ----------------------

COST_PLUGIN = """
import time
import numpy as np
from terrain.cost import PaperCost
from terrain.cost_models import register_cost_model


@register_cost_model("crafted-negative")
class Negative(PaperCost):
    def price(self, d_xy, dh, distance):
        energy, cost = super().price(d_xy, dh, distance)
        return energy, np.full(np.broadcast(cost).shape, -1.0)


@register_cost_model("crafted-nan")
class NotANumber(PaperCost):
    def price(self, d_xy, dh, distance):
        energy, cost = super().price(d_xy, dh, distance)
        return energy, np.full(np.broadcast(cost).shape, np.nan)


@register_cost_model("crafted-nan-bound")
class NotANumberBound(PaperCost):
    def lower_bound(self, terrain, goal):
        return np.full(terrain.shape, np.nan)


@register_cost_model("crafted-flat-bound")
class FlatBound(PaperCost):
    def lower_bound(self, terrain, goal):
        return np.zeros(terrain.rows)


@register_cost_model("crafted-slow")
class Slow(PaperCost):
    def price(self, d_xy, dh, distance):
        if np.size(dh) > 100:  # a whole map: the oracle's pricing
            time.sleep(30)
        return super().price(d_xy, dh, distance)
"""


@pytest.fixture
def cost_plugin(tmp_path, monkeypatch) -> Iterator[str]:
    """The crafted models' plug-in module; the models it registers are gone after the test (the
    registry is one per process, and other test files in the same worker list it)."""
    from terrain import cost_models

    (tmp_path / "crafted_costs.py").write_text(COST_PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    registered = dict(cost_models._REGISTRY)
    yield "crafted_costs"
    cost_models._REGISTRY.clear()
    cost_models._REGISTRY.update(registered)
    sys.modules.pop("crafted_costs", None)


@pytest.mark.parametrize(
    ("model", "message"),
    [
        (("--cost-model", "crafted-negative"), "'crafted-negative' .* no finite number >= 0 .* costs -1.0"),
        (("--cost-model", "crafted-nan"), "'crafted-nan' .* cost no finite number >= 0 .* costs nan"),
        (("--cost", "mu=1e308"), "'paper' .*mu=1e\\+308.* cost no finite number >= 0 .* costs inf"),
        (("--cost-model", "crafted-nan-bound"), "'crafted-nan-bound': lower_bound is nan at cell"),
        (("--cost-model", "crafted-flat-bound"), "'crafted-flat-bound': lower_bound gave float64 of shape"),
    ],
    ids=["negative", "nan", "mu-1e308", "nan-bound", "bound-shape"],
)
def test_a_cost_model_that_prices_wrongly_stops_the_run_in_one_line(
    tmp_path, capsys, cost_plugin, model, message
):
    root = tiny_set(tmp_path / "sets")
    argv = ["--maps", str(root), "--planners", "astar,straight", "--plugin", cost_plugin, *model]
    started = time.monotonic()
    status = bench_main([*argv, "--out", str(tmp_path / "out"), "--no-figures", "--no-progress"])
    line = one_error_line(capsys)
    assert status == 2 and re.search(message, line), line
    assert time.monotonic() - started < 30


def test_the_exact_optimum_runs_under_the_time_limit(tmp_path, capsys, cost_plugin):
    root = tiny_set(tmp_path / "sets")
    argv = ["--maps", str(root), "--planners", "straight", "--plugin", cost_plugin, "--queries", "q1"]
    argv += ["--cost-model", "crafted-slow", "--time-limit", "0.5", "--out", str(tmp_path / "out")]
    started = time.monotonic()
    assert bench_main([*argv, "--no-figures", "--no-progress"]) == 0
    assert time.monotonic() - started < 25
    rows = read_csv(tmp_path / "out" / "runs.csv")
    assert len(rows) == 2 and all(r["error"].startswith("time limit: exact optimum stopped") for r in rows)


# --- 4. an import never replaces what it did not make ----------------------------------------------


def test_import_refuses_a_folder_that_is_not_an_earlier_import(tmp_path, capsys):
    tif = _lying_tiff(tmp_path / "small.tif", (16, 16))
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    assert mapsets_main(["import", str(tif), "--out", str(out)]) == 2
    assert "is not empty and not an import" in one_error_line(capsys)
    assert sorted(p.name for p in out.iterdir()) == ["thesis.tex"]


def test_import_refuses_a_shipped_set(capsys):
    shipped = SHIPPED_SETS_DIR / "test"
    before = {p.name: p.stat().st_mtime_ns for p in shipped.iterdir()}
    assert mapsets_main(["import", str(shipped / "test_000.npz"), "--out", str(shipped)]) == 2
    assert "is a shipped set's folder" in one_error_line(capsys)
    assert {p.name: p.stat().st_mtime_ns for p in shipped.iterdir()} == before


def test_import_replaces_an_earlier_import_of_the_same_inputs_only(tmp_path, capsys):
    tif = _lying_tiff(tmp_path / "small.tif", (16, 16))
    out = str(tmp_path / "set")
    assert mapsets_main(["import", str(tif), "--out", out, "--queries", "2"]) == 0
    manifest = (tmp_path / "set" / "manifest.csv").read_bytes()
    assert mapsets_main(["import", str(tif), "--out", out, "--queries", "2"]) == 0
    assert (tmp_path / "set" / "manifest.csv").read_bytes() == manifest
    capsys.readouterr()
    assert mapsets_main(["import", str(tif), "--out", out, "--queries", "3"]) == 2
    assert "is not empty and of other inputs" in one_error_line(capsys)


def test_a_second_import_into_a_locked_folder_is_refused(tmp_path):
    out = tmp_path / "set"
    out.mkdir()
    with folder_lock(out, "an import"):
        child = subprocess.run(
            [sys.executable, "-c", f"from terrain.plumbing.files import folder_lock\n"
             f"with folder_lock({str(out)!r}, 'another import'): pass"],
            capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1],
        )  # fmt: skip
    assert child.returncode == 1 and "another import is writing there" in child.stderr


# --- 5 and 6. ompl-db replaces only an earlier export, and exports only complete runs ---------------


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("run")
    argv = ["--maps", str(tiny_set(root / "sets")), "--planners", "straight,astar"]
    argv += ["--out", str(root / "run")]
    assert bench_main([*argv, "--no-figures", "--no-progress"]) == 0
    return root / "run"


def _copy(run: Path, where: Path) -> Path:
    return Path(shutil.copytree(run, where / "run"))


@pytest.mark.parametrize("target", ["runs.csv", "inside/new.db", "."], ids=["runs.csv", "inside", "itself"])
def test_ompl_db_refuses_a_target_inside_the_run(finished_run, tmp_path, capsys, target):
    run = _copy(finished_run, tmp_path)
    before = (run / "runs.csv").read_bytes()
    assert export_main(["ompl-db", str(run), str(run / target)]) == 2
    assert "lies inside the run" in one_error_line(capsys)
    assert (run / "runs.csv").read_bytes() == before and not (run / "inside").exists()


def test_ompl_db_refuses_a_file_that_is_no_ompl_database_and_a_folder(finished_run, tmp_path, capsys):
    precious = tmp_path / "notes.db"
    precious.write_text("not a database")
    assert export_main(["ompl-db", str(finished_run), str(precious)]) == 2
    assert "is not an OMPL benchmark database; it is not replaced" in one_error_line(capsys)
    assert precious.read_text() == "not a database"
    assert export_main(["ompl-db", str(finished_run), str(tmp_path)]) == 2
    assert "is a folder" in one_error_line(capsys)


def test_ompl_db_replaces_an_earlier_export(finished_run, tmp_path):
    out = tmp_path / "arena.db"
    assert export_main(["ompl-db", str(finished_run), str(out)]) == 0
    assert export_main(["ompl-db", str(finished_run), str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arena.db"]  # no temporary file left


def test_ompl_db_refuses_a_run_stopped_part_way(finished_run, tmp_path, capsys):
    run = _copy(finished_run, tmp_path)
    meta = json.loads((run / "meta.json").read_text())
    (run / "meta.json").write_text(json.dumps({**meta, "complete": False}))
    assert export_main(["ompl-db", str(run), str(tmp_path / "out.db")]) == 2
    assert "the run is not complete" in one_error_line(capsys)
    assert not (tmp_path / "out.db").exists()


def test_ompl_db_refuses_rows_that_differ_from_their_checksums(finished_run, tmp_path, capsys):
    run = _copy(finished_run, tmp_path)
    lines = (run / "runs.csv").read_text().splitlines()
    phantom = ",".join(["b", "q9", *lines[-1].split(",")[2:]])  # a solved row that no run computed
    (run / "runs.csv").write_text("\n".join([*lines, phantom]) + "\n")
    assert export_main(["ompl-db", str(run), str(tmp_path / "out.db")]) == 2
    assert "rows have no inputs record" in one_error_line(capsys)
    (run / "runs.csv").write_text("\n".join(lines[:-1] + [lines[-1].replace(",True,", ",True,1")]) + "\n")
    assert export_main(["ompl-db", str(run), str(tmp_path / "out.db")]) == 2
    assert "differ from what the harness wrote" in one_error_line(capsys)


# --- the rest of the list --------------------------------------------------------------------


def test_a_map_file_that_links_outside_the_set_is_refused_before_it_is_read(tmp_path, monkeypatch):
    from terrain import mapsets

    root = tiny_set(tmp_path / "sets")
    outside = tmp_path / "secret.npz"
    shutil.move(root / "a.npz", outside)
    (root / "a.npz").symlink_to(outside)
    hashed: list[Path] = []
    monkeypatch.setattr(mapsets, "sha256_file", lambda path: hashed.append(Path(path)) or "0" * 64)
    with pytest.raises(ManifestError, match="a.npz: is a link to a file outside the set's folder") as caught:
        load_map_set(root).load("a")
    assert hashed == [] and sha256_file(outside) not in str(caught.value)
    (root / "b-copy.npz").symlink_to(root / "b.npz")  # a link inside the set is a file of the set
    _rewrite_column(root / "manifest.csv", "file", "b.npz", "b-copy.npz")
    monkeypatch.undo()
    assert load_map_set(root).load("b").shape == (16, 16)


def _steep_map(island: int = 0, side: int = 60) -> TerrainMap:
    """A ``side x side`` map of 100 m cells whose every move is too steep (1 km up a row, 2 km up a
    column, so 1 to 3 km a move), but for a flat ``island x island`` patch at its top-left corner."""
    rows, cols = np.indices((side, side))
    elevation = 1000.0 * (rows + 2 * cols)
    elevation[:island, :island] = 0.0
    return TerrainMap(elevation, 100.0, name="steep")


@pytest.fixture
def searches(monkeypatch) -> list[tuple]:
    """The (start, goal) of every exact search the query sampler runs."""
    from terrain import sampling

    calls: list[tuple] = []
    search = sampling.query_optimum
    counted = lambda t, s, g, m: calls.append((s, g)) or search(t, s, g, m)  # noqa: E731
    monkeypatch.setattr(sampling, "query_optimum", counted)
    return calls


def test_sampling_on_a_map_without_a_passable_move_fails_at_once(searches):
    from terrain.sampling import sample_query

    rng = np.random.default_rng(0)
    with pytest.raises(QueryError, match="'steep': no reachable start/goal: no passable move on the map"):
        sample_query(_steep_map(), "q0", rng, 1000.0)
    assert searches == [] and rng.integers(1 << 30) == np.random.default_rng(0).integers(1 << 30)


def test_sampling_on_a_tiny_passable_island(searches):
    from terrain.sampling import sample_query

    steep = _steep_map(island=4)
    with pytest.raises(QueryError, match=r"start/goal 3000 m apart: .* at most 424\.264 m apart"):
        sample_query(steep, "q0", np.random.default_rng(0), 3000.0)
    assert searches == []
    query = sample_query(steep, "q0", np.random.default_rng(0), 200.0)
    assert max(query.start + query.goal) < 4
    assert searches and all(max(s + g) < 4 for s, g in searches)  # only draws on the island searched


def test_bench_run_of_a_file_whose_stem_is_no_name_points_to_what_exists(tmp_path, capsys):
    tif = _lying_tiff(tmp_path / "my dem.tif", (16, 16))
    assert bench_main(["--maps", str(tif), "--planners", "straight", "--out", str(tmp_path / "run")]) == 2
    line = one_error_line(capsys)
    assert "map name 'my dem' is not file-safe" in line
    assert f"python -m terrain.mapsets import {tif} --name NAME --out SET" in line and "--maps SET" in line
