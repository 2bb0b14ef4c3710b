"""A map set made from a user's DEM files: ``python -m terrain.mapsets import`` and ``bench.run --maps FILE``.

Every file is read by :func:`terrain.importers.import_map` (GeoTIFF, SRTM ``.hgt``, ESRI ``.asc``,
``.npz``), optionally cut into square crops, and given random queries by the rule the shipped
``real-test`` set follows (:mod:`terrain.realdem`): ``q0..q{n-1}`` per map, start and goal not
no-go cells, the goal reachable, at least ``min_distance_m`` apart (default half the map's shorter
side), drawn from ``numpy.random.default_rng([seed, k])`` for the ``k``-th map. The set is written
with :func:`terrain.mapsets.write_map_set` (manifest with sha256, queries) and a picture of each
map with its first query goes to ``pictures/NAME.png``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from terrain.importers import import_map
from terrain.maps import TerrainMap
from terrain.mapsets import SHIPPED_SETS_DIR, MapSet, write_map_set
from terrain.mapsets.pictures import draw_map
from terrain.moves import Cell
from terrain.plumbing.errors import MapError
from terrain.plumbing.files import LOCK_FILE, atomic_write_text, folder_lock, sha256_file
from terrain.plumbing.names import check_name, file_name
from terrain.query import Query
from terrain.sampling import sample_query

DEFAULT_QUERIES = 5
"""Queries per map when none is given (as on every shipped set)."""

PICTURES_DIR = "pictures"

IMPORT_RECORD = "import.json"
"""What an import writes last into its folder: its DEM files (name and sha256) and options, so that a
later import into the same folder knows whether it may replace it (:func:`import_map_set`)."""


def import_map_set(
    dems: Sequence[str | Path],
    out: str | Path,
    queries: int = DEFAULT_QUERIES,
    *,
    names: Sequence[str] | None = None,
    crop: int | None = None,
    min_distance_m: float | None = None,
    seed: int = 0,
    pictures: bool = True,
    cell_size: float | None = None,
) -> MapSet:
    """Write the map set of ``dems`` into ``out`` and open it.

    ``names`` replaces the file stems as map names (one per file); ``crop`` cuts every map into
    ``crop x crop`` maps named ``NAME_r{i}c{j}`` (the remainder at the right and bottom edges is
    dropped, and so is a crop with no cell outside the no-go mask). ``cell_size`` (metres) is the
    cell size of the files that carry none (``.npy``, a TIFF without georeferencing); a file
    whose own cell size differs from it is an error (:func:`terrain.importers.import_map`).

    ``out`` must be missing, empty, or an earlier import of the same inputs (its
    :data:`IMPORT_RECORD` says so), and never a shipped set's folder: an import never replaces
    what it did not make. It holds ``out``'s lock while it writes, so two imports never mix.
    """
    if not dems:
        raise MapError(f"{out}: no DEM files to import")
    if names is not None and len(names) != len(dems):
        raise MapError(f"{out}: {len(names)} names for {len(dems)} DEM files; give one name per file")
    if queries < 1:
        raise MapError(f"{out}: --queries must be at least 1, got {queries}")
    options = {
        "queries": queries,
        "names": names,
        "crop": crop,
        "min_distance_m": min_distance_m,
        "seed": seed,
        "cell_size": cell_size,
    }
    record = {"sources": [_source(Path(dem)) for dem in dems], "options": options}
    out = Path(out)
    _check_out(out, record)
    maps, query_list = import_contents(dems, queries, names, crop, min_distance_m, seed, cell_size)
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out, "another import"):
        _check_out(out, record)  # again, now that no other import can write there
        root = write_map_set(out, maps, query_list)
        map_set = MapSet(root)
        if pictures:
            for terrain in maps:
                draw_map(map_set, terrain.name, root / PICTURES_DIR / file_name(terrain.name, suffix=".png"))
        atomic_write_text(out / IMPORT_RECORD, json.dumps(record, indent=1, sort_keys=True) + "\n")
    return map_set


def _source(path: Path) -> dict[str, str]:
    """A DEM file as an import's record holds it: its name and sha256 (not its folder)."""
    if not path.is_file():
        raise MapError(f"{path}: no such DEM file")
    return {"file": path.name, "sha256": sha256_file(path)}


def _check_out(out: Path, record: dict[str, Any]) -> None:
    """Refuse an ``out`` that an import may not write: a shipped set's folder, a file, or a folder
    with files that is not an earlier import of the same inputs."""
    shipped = SHIPPED_SETS_DIR.resolve()
    if out.resolve() == shipped or out.resolve().is_relative_to(shipped):
        raise MapError(f"{out}: is a shipped set's folder ({SHIPPED_SETS_DIR}); import into another --out")
    if out.exists() and not out.is_dir():
        raise MapError(f"{out}: is a file, not a folder; import into another --out")
    if not out.is_dir() or not [p for p in out.iterdir() if p.name != LOCK_FILE]:
        return
    try:
        earlier = json.loads((out / IMPORT_RECORD).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        earlier = None
    if earlier != json.loads(json.dumps(record)):
        why = "of other inputs" if earlier is not None else f"not an import (no readable {IMPORT_RECORD})"
        raise MapError(
            f"{out}: is not empty and {why}; an import replaces only an earlier import of the same "
            "files and options: use another --out, or empty it"
        )


def import_contents(
    dems: Sequence[str | Path],
    queries: int,
    names: Sequence[str] | None,
    crop: int | None,
    min_distance_m: float | None,
    seed: int,
    cell_size: float | None,
) -> tuple[list[TerrainMap], list[Query]]:
    """The maps and queries of an import (:func:`import_map_set`), made before anything is written;
    a shipped set made from a DEM file (``kyrgyz-test``) is made by it too."""
    maps: list[TerrainMap] = []
    for i, dem in enumerate(dems):
        terrain = read_dem(Path(dem), names[i] if names is not None else None, cell_size)
        maps += _crops(terrain, crop, Path(dem)) if crop is not None else [terrain]
    query_list: list[Query] = []
    for k, terrain in enumerate(maps):
        rng = np.random.default_rng([seed, k])
        minimum = 0.5 * min(terrain.shape) * terrain.cell_size if min_distance_m is None else min_distance_m
        taken: set[tuple[Cell, Cell]] = set()
        query_list += [sample_query(terrain, f"q{q}", rng, minimum, taken=taken) for q in range(queries)]
    return maps, query_list


def read_dem(path: Path, name: str | None, cell_size: float | None) -> TerrainMap:
    """One DEM file as a map named ``name`` (default: the file stem).

    What the reader found (format, cell sizes, NODATA count) goes into the map file's ``generator``
    record with the source file's name (not its folder, so the map's bytes do not depend on where
    the file lies) and sha256.
    """
    if not path.is_file():
        raise MapError(f"{path}: no such DEM file")
    name = check_name(name or path.stem, "map", f"{path} (give another with --name)", MapError)
    terrain = import_map(path, cell_size)
    provenance = {key: value for key, value in terrain.metadata.items() if key != "source"}
    provenance |= {"source": path.name, "source_sha256": sha256_file(path)}
    return replace(terrain, name=name, metadata={"generator": provenance})


def _crops(terrain: TerrainMap, side: int, path: Path) -> list[TerrainMap]:
    """``terrain`` cut into ``side x side`` maps, leaving out those with every cell no-go."""
    if side < 2 or side > min(terrain.shape):
        raise MapError(
            f"{path}: --crop {side} must be from 2 to the map's shorter side ({terrain.rows}x{terrain.cols})"
        )
    out = []
    for i in range(terrain.rows // side):
        for j in range(terrain.cols // side):
            window = (slice(i * side, (i + 1) * side), slice(j * side, (j + 1) * side))
            nogo = terrain.nogo_mask[window]
            if nogo.all():
                continue
            crop = [i * side, j * side, side, side]
            metadata = {"generator": {**terrain.metadata["generator"], "crop": crop}}
            out.append(
                TerrainMap(
                    terrain.elevation[window],
                    terrain.cell_size,
                    name=f"{terrain.name}_r{i}c{j}",
                    metadata=metadata,
                    source=terrain.source,
                    nogo=nogo.copy(),
                )
            )
    if not out:
        raise MapError(f"{path}: every {side} x {side} crop is entirely NODATA")
    return out
