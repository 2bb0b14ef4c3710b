"""A hillshaded picture of one map with a query's optimal path and straight line (PNG).

``python -m terrain.mapsets picture SET MAP OUT.png [--query ID]`` draws it; the README's
pictures of the families (``docs/img/``) are made this way. matplotlib is imported when a
picture is drawn, not with the module.

A map over :data:`PICTURE_MAX_SIDE` cells a side is shaded from every ``k``-th cell (the least ``k``
that brings it under): the figure is about 420 pixels wide, and shading a 3000 x 3000 map whole
took 1.2 GB of the 1.5 GB an import of it may use.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from terrain.graph import optimal_path
from terrain.hillshade import hillshade
from terrain.maps import TerrainMap
from terrain.mapsets import MapSet
from terrain.moves import line_cells
from terrain.plumbing.errors import QueryError
from terrain.query import Query

PICTURE_MAX_SIDE = 2000
"""The most cells a side that a picture shades (the shipped ``large_2000`` is drawn whole)."""


def draw_map(
    map_set: MapSet, map_name: str, out: str | Path, query: str | None = None, dpi: int = 100
) -> Path:
    """Write the picture of ``map_name`` (with its query ``query``, else its first) to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    terrain = map_set.load(map_name)
    mine = [q for q in map_set.queries if q.map == map_name and (query is None or q.query == query)]
    if query is not None and not mine:
        raise QueryError(f"{map_set.root}: map {map_name!r} has no query {query!r}")
    z = terrain.elevation
    shade = hillshade(_thinned(terrain))
    km = terrain.cell_size / 1000.0
    extent = (0, terrain.cols * km, terrain.rows * km, 0)
    fig, ax = plt.subplots(figsize=(4.2, 4.2 * terrain.rows / terrain.cols + 0.4))
    ax.imshow(shade, extent=extent, interpolation="nearest" if max(terrain.shape) <= 200 else "antialiased")
    if mine:
        _draw_query(ax, terrain, mine[0], km)
    ax.set_xlabel("km")
    ax.set_title(
        f"{map_set.name} / {map_name}: {terrain.rows}x{terrain.cols} cells of {terrain.cell_size:g} m, "
        f"relief {np.ptp(z):.0f} m",
        fontsize=7,
    )
    ax.tick_params(labelsize=7)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=dpi)
    plt.close(fig)
    # a 256-colour palette keeps a hillshade of a large map's fine relief under 300 KB
    Image.open(buffer).convert("RGB").quantize(256).save(out, optimize=True)
    return out


def _thinned(terrain: TerrainMap) -> TerrainMap:
    """``terrain`` itself, or every ``k``-th cell of it (cells ``k`` times larger) when a side is over
    :data:`PICTURE_MAX_SIDE`."""
    k = min(-(-max(terrain.shape) // PICTURE_MAX_SIDE), min(terrain.shape) // 2)  # >= 2 cells a side
    if k <= 1:
        return terrain
    nogo = terrain.nogo[::k, ::k] if terrain.nogo is not None else None
    return TerrainMap(terrain.elevation[::k, ::k], terrain.cell_size * k, name=terrain.name, nogo=nogo)


def _draw_query(ax, terrain: TerrainMap, q: Query, km: float) -> None:
    centre = 0.5 * km
    line = np.asarray(line_cells(q.start, q.goal)) * km + centre
    ax.plot(line[:, 1], line[:, 0], "w--", lw=1.0, label="straight line")
    path = optimal_path(terrain, q.start, q.goal)
    if path:
        cells = np.asarray(path) * km + centre
        ax.plot(cells[:, 1], cells[:, 0], color="red", lw=1.2, label="optimal path")
    ax.plot([line[0, 1]], [line[0, 0]], "o", color="white", ms=4)
    ax.plot([line[-1, 1]], [line[-1, 0]], "*", color="yellow", ms=8)
    ax.legend(loc="lower left", fontsize=6, framealpha=0.7)
