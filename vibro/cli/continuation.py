"""``vibro continue``: periodic orbits followed in omega, or in any parameter of the system at a
fixed omega, from a sweep point or a given state (``vibro.orbits.continuation``), with their
bifurcation points and figures."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from vibro._plan import check_continuation, initial_state
from vibro.cli.args import (
    add_force_arg,
    add_initial_state_arg,
    add_quiet_arg,
    add_system_args,
    integer,
    number,
    path_arg,
    renamed,
    system_params,
)
from vibro.engines.registry import ENGINE_KINDS, ENGINES
from vibro.errors import VibroError
from vibro.orbits.continuation.io import FILES as RESULT_FILES
from vibro.sweeps.config import parse_bounds

FIGURES = ("orbits_branches.png", "orbits_multipliers.png")
FILES = (*RESULT_FILES, *FIGURES)  # what --out-dir gets


def add_parsers(sub) -> None:
    """Register ``continue`` on the ``vibro`` subparsers."""
    co = sub.add_parser(
        "continue", help="follow periodic orbits in omega or a parameter: Floquet multipliers, bifurcations"
    )
    along = co.add_mutually_exclusive_group(required=True)
    omega = along.add_argument(
        "--omega-bounds", metavar="LO:HI", help="continue in omega within these bounds, rad/s"
    )
    param = along.add_argument(
        "--param-bounds",
        metavar="NAME=LO:HI",
        help="continue in the system's parameter NAME within these bounds (SI), at the fixed --omega; "
        "it starts from the parameter's value",
    )
    renamed(along, "--omega-range", omega)
    renamed(along, "--param-range", param)
    start = co.add_mutually_exclusive_group(required=True)
    start.add_argument(
        "--from-sweep", type=path_arg, metavar="SWEEP.npz", help="start at the sweep's first period-k point"
    )
    start.add_argument(
        "--omega", type=number, help="start at this omega (with --param-bounds: the fixed omega), rad/s"
    )
    state = add_initial_state_arg(
        co,
        "with --omega: the section point to start from (default: the state reached from rest "
        "after the system's default transient)",
    )
    renamed(co, "--state", state)
    co.add_argument("--period", type=integer, default=1, help="period k of the orbit (default: 1)")
    co.add_argument(
        "--max-period",
        type=integer,
        default=4,
        help="follow period-doubled branches up to this period (default: 4)",
    )
    co.add_argument("--max-step", type=number, default=0.05, help="longest arclength step (default: 0.05)")
    co.add_argument(
        "--engine",
        default="reference",
        choices=ENGINES,
        help="the map continued: the exact engine's only (default: reference; mujoco is refused, "
        "see docs/orbits.md: locate MuJoCo's bifurcations with vibro.orbits.locate)",
    )
    add_system_args(co)
    out = co.add_mutually_exclusive_group(required=True)
    renamed(
        out, "--out", out.add_argument("--out-dir", type=path_arg, metavar="DIR", help="folder (created)")
    )
    add_quiet_arg(co)
    add_force_arg(co)


def _start_from_sweep(path: Path, bounds: tuple[float, float], k: int):
    """(sweep, description, params, obstacle_force, omega, state) of the sweep's first period-k
    point in bounds."""
    from vibro.sweeps.result import load_sweep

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
    from vibro.orbits.continuation.io import save_continuation
    from vibro.orbits.continuation.problem import Family
    from vibro.orbits.continuation.switching import continue_orbits
    from vibro.plots.orbits import plot_branches, plot_multipliers
    from vibro.systems.scales import default_transient

    if not ENGINE_KINDS[args.engine].exact:
        raise VibroError(
            f"engine: no continuation on {ENGINE_KINDS[args.engine].title}'s map: it is piecewise affine (a "
            "kink wherever a contact gains or loses a step) and Newton converges only to ~5e-5 of the state "
            "scale; find its period doublings and folds with vibro.orbits.locate (docs/orbits.md)"
        )
    name = "omega"
    if args.param_bounds is not None:
        name, sep, text = args.param_bounds.partition("=")
        if not sep or not name.strip():
            raise VibroError(f"param-bounds: expected NAME=LO:HI, got {args.param_bounds!r}")
        name = name.strip()
        if args.from_sweep is not None:
            raise VibroError("param-bounds: a continuation in a parameter starts from --omega, not a sweep")
        bounds = parse_bounds(text, name="param-bounds")
    else:
        bounds = parse_bounds(args.omega_bounds, name="omega-bounds", positive=True)
    check_continuation(period=args.period, max_period=args.max_period, max_step=args.max_step, bounds=bounds)
    sweep = None
    if args.from_sweep is not None:
        if args.initial_state is not None or args.param:
            raise VibroError(
                "from-sweep: the sweep sets the state and the parameters; drop --initial-state, --param"
            )
        if args.system is not None:
            raise VibroError("from-sweep: the sweep names its system; drop --system")
        sweep, description, params, force, omega, state = _start_from_sweep(
            args.from_sweep, bounds, args.period
        )
    else:
        omega, force = args.omega, "offset"
        _, description, params = system_params(args)
        if name != "omega" and name not in params.names:
            raise VibroError(f"param-bounds: unknown parameter {name!r}; accepted: {', '.join(params.names)}")
        if not (math.isfinite(omega) and omega > 0):
            raise VibroError(f"omega: must be a finite number > 0 rad/s, got {omega:g}")
        start = omega if name == "omega" else params[name]
        if not bounds[0] <= start <= bounds[1]:
            where = "--omega-bounds" if name == "omega" else f"--param-bounds (its value {start:g})"
            raise VibroError(f"{'omega' if name == 'omega' else 'param-bounds'}: must start inside {where}")
    family = Family(param=name, description=description, params=params, omega=omega, obstacle_force=force)
    value = omega if name == "omega" else params[name]
    if sweep is None:
        engine = family.engine(value)
        state = initial_state(args.initial_state, engine.system)
        if state is None:
            from vibro.dynamics.poincare import first_section

            q = first_section(engine.omega, default_transient(engine.system))
            state = engine.advance(np.zeros((1, engine.system.dim)), np.zeros(1, dtype=np.int64), q).last[0]
    result = continue_orbits(
        family,
        np.asarray(state, dtype=float),
        value,
        period=args.period,
        bounds=bounds,
        max_period=args.max_period,
        max_step=args.max_step,
        log=None if args.quiet else print,
    )
    args.out_dir.mkdir(exist_ok=True)
    paths = save_continuation(result, args.out_dir)
    paths.append(plot_branches(args.out_dir / FIGURES[0], result, sweep=sweep))
    paths.append(plot_multipliers(args.out_dir / FIGURES[1], result))
    if args.quiet:
        return 0
    for i, b in result.bifurcations:
        mu = abs(b.multipliers[0])
        print(
            f"{b.kind:16s} {name}={b.value:.7f} (bracket {b.bracket_text})  period-{b.period}  "
            f"branch {i}  |mu1|={mu:.4f}"
        )
    count = len(result.bifurcations)
    print(f"{len(result.branches)} branches, {count} bifurcation points, {result.wall_time:.1f} s")
    for path in paths:
        print(path)
    return 0
