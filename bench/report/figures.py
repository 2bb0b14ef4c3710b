"""The paper's figures from the stored results: paths in 3-D and 2-D, search areas, profiles, ratios.

Everything is drawn from ``runs.csv`` / ``paths.jsonl`` plus small sidecars, so a resumed run
redraws what an earlier run computed. A planner's extras (the cells A*/H3DM expanded, the tree
RRT grew) exist only in memory while it runs, so the harness keeps them for the case queries and
the ``--figure-queries`` (repeat 0) in ``figures_data/<map>_<query>_<planner>.npz``
(:func:`save_figure_data`).

Per case query: ``paths_<case>.png`` (a: 3-D surface, b: hillshade with contours; one colour per
planner), ``search_<case>.png`` (the paper's sub-figures e and f) and ``profile_<case>.png``
(energy and distance accumulated along each path, the paper's c and d). The same three per query
that ``--figure-queries MAP/QUERY`` chooses, on any map set, named ``<map>_<query>`` (e.g.
``paths_test_000_q0.png``). Over all queries:
``ratio_to_optimum.png``. Every figure is written twice (:func:`save_figure`): a PNG at 110 dpi,
well under 1 MB, to look at, and a vector PDF beside it for a paper, both in :data:`PAPER_STYLE`'s
font sizes. Each planner name has one colour, line style and marker (:data:`PLANNER_STYLES`; a
plug-in's picked from its name) in every figure of every run, so figures of one paper agree and paths
that overlap (LOPA's under LDQN's) stay visible; map axes are in km with an elevation colourbar.
"""

from __future__ import annotations

import hashlib
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import Normalize, to_rgb  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

from bench.harness.records import RunRow  # noqa: E402
from bench.report.tables import case_queries, display_name, table_stem  # noqa: E402
from terrain.cost import CostModel, PaperCost  # noqa: E402
from terrain.hillshade import hillshade  # noqa: E402
from terrain.maps import TerrainMap  # noqa: E402
from terrain.plumbing.files import atomic_write_bytes, save_figure  # noqa: E402
from terrain.plumbing.names import file_name  # noqa: E402

FIGURE_DATA_DIR = "figures_data"
PAPER_STYLE = {
    "font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11, "xtick.labelsize": 10,
    "ytick.labelsize": 10, "legend.fontsize": 9, "figure.titlesize": 13, "pdf.fonttype": 42,
}  # fmt: skip
"""Font sizes that stay readable when a figure is scaled to a paper's column; TrueType in PDFs."""
SEARCH_ALPHA = 0.75
"""Opacity of the expanded cells in the search figure: the path and the map show through."""
LINE_STYLES = ("-", "--", "-.", ":")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">")

plt.rcParams.update(PAPER_STYLE)


def query_stem(map_name: str, query: str) -> str:
    """The file-name stem of a chosen query's figures (``--figure-queries``): ``<map>_<query>``."""
    return file_name(map_name, query)


def figure_data_path(out: str | Path, map_name: str, query: str, planner: str) -> Path:
    """Where the sidecar of one (map, query, planner) lives."""
    return Path(out) / FIGURE_DATA_DIR / file_name(map_name, query, planner, suffix=".npz")


def save_figure_data(out: str | Path, row: RunRow, data: dict[str, np.ndarray]) -> Path | None:
    """Store a row's figure extras compressed and atomically; nothing is written for no extras."""
    if not data:
        return None
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **data)
    return atomic_write_bytes(figure_data_path(out, row.map, row.query, row.planner), buffer.getvalue())


def load_figure_data(out: str | Path, map_name: str, query: str, planner: str) -> dict[str, np.ndarray]:
    """The stored extras of one (map, query, planner); empty when there are none."""
    path = figure_data_path(out, map_name, query, planner)
    if not path.exists():
        return {}
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


@dataclass(frozen=True)
class PlannerStyle:
    """How every figure draws one planner: colour, line style, marker."""

    colour: str
    linestyle: str
    marker: str


PLANNER_STYLES: dict[str, PlannerStyle] = {
    "lopa": PlannerStyle("#1f77b4", "-", "o"),
    "lopa-wide": PlannerStyle("#17becf", "--", "s"),
    "astar": PlannerStyle("#ff7f0e", "-", "^"),
    "wastar": PlannerStyle("#ffbb78", "--", "<"),
    "dijkstra": PlannerStyle("#8c564b", ":", "v"),
    "h3dm": PlannerStyle("#2ca02c", "-.", "D"),
    "rrt": PlannerStyle("#d62728", ":", "X"),
    "rrtstar": PlannerStyle("#ff9896", "--", ">"),
    "dqn": PlannerStyle("#9467bd", "--", "P"),
    "ldqn": PlannerStyle("#e377c2", "-", "s"),
    "lopa-drl": PlannerStyle("#bcbd22", "-.", "o"),
    "ldqn-drl": PlannerStyle("#c5b0d5", ":", "D"),
    "straight": PlannerStyle("#7f7f7f", ":", "*"),
    "learned-astar": PlannerStyle("#aec7e8", "-", "h"),
}
"""One style per registered planner name, the same in every figure of every run (a figure of
``--planners astar,lopa`` and one of ``lopa,astar`` agree)."""
PLUGIN_COLOURS = (
    "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#3182bd", "#e6550d", "#31a354", "#756bb1",
    "#636363",
)  # fmt: skip
"""Colours for names :data:`PLANNER_STYLES` does not list (plug-ins), none of them listed there."""


def planner_style(name: str) -> PlannerStyle:
    """``name``'s style: :data:`PLANNER_STYLES`, or for another name (a plug-in) one picked by a
    digest of the name, so it too is the same in every figure, run and process."""
    if name in PLANNER_STYLES:
        return PLANNER_STYLES[name]
    digest = int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "big")
    return PlannerStyle(
        PLUGIN_COLOURS[digest % len(PLUGIN_COLOURS)],
        LINE_STYLES[digest // len(PLUGIN_COLOURS) % len(LINE_STYLES)],
        MARKERS[digest // (len(PLUGIN_COLOURS) * len(LINE_STYLES)) % len(MARKERS)],
    )


def planner_colours(planners: Sequence[str]) -> dict[str, str]:
    """Each planner's colour (:func:`planner_style`: by its name, not its place in the list)."""
    return {name: planner_style(name).colour for name in planners}


def planner_styles(planners: Sequence[str]) -> dict[str, dict]:
    """Each planner's line style and marker (:func:`planner_style`), for ``plot(**style)``."""
    return {
        name: {"linestyle": planner_style(name).linestyle, "marker": planner_style(name).marker}
        for name in planners
    }


def _markevery(length: int, index: int) -> tuple[int, int]:
    """About eight markers along a line of ``length`` points, staggered per planner so they do not
    sit on each other where paths overlap."""
    step = max(1, length // 8)
    return (index * step // 4 % step, step)


def km_axes(ax: plt.Axes, cell_size: float) -> None:
    """Label an axes drawn in cell coordinates in km (``cell_size`` metres per cell)."""
    in_km = FuncFormatter(lambda value, _: f"{value * cell_size / 1000:g}")
    ax.xaxis.set_major_formatter(in_km)
    ax.yaxis.set_major_formatter(in_km)
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")


def _hillshade(ax: plt.Axes, terrain: TerrainMap, colour: bool = True) -> None:
    """The map under paths: a coloured hillshade with contour lines, or (``colour=False``, under
    search areas) flat grey elevation bands, which keep a many-panel PNG far under 1 MB."""
    z = terrain.elevation
    extent = (-0.5, terrain.cols - 0.5, terrain.rows - 0.5, -0.5)
    grid = (np.arange(terrain.cols), np.arange(terrain.rows), z)
    if colour:
        ax.imshow(hillshade(terrain), extent=extent, interpolation="bilinear")
        if np.ptp(z) > 0:
            ax.contour(
                *grid, levels=np.linspace(z.min(), z.max(), 12)[1:-1], colors="k", linewidths=0.4, alpha=0.5
            )
    else:
        ax.contourf(*grid, levels=10, cmap="Greys", alpha=0.35)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel("col")
    ax.set_ylabel("row")
    ax.set_aspect("equal")


def _endpoints(ax: plt.Axes, path: np.ndarray) -> None:
    ax.plot(path[0, 1], path[0, 0], "o", color="white", markeredgecolor="k", markersize=7, zorder=5)
    ax.plot(path[-1, 1], path[-1, 0], "*", color="yellow", markeredgecolor="k", markersize=12, zorder=5)


def _line_widths(paths: dict[str, np.ndarray]) -> dict[str, float]:
    """Thinner lines for later planners, so a path another one repeats (A* and Dijkstra) stays visible."""
    return {name: max(1.2, 4.0 - 0.7 * i) for i, name in enumerate(paths)}


def draw_paths(
    terrain: TerrainMap, paths: dict[str, np.ndarray], colours: dict[str, str], title: str
) -> plt.Figure:
    """(a) the paths over the 3-D surface, (b) over the hillshade with contours, in km, with an
    elevation colourbar; one legend. Each planner has its own line style and markers."""
    styles = planner_styles(list(colours))
    fig = plt.figure(figsize=(13, 5.4))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d", computed_zorder=False)  # paths stay above the surface
    z = terrain.elevation
    rr, cc = np.mgrid[0 : terrain.rows, 0 : terrain.cols]
    ax3.plot_surface(cc, rr, z, cmap="gist_earth", rcount=60, ccount=60, linewidth=0, alpha=0.85, zorder=1)
    lift = 0.02 * (np.ptp(z) or 1.0)
    widths = _line_widths(paths)
    for name, path in paths.items():
        height = z[path[:, 0], path[:, 1]] + lift
        ax3.plot(path[:, 1], path[:, 0], height, color=colours[name], linewidth=widths[name], zorder=10)
    km_axes(ax3, terrain.cell_size)
    ax3.set_zlabel("elevation (m)")
    ax3.invert_yaxis()
    ax3.set_title("(a) 3-D view")
    ax2 = fig.add_subplot(1, 2, 2)
    _hillshade(ax2, terrain)
    for i, (name, path) in enumerate(paths.items()):
        ax2.plot(
            path[:, 1], path[:, 0], color=colours[name], linewidth=widths[name], label=display_name(name),
            markevery=_markevery(len(path), i), markersize=6, markeredgecolor="k", markeredgewidth=0.5,
            **styles[name],
        )  # fmt: skip
    if paths:
        _endpoints(ax2, next(iter(paths.values())))
        ax2.legend(loc="best", framealpha=0.8)
    km_axes(ax2, terrain.cell_size)
    z = terrain.elevation
    elevation = ScalarMappable(Normalize(float(z.min()), float(z.max())), plt.get_cmap("gist_earth"))
    fig.colorbar(elevation, ax=ax2, label="elevation (m)", shrink=0.85)
    ax2.set_title("(b) 2-D view")
    fig.suptitle(title)
    fig.tight_layout()
    fig.subplots_adjust(bottom=0.12)  # tight_layout leaves no room for the 2-D x label beside 3-D axes
    return fig


def draw_search(
    terrain: TerrainMap,
    extras: dict[str, dict[str, np.ndarray]],
    paths: dict[str, np.ndarray],
    colours: dict[str, str],
    title: str,
) -> plt.Figure | None:
    """The area each search expanded and the tree each sampler grew (paper's e, f); None if no data."""
    shown = [name for name, data in extras.items() if "expanded_cells" in data or "tree" in data]
    if not shown:
        return None
    ncols = len(shown) if len(shown) <= 3 else (2 if len(shown) == 4 else 3)  # no blank panel up to 4
    nrows = -(-len(shown) // ncols)
    # constrained layout, with room under each row, keeps every panel's "x (km)" inside the figure
    # and the titles apart, which tight_layout with a suptitle and equal-aspect panels did not
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(4.6 * ncols, 4.8 * nrows), squeeze=False, layout="constrained"
    )
    fig.get_layout_engine().set(h_pad=0.15)
    for ax in axes.flat[len(shown) :]:
        ax.set_visible(False)
    for ax, name in zip(axes.flat, shown, strict=False):
        _hillshade(ax, terrain, colour=False)
        data = extras[name]
        what = []
        if "expanded_cells" in data and len(data["expanded_cells"]):
            cells = np.asarray(data["expanded_cells"], dtype=np.int64).reshape(-1, 2)
            mask = np.zeros(terrain.shape, dtype=bool)
            mask[cells[:, 0], cells[:, 1]] = True
            area = np.zeros((*terrain.shape, 4))
            area[mask] = (*to_rgb(colours[name]), SEARCH_ALPHA)
            ax.imshow(
                area, extent=(-0.5, terrain.cols - 0.5, terrain.rows - 0.5, -0.5), interpolation="nearest",
                zorder=3,
            )  # fmt: skip
            what.append(f"{len(cells)} cells expanded")
        if "tree" in data and len(data["tree"]):
            # (row, col) -> (x, y) = (col, row)
            edges = np.asarray(data["tree"], dtype=float).reshape(-1, 2, 2)[:, :, ::-1]
            ax.add_collection(LineCollection(edges, colors=[colours[name]], linewidths=0.6, alpha=0.7))
            what.append(f"{len(edges)} tree edges")
        if name in paths:  # a thin line over the cells: a search that keeps to its path (H3DM) shows
            ax.plot(paths[name][:, 1], paths[name][:, 0], color="k", linewidth=0.8, zorder=4)
            _endpoints(ax, paths[name])
        km_axes(ax, terrain.cell_size)
        ax.set_title(f"{display_name(name)}: {', '.join(what)}", fontsize=10)
    fig.suptitle(title)
    return fig


def accumulated(terrain: TerrainMap, path: np.ndarray, model: CostModel) -> tuple[np.ndarray, np.ndarray]:
    """Energy (kJ) and distance (m) accumulated along a path, one value per cell (0 at the start)."""
    steps = np.diff(path, axis=0)
    d_xy = terrain.cell_size * np.hypot(steps[:, 0], steps[:, 1])
    z = terrain.elevation[path[:, 0], path[:, 1]]
    energy, distance, _, _ = model.move_terms(d_xy, np.diff(z), terrain=terrain, z_to=z[1:])
    return np.concatenate([[0.0], np.cumsum(energy)]), np.concatenate([[0.0], np.cumsum(distance)])


def draw_profiles(
    terrain: TerrainMap, paths: dict[str, np.ndarray], colours: dict[str, str], model: CostModel, title: str
) -> plt.Figure:
    """(c) energy and (d) distance accumulated along each path, against the step number."""
    styles = planner_styles(list(colours))
    fig, (ax_e, ax_d) = plt.subplots(1, 2, figsize=(11, 4.4))
    for i, (name, path) in enumerate(paths.items()):
        energy, distance = accumulated(terrain, path, model)
        style = {"color": colours[name], "label": display_name(name), "markevery": _markevery(len(path), i)}
        ax_e.plot(energy, **style, **styles[name])
        ax_d.plot(distance, **style, **styles[name])
    ax_e.set(xlabel="step", ylabel="energy (kJ)", title="(c) energy along the path")
    ax_d.set(xlabel="step", ylabel="distance (m)", title="(d) distance along the path")
    for ax in (ax_e, ax_d):
        ax.grid(alpha=0.3)
        if paths:
            ax.legend()
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def draw_ratios(runs: pd.DataFrame, planners: list[str], colours: dict[str, str]) -> plt.Figure:
    """Ratio to the optimum per planner over all queries (repeat 0, successes): box plus points."""
    ok = runs[runs["success"] & (runs["repeat"] == 0) & runs["ratio"].notna()]
    shown = [p for p in planners if (ok["planner"] == p).any()]
    fig, ax = plt.subplots(figsize=(max(4.0, 1.3 * len(shown) + 2), 4.2))
    data = [ok.loc[ok["planner"] == p, "ratio"].to_numpy() for p in shown]
    if shown:
        ax.boxplot(data, showfliers=False)
        ax.set_xticks(range(1, len(shown) + 1), [display_name(p) for p in shown])
        jitter = np.random.default_rng(0)
        for i, (name, values) in enumerate(zip(shown, data, strict=True), start=1):
            x = i + jitter.uniform(-0.15, 0.15, size=len(values))
            ax.scatter(x, values, s=10, color=colours[name], alpha=0.7, zorder=3)
    ax.axhline(1.0, color="k", linewidth=0.8, linestyle="--")
    ax.set_ylabel("Cost / optimum")
    ax.set_title(f"Ratio to the optimum over {ok[['map', 'query']].drop_duplicates().shape[0]} queries")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def _query_figures(
    out: Path,
    map_name: str,
    query: str,
    stem: str,
    rows: dict[tuple[str, str, str, int], RunRow],
    planners: list[str],
    load_terrain: Callable[[str], TerrainMap],
    colours: dict[str, str],
    model: CostModel,
) -> list[Path]:
    """``paths_<stem>``, ``search_<stem>`` (where a planner left extras) and ``profile_<stem>`` of one
    query, from the paths its repeat-0 rows recorded."""
    terrain = load_terrain(map_name)
    paths = {}
    for name in planners:
        row = rows.get((map_name, query, name, 0))
        if row is not None and row.success and row.path:
            paths[name] = np.asarray(row.path, dtype=np.int64).reshape(-1, 2)
    extras = {name: load_figure_data(out, map_name, query, name) for name in planners}
    title = f"{query} on map {map_name}"
    written = save_figure(draw_paths(terrain, paths, colours, title), out / "figures" / f"paths_{stem}.png")
    search = draw_search(terrain, extras, paths, colours, title)
    if search is not None:
        written += save_figure(search, out / "figures" / f"search_{stem}.png")
    profile = draw_profiles(terrain, paths, colours, model, title)
    written += save_figure(profile, out / "figures" / f"profile_{stem}.png")
    return written


def write_figures(
    out: str | Path,
    runs: pd.DataFrame,
    rows: dict[tuple[str, str, str, int], RunRow],
    planners: list[str],
    load_terrain: Callable[[str], TerrainMap],
    model: CostModel | None = None,
    figure_queries: Sequence[tuple[str, str]] = (),
) -> list[Path]:
    """Draw every figure into ``out/figures``; ``load_terrain(map_name)`` gives a query's map.

    Paths, search and profile figures are drawn for the case queries (named ``<case>``) and for
    each ``(map, query)`` of ``figure_queries`` that is not one of them (named ``<map>_<query>``).
    """
    out = Path(out)
    model = model or PaperCost()
    colours = planner_colours(planners)
    written = []
    pairs = case_queries(runs)
    stems = {pair: table_stem(*pair, pairs) for pair in pairs}
    for map_name, query in figure_queries:
        stems.setdefault((map_name, query), query_stem(map_name, query))
    for (map_name, query), stem in stems.items():
        written += _query_figures(out, map_name, query, stem, rows, planners, load_terrain, colours, model)
    if not runs.empty:
        written += save_figure(draw_ratios(runs, planners, colours), out / "figures" / "ratio_to_optimum.png")
    return written
