"""``python -m terrain.mapsets``: build the shipped sets, summarise sets, draw a map, import DEMs.

Command line::

    python -m terrain.mapsets build [--out DIR] [--sets A,B]     rebuild the shipped sets
    python -m terrain.mapsets summary [--sets A,B] [SET ...]     how hard each set is
    python -m terrain.mapsets picture SET MAP OUT.png            a hillshaded picture of a map
    python -m terrain.mapsets import DEM... --out SET [--queries N] [--crop SIZE] [--cell-size M]
        [--min-distance M] [--seed S] [--name NAME ...]          a map set from DEM files

Bad input prints one ``error:`` line naming the file and the problem and exits with code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from terrain.importers import SUPPORTED_SUFFIXES
from terrain.mapsets import SHIPPED_SETS_DIR, load_map_set, shipped_sets
from terrain.mapsets.difficulty import markdown_table, summarize
from terrain.mapsets.families import build_shipped_sets, set_names, unbuildable_sets
from terrain.mapsets.imported import DEFAULT_QUERIES, import_map_set
from terrain.mapsets.pictures import draw_map
from terrain.plumbing.command import OneLineParser, exit_status, program
from terrain.plumbing.limits import add_max_cells, cell_limit_set
from terrain.plumbing.text import split_commas


@exit_status
def main(argv: Sequence[str] | None = None) -> None:
    """``build``, ``summary``, ``picture`` or ``import``; bad input: one ``error:`` line, returns 2."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command == "build":
        names = _split(args.sets)
        for root in build_shipped_sets(args.out, names):
            print(f"wrote {root}")
        for name, hint in ({} if names else unbuildable_sets()).items():
            print(f"skipped {name}: its DEM is not installed ({hint})")
    elif args.command == "picture":
        print(f"wrote {draw_map(load_map_set(args.set), args.map, args.out, args.query)}")
    elif args.command == "import":
        with cell_limit_set(args.max_cells):
            map_set = import_map_set(
                args.dems, args.out, args.queries, names=args.name, crop=args.crop,
                min_distance_m=args.min_distance, seed=args.seed, cell_size=args.cell_size,
            )  # fmt: skip
        print(
            f"wrote {map_set.root}: {len(map_set.map_names())} maps, {len(map_set.queries)} queries, "
            f"pictures in {map_set.root / 'pictures'}"
        )
    else:
        names = list(args.sets) + (_split(args.set_list) or [])
        rows = [summarize(load_map_set(name)).row() for name in (names or _family_order())]
        print(markdown_table(rows), end="")


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog=program("python -m terrain.mapsets"),
        description="Build the shipped sets, summarise sets, draw a map, import DEMs.",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    build = commands.add_parser("build", help="rebuild the shipped sets of every family, byte for byte")
    build.add_argument("--out", type=Path, default=SHIPPED_SETS_DIR, help="folder for the sets")
    build.add_argument("--sets", help="comma-separated set names (default: all)")
    summary = commands.add_parser("summary", help="how hard each map set is (a Markdown table)")
    summary.add_argument("sets", nargs="*", help="set names or folders (default: the shipped sets)")
    summary.add_argument("--sets", dest="set_list", help="comma-separated set names or folders")
    picture = commands.add_parser("picture", help="a hillshaded PNG of one map with a query's paths")
    picture.add_argument("set", help="set name or folder")
    picture.add_argument("map", help="map name")
    picture.add_argument("out", type=Path, help="PNG file to write")
    picture.add_argument("--query", help="query id (default: the map's first)")
    imports = commands.add_parser(
        "import",
        help="a map set from DEM files",
        description=f"formats: {', '.join(SUPPORTED_SUFFIXES)}; a .npy array or a TIFF without "
        "georeferencing needs --cell-size",
    )
    imports.add_argument(
        "dems", nargs="+", type=Path, help="DEM files (GeoTIFF, SRTM .hgt, netCDF .nc, ESRI .asc, .npz, .npy)"
    )
    imports.add_argument(
        "--cell-size",
        type=float,
        metavar="METRES",
        help="cell size of the inputs that carry none: .npy arrays and TIFFs without georeferencing "
        "(ModelPixelScale, ModelTiepoint); a file whose own cell size differs is an error",
    )
    imports.add_argument("--out", type=Path, required=True, help="folder of the new map set")
    imports.add_argument(
        "--queries", type=int, default=DEFAULT_QUERIES, help=f"queries per map (default {DEFAULT_QUERIES})"
    )
    imports.add_argument("--crop", type=int, help="cut each DEM into SIZE x SIZE maps")
    imports.add_argument(
        "--min-distance", type=float, help="least start-goal distance, m (default: half the shorter side)"
    )
    imports.add_argument("--seed", type=int, default=0, help="seed of the queries (default 0)")
    imports.add_argument(
        "--name", action="append", help="map name instead of the file stem (once per DEM, in order)"
    )
    add_max_cells(imports)
    return parser


def _family_order() -> list[str]:
    """The shipped sets, family by family (paper, rugged, canyon, real, large, kyrgyz), then any others;
    not those whose DEM package is not installed (named, they are one error line saying how to get it)."""
    shipped = [name for name in shipped_sets() if name not in unbuildable_sets()]
    return [n for n in set_names() if n in shipped] + [n for n in shipped if n not in set_names()]


def _split(names: str | None) -> list[str] | None:
    return split_commas(names) or None


if __name__ == "__main__":
    sys.exit(main())
