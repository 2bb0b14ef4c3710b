"""The in-memory map type and the contract's ``.npz`` map file (contract sections 1 and 3).

A :class:`TerrainMap` is an elevation grid in metres, indexed ``[row, col]``, with
square cells of ``cell_size`` metres, and an optional no-go mask (cells no vehicle may
enter: water, buildings, NODATA). It checks itself on construction, so any map that
exists is usable: finite, 2-D, at least 2 x 2, ``cell_size > 0``, a boolean mask of the
elevation's shape.

:func:`save_map` writes byte-identical files for identical maps (fixed zip timestamps),
which is what lets the shipped map sets regenerate byte for byte.
"""

from __future__ import annotations

import functools
import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from terrain.moves import Cell
from terrain.plumbing.errors import MapError
from terrain.plumbing.files import atomic_write
from terrain.plumbing.limits import check_cells

_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True, eq=False)
class TerrainMap:
    """A 2.5D map: elevation in metres on a square grid.

    Arguments:
        elevation: 2-D array ``[row, col]`` of finite elevations, metres (stored as float64,
            read-only).
        cell_size: horizontal size of a cell, metres, > 0.
        name: a name for messages and tables.
        metadata: free-form facts about the map (``seed``, ``generator`` parameters, source file).
        source: the file the map came from, used in error messages.
        nogo: optional 2-D bool array of the elevation's shape, True where no vehicle may enter
            the cell. ``None`` or an all-False mask both mean "no no-go cells" and are stored as
            ``None``, so a map without no-go cells saves exactly as a map without a mask.
    """

    elevation: np.ndarray
    cell_size: float
    name: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    nogo: np.ndarray | None = None

    def __post_init__(self) -> None:
        where = self.source or self.name or "map"
        try:
            raw = np.asarray(self.elevation)
            if raw.dtype.kind not in "iuf":  # bool, complex, datetime, structured: float without a word
                raise TypeError(f"dtype {raw.dtype}, not real numbers")
            z = np.array(raw, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise MapError(f"{where}: elevation is not numeric: {exc}") from exc
        if z.ndim != 2:
            raise MapError(f"{where}: elevation must be 2-D, got shape {z.shape}")
        if z.shape[0] < 2 or z.shape[1] < 2:
            raise MapError(f"{where}: map must be at least 2 x 2 cells, got {z.shape[0]} x {z.shape[1]}")
        if not np.isfinite(z).all():
            bad = np.argwhere(~np.isfinite(z))[0]
            raise MapError(
                f"{where}: elevation has {int((~np.isfinite(z)).sum())} NaN/inf values "
                f"(first at row {bad[0]}, col {bad[1]})"
            )
        try:
            cell_size = float(self.cell_size)
        except (TypeError, ValueError) as exc:
            raise MapError(f"{where}: cell_size is not a number: {self.cell_size!r}") from exc
        if not np.isfinite(cell_size) or cell_size <= 0:
            raise MapError(f"{where}: cell_size must be a finite number > 0, got {cell_size}")
        z.setflags(write=False)
        object.__setattr__(self, "elevation", z)
        object.__setattr__(self, "cell_size", cell_size)
        object.__setattr__(self, "nogo", _checked_mask(self.nogo, z.shape, where))

    @property
    def shape(self) -> tuple[int, int]:
        return self.elevation.shape  # type: ignore[return-value]

    @property
    def rows(self) -> int:
        return self.elevation.shape[0]

    @functools.cached_property
    def relief(self) -> float:
        """The span of the elevations, ``max - min`` metres, computed once per map (the elevation is
        read-only): what :func:`terrain.kernels.check_kernel_prices` needs on every search."""
        return float(np.ptp(self.elevation))

    @functools.cached_property
    def lowest(self) -> float:
        """The lowest elevation, metres, computed once per map: what the relief-normalised PASSAGE
        v1.0 models (:mod:`terrain.cost_models`) measure a cell's height from."""
        return float(self.elevation.min())

    @property
    def cols(self) -> int:
        return self.elevation.shape[1]

    def contains(self, cell: Cell) -> bool:
        """Whether ``cell`` lies inside the map."""
        return 0 <= cell[0] < self.rows and 0 <= cell[1] < self.cols

    @property
    def nogo_mask(self) -> np.ndarray:
        """The no-go mask as a (rows, cols) bool array, all False when the map has none (read-only)."""
        if self.nogo is not None:
            return self.nogo
        mask = np.zeros(self.shape, dtype=bool)
        mask.setflags(write=False)
        return mask

    def is_nogo(self, cell: Cell) -> bool:
        """Whether ``cell`` (inside the map) is a no-go cell."""
        return self.nogo is not None and bool(self.nogo[cell[0], cell[1]])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TerrainMap):
            return NotImplemented
        return (
            self.cell_size == other.cell_size
            and np.array_equal(self.elevation, other.elevation)
            and np.array_equal(self.nogo_mask, other.nogo_mask)
        )

    __hash__ = None  # type: ignore[assignment]


def _checked_mask(nogo: Any, shape: tuple[int, ...], where: str) -> np.ndarray | None:
    """The no-go mask as a read-only bool array, ``None`` if absent or all False; MapError if unusable."""
    if nogo is None:
        return None
    mask = np.asarray(nogo)
    if mask.dtype != np.bool_:
        raise MapError(f"{where}: nogo mask must be a bool array, got dtype {mask.dtype}")
    if mask.shape != shape:
        raise MapError(f"{where}: nogo mask has shape {mask.shape}, elevation has {shape}")
    if not mask.any():
        return None
    mask = mask.copy()
    mask.setflags(write=False)
    return mask


def save_map(terrain: TerrainMap, path: str | Path) -> Path:
    """Write ``terrain`` as the contract's ``.npz`` (deflated; byte-identical for identical maps)."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {
        "elevation": terrain.elevation,
        "cell_size": np.float64(terrain.cell_size),
    }
    if terrain.name:
        arrays["name"] = np.str_(terrain.name)
    if "seed" in terrain.metadata:
        arrays["seed"] = np.int64(terrain.metadata["seed"])
    if "generator" in terrain.metadata:
        arrays["generator"] = np.str_(json.dumps(terrain.metadata["generator"], sort_keys=True))
    if terrain.nogo is not None:
        arrays["nogo"] = terrain.nogo

    def write(tmp: Path) -> None:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for key, value in arrays.items():
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, np.asarray(value), allow_pickle=False)
                info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_EPOCH)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                zf.writestr(info, buffer.getvalue())

    return atomic_write(path, write)


def npy_header(handle: BinaryIO, where: str) -> tuple[tuple[int, ...], np.dtype]:
    """The shape and dtype a ``.npy`` stream's header declares, read without its data (the stream is
    left at the data's start); :class:`MapError` naming ``where`` if it is no ``.npy`` header."""
    try:
        version = np.lib.format.read_magic(handle)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(handle)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(handle)
        else:
            raise ValueError(f".npy format version {version[0]}.{version[1]} is not supported")
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise MapError(f"{where}: not a readable .npy array ({type(exc).__name__}: {exc})") from exc
    return tuple(int(side) for side in shape), dtype


def npz_headers(path: Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Each array of an ``.npz`` file by key, as the shape and dtype its header declares: what
    :func:`load_map` checks before it inflates anything (a megabyte of deflated zeros can hold a
    12 000 x 12 000 grid); :class:`MapError` naming the file if it is not an archive of arrays."""
    headers = {}
    try:
        with zipfile.ZipFile(path) as archive:
            for member in archive.namelist():
                if not member.endswith(".npy"):
                    continue
                with archive.open(member) as handle:
                    headers[member[: -len(".npy")]] = npy_header(handle, f"{path}: {member}")
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        raise MapError(f"{path}: corrupt or not an .npz map file ({type(exc).__name__}: {exc})") from exc
    return headers


def map_file_shape(path: str | Path) -> tuple[int, int]:
    """The ``(rows, cols)`` of a map file's elevation, from its header alone, checked against the
    cell ceiling (:mod:`terrain.plumbing.limits`) and for a numeric dtype: what a map set compares
    with its manifest before it loads the file."""
    path = Path(path)
    headers = npz_headers(path)
    file_bytes = path.stat().st_size
    if "elevation" not in headers:
        raise MapError(f"{path}: not a lopa-bench map (no 'elevation' array, has {sorted(headers)})")
    for key, (shape, dtype) in headers.items():
        check_cells(shape, str(path), f"array {key!r}", file_bytes)
        if dtype.hasobject:
            raise MapError(f"{path}: array {key!r} holds Python objects ({dtype}), which are never unpickled")
    shape, dtype = headers["elevation"]
    if len(shape) != 2:
        raise MapError(f"{path}: elevation must be 2-D, got shape {shape}")
    if dtype.kind not in "iuf":
        raise MapError(f"{path}: elevation must hold real numbers, not {dtype}")
    return shape[0], shape[1]


def load_map(path: str | Path) -> TerrainMap:
    """Read the contract's ``.npz`` map file; :class:`MapError` naming the file if it is unusable.

    The arrays' headers are checked first (:func:`map_file_shape`), so no array over the cell
    ceiling, of Python objects or of a non-numeric elevation is ever inflated."""
    path = Path(path)
    if not path.is_file():
        raise MapError(f"{path}: no such map file")
    map_file_shape(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            if "elevation" not in data.files or "cell_size" not in data.files:
                raise MapError(
                    f"{path}: not a lopa-bench map (needs 'elevation' and 'cell_size', "
                    f"has {sorted(data.files)})"
                )
            elevation = data["elevation"]
            cell_size = data["cell_size"]
            nogo = data["nogo"] if "nogo" in data.files else None
            name = str(data["name"]) if "name" in data.files else path.stem
            metadata: dict[str, Any] = {}
            if "seed" in data.files:
                metadata["seed"] = int(data["seed"])
            if "generator" in data.files:
                metadata["generator"] = json.loads(str(data["generator"]))
    except MapError:
        raise
    except Exception as exc:  # zipfile, numpy and json all raise their own types
        raise MapError(f"{path}: corrupt or not an .npz map file ({type(exc).__name__}: {exc})") from exc
    if np.ndim(cell_size) != 0:
        raise MapError(f"{path}: cell_size must be a scalar, got shape {np.shape(cell_size)}")
    return TerrainMap(elevation, float(cell_size), name=name, metadata=metadata, source=str(path), nogo=nogo)
