"""``vibro map``: a 2-D sweep file as a two-panel figure (``vibro.plots.maps``), and in Rerun."""

from __future__ import annotations

import argparse
from pathlib import Path

from vibro.cli.args import add_force_arg, path_arg, renamed
from vibro.errors import VibroError

VIEWER_FORMATS = (".png", ".jpg", ".jpeg")  # figure files the Rerun viewer decodes


def add_parsers(sub) -> None:
    """Register ``map`` on the ``vibro`` subparsers."""
    mp = sub.add_parser("map", help="draw a 2-D sweep (omega x a parameter): LLE and period/chaos label")
    mp.add_argument("sweep", type=path_arg, metavar="SWEEP.npz", help="a file written by vibro sweep --param")
    figure = mp.add_argument(
        "--figure", type=path_arg, default=Path("map.png"), help="figure (default: map.png)"
    )
    renamed(mp, "--out", figure)
    mp.add_argument(
        "--rrd",
        type=path_arg,
        help="also write the map and its grids for the Rerun viewer (the figure too if PNG or JPEG)",
    )
    add_force_arg(mp)


def run_map(args: argparse.Namespace) -> int:
    from vibro.plots.maps import map_grid, plot_map, require_2d
    from vibro.sweeps.result import load_sweep

    if not args.sweep.is_file():
        raise VibroError(f"map: no sweep file {str(args.sweep)!r}")
    result = load_sweep(args.sweep)
    require_2d(result, str(args.sweep))
    try:
        plot_map(args.figure, result)
    except OSError as exc:
        raise VibroError(f"figure: cannot write {str(args.figure)!r}: {exc.strerror}") from None
    print(args.figure)
    if args.rrd is not None:
        from vibro.viz.rerun import write_map

        figure = args.figure if args.figure.suffix.lower() in VIEWER_FORMATS else None
        write_map(args.rrd, map_grid(result), figure=figure)
        print(args.rrd)
    return 0
