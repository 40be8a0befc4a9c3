"""``vibro compare``: MuJoCo's obstacle variants, solver settings and integrators against the reference.

    vibro compare --omega LIST [--variants A,B,...] [--stop NAME] [--out-dir DIR] [--rrd FILE]
        [--transient S] [--periods N] [--lyapunov-time S] [--dt DT] [--system S] [--param name=value ...]

Prints the table of ``vibro.studies.contact.format_table``; with --out-dir writes DIR/compare.csv,
DIR/single_impact.csv and the figures DIR/compare_omega<W>.png, DIR/single_impact.png;
with --rrd, all runs in one Rerun recording (prefix <variant>, or <variant>_w<omega> for
several omegas).
"""

from __future__ import annotations

import argparse

from vibro.cli.args import (
    add_force_arg,
    add_quiet_arg,
    add_system_args,
    add_yes_arg,
    integer,
    names,
    number,
    path_arg,
    renamed,
    system_params,
)
from vibro.errors import VibroError
from vibro.studies import contact as compare
from vibro.sweeps.config import parse_range


def _names(text: str) -> tuple[str, ...]:
    return names(text, "variants")


def add_parsers(sub) -> None:
    """Register ``compare`` on the ``vibro`` subparsers (number, integer: the CLI's argument types)."""
    cmp = sub.add_parser("compare", help="MuJoCo's obstacle variants and integrators against the reference")
    cmp.add_argument("--omega", required=True, help="rad/s: a number, a list a,b,c or start:stop:step")
    cmp.add_argument(
        "--variants",
        type=_names,
        metavar="A,B",
        help=f"variants to run (default: all): {', '.join(compare.variants())}; or MuJoCo's default "
        "contact with std-TIMECONST-DAMPRATIO (solref), imp-DMIN-DMAX-WIDTH[-MID-POWER] (solimp), or "
        "both joined by + (std-0.005-1+imp-0.9-0.95-1e-3)",
    )
    cmp.add_argument(
        "--stop",
        metavar="NAME",
        help="the stop whose contacts are measured, as the system file names it (default: its first)",
    )
    out = cmp.add_mutually_exclusive_group()
    renamed(
        out,
        "--out",
        out.add_argument(
            "--out-dir", type=path_arg, metavar="DIR", help="write compare.csv and the figures into DIR"
        ),
    )
    cmp.add_argument(
        "--rrd", type=path_arg, metavar="FILE", help="write all runs to one Rerun recording (.rrd)"
    )
    cmp.add_argument(
        "--transient",
        type=number,
        help="seconds discarded (default: the oscillator's, 150 s)",
    )
    cmp.add_argument("--periods", type=integer, default=5, help="forcing periods measured (default: 5)")
    cmp.add_argument(
        "--lyapunov-time", type=number, default=100.0, help="LLE averaging time, s; 0: no LLE (default: 100)"
    )
    cmp.add_argument(
        "--dt", type=number, default=compare.DEFAULT_DT, help="MuJoCo timestep, s (default: 1e-4)"
    )
    add_system_args(cmp)
    add_quiet_arg(cmp)
    add_force_arg(cmp)
    add_yes_arg(cmp, "a comparison")


def folder_files(args: argparse.Namespace) -> list[str]:
    """The files ``--out-dir`` gets (``vibro.plots.compare.comparison_files``)."""
    from vibro.plots.compare import comparison_files

    system = compare.SYSTEM if args.system is None else args.system
    return comparison_files(_omegas(args.omega), system)


def _omegas(text: str) -> list[float]:
    omegas = [float(w) for w in parse_range(text, name="omega")]
    if min(omegas) <= 0:
        raise VibroError(f"omega: every value must be > 0 rad/s, got {text!r}")
    return omegas


def run_compare(args: argparse.Namespace) -> int:
    """The ``compare`` command; 1 if a run diverged, VibroError (exit 2) on bad input."""
    omegas = _omegas(args.omega)
    if not args.dt > 0:
        raise VibroError(f"dt: must be a finite number > 0 s, got {args.dt}")
    available = compare.variants(dt=args.dt)
    chosen = compare.select(args.variants or [n for n in available if n != compare.REFERENCE], available)
    system, description, params = system_params(args, compare.SYSTEM)
    rows, runs = compare.compare(
        omegas,
        chosen,
        system=system,
        params=params,
        transient=args.transient,
        periods=args.periods,
        lyapunov_time=args.lyapunov_time,
        stop=args.stop,
        yes=args.yes,
    )
    if not args.quiet:
        print(compare.format_table(rows, plotted=description.plotted))
    if args.out_dir is not None:
        from vibro.plots.compare import write_comparison

        files = write_comparison(rows, runs, args.out_dir, chosen, params)
        if not args.quiet:
            print(f"wrote {len(files)} files into {args.out_dir}")
    if args.rrd is not None:
        from vibro.viz.rerun import write_runs

        one = len(runs) == 1  # entity prefix: the variant, with its omega when there are several
        write_runs(
            {name if one else f"{name}_w{w:g}": r for w, by in runs.items() for name, r in by.items()},
            args.rrd,
        )
        if not args.quiet:
            print(f"wrote {args.rrd}")
    return 1 if any(row.status != "ok" for row in rows) else 0
