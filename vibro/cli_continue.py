"""``vibro continue``: periodic orbits followed in omega from a sweep point or a given state
(``vibro.continuation``), with their bifurcation points and figures."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from vibro.cli_args import add_system_args, integer, number, state, system_params
from vibro.errors import VibroError


def add_parsers(sub) -> None:
    """Register ``continue`` on the ``vibro`` subparsers."""
    co = sub.add_parser("continue", help="follow periodic orbits in omega: Floquet multipliers, bifurcations")
    co.add_argument("--omega-range", required=True, metavar="LO:HI", help="omega bounds, rad/s")
    start = co.add_mutually_exclusive_group(required=True)
    start.add_argument(
        "--from-sweep", type=Path, metavar="SWEEP.npz", help="start at the sweep's first period-k point"
    )
    start.add_argument("--omega", type=number, help="start at this omega, rad/s")
    co.add_argument(
        "--state",
        type=state,
        metavar="Q1,V1,...,QN,VN",
        help="with --omega: the section point to start from (default: the state reached from rest "
        "after the system's default transient)",
    )
    co.add_argument("--period", type=integer, default=1, help="period k of the orbit (default: 1)")
    co.add_argument(
        "--max-period",
        type=integer,
        default=4,
        help="follow period-doubled branches up to this period (default: 4)",
    )
    co.add_argument("--max-step", type=number, default=0.05, help="longest arclength step (default: 0.05)")
    add_system_args(co)
    co.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory (created)")


def _bounds(text: str) -> tuple[float, float]:
    lo, sep, hi = text.partition(":")
    try:
        bounds = float(lo), float(hi)
    except ValueError:
        raise VibroError(f"omega-range: expected LO:HI in rad/s, got {text!r}") from None
    if not sep or not all(map(math.isfinite, bounds)) or not 0 < bounds[0] < bounds[1]:
        raise VibroError(f"omega-range: expected finite 0 < LO < HI, got {text!r}")
    return bounds


def _start_from_sweep(path: Path, bounds: tuple[float, float], k: int):
    """(sweep, description, params, obstacle_force, omega, state) of the sweep's first period-k
    point in bounds."""
    from vibro.sweep import load_sweep

    if not path.is_file():
        raise VibroError(f"from-sweep: no sweep file {str(path)!r}")
    sweep = load_sweep(path)
    if sweep.config.param is not None:
        raise VibroError(f"from-sweep: {str(path)!r} is not a 1-D sweep over omega")
    omega = sweep.omega
    ok = sweep.ok & (sweep.period == k) & (omega >= bounds[0]) & (omega <= bounds[1])
    if not ok.any():
        raise VibroError(f"from-sweep: no period-{k} point of {str(path)!r} in the omega range")
    i = int(np.flatnonzero(ok)[0])
    run = sweep.config.run
    state = sweep.poincare[i, sweep.count[i] - 1]
    return sweep, run.description, run.params, run.obstacle_force, float(omega[i]), state


def run_continue(args: argparse.Namespace) -> int:
    from vibro.continuation import Family, continue_orbits, save_continuation
    from vibro.plots.orbits import plot_branches, plot_multipliers
    from vibro.systems.scales import default_transient

    bounds = _bounds(args.omega_range)
    if args.period < 1:
        raise VibroError(f"period: must be >= 1, got {args.period}")
    if args.max_period < args.period:
        raise VibroError(f"max-period: must be >= --period ({args.period}), got {args.max_period}")
    if not (math.isfinite(args.max_step) and args.max_step > 0):
        raise VibroError(f"max-step: must be > 0, got {args.max_step}")
    sweep = None
    if args.from_sweep is not None:
        if args.state is not None or args.param:
            raise VibroError("from-sweep: the sweep sets the state and the parameters; drop --state, --param")
        if args.system is not None:
            raise VibroError("from-sweep: the sweep names its system; drop --system")
        sweep, description, params, force, omega, state = _start_from_sweep(
            args.from_sweep, bounds, args.period
        )
    else:
        omega, force = args.omega, "offset"
        if not (math.isfinite(omega) and bounds[0] <= omega <= bounds[1]):
            raise VibroError(f"omega: must be inside --omega-range, got {omega:g}")
        _, description, params = system_params(args)
        dim = 2 * len(description.masses)
        if args.state is not None and len(args.state) != dim:
            raise VibroError(f"state: expected {dim} numbers Q1,V1,...,QN,VN, got {len(args.state)} values")
        state = args.state
    family = Family(description=description, params=params, obstacle_force=force)
    if state is None:
        from vibro.poincare import first_section

        engine = family.engine(omega)
        q = first_section(engine.omega, default_transient(engine.system))
        state = engine.advance(np.zeros((1, engine.system.dim)), np.zeros(1, dtype=np.int64), q).last[0]
    result = continue_orbits(
        family,
        np.asarray(state, dtype=float),
        omega,
        period=args.period,
        bounds=bounds,
        max_period=args.max_period,
        max_step=args.max_step,
        log=print,
    )
    args.out.mkdir(exist_ok=True)
    paths = save_continuation(result, args.out)
    paths.append(plot_branches(args.out / "orbits_branches.png", result, sweep=sweep))
    paths.append(plot_multipliers(args.out / "orbits_multipliers.png", result))
    for i, b in result.bifurcations:
        mu = abs(b.multipliers[0])
        print(
            f"{b.kind:16s} omega={b.value:.7f} rad/s (bracket {b.bracket_text})  period-{b.period}  "
            f"branch {i}  |mu1|={mu:.4f}"
        )
    count = len(result.bifurcations)
    print(f"{len(result.branches)} branches, {count} bifurcation points, {result.wall_time:.1f} s")
    for path in paths:
        print(path)
    return 0
