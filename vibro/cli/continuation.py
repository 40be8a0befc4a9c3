"""``vibro continue``: periodic orbits followed in omega, or in any parameter of the system at a
fixed omega, from a sweep point or a given state (``vibro.orbits.continuation``), with their
bifurcation points and figures."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from vibro.cli.args import add_system_args, integer, number, state, system_params
from vibro.engines.registry import ENGINE_KINDS, ENGINES
from vibro.errors import VibroError


def add_parsers(sub) -> None:
    """Register ``continue`` on the ``vibro`` subparsers."""
    co = sub.add_parser(
        "continue", help="follow periodic orbits in omega or a parameter: Floquet multipliers, bifurcations"
    )
    along = co.add_mutually_exclusive_group(required=True)
    along.add_argument("--omega-range", metavar="LO:HI", help="continue in omega within these bounds, rad/s")
    along.add_argument(
        "--param-range",
        metavar="NAME=LO:HI",
        help="continue in the system's parameter NAME within these bounds (SI), at the fixed --omega; "
        "it starts from the parameter's value",
    )
    start = co.add_mutually_exclusive_group(required=True)
    start.add_argument(
        "--from-sweep", type=Path, metavar="SWEEP.npz", help="start at the sweep's first period-k point"
    )
    start.add_argument(
        "--omega", type=number, help="start at this omega (with --param-range: the fixed omega), rad/s"
    )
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
    co.add_argument(
        "--engine",
        default="reference",
        choices=ENGINES,
        help="the map continued: the exact engine's only (default: reference; mujoco is refused, "
        "see docs/orbits.md: locate MuJoCo's bifurcations with vibro.orbits.locate)",
    )
    add_system_args(co)
    co.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory (created)")


def _bounds(text: str, field: str = "omega-range", positive: bool = True) -> tuple[float, float]:
    lo, sep, hi = text.partition(":")
    try:
        bounds = float(lo), float(hi)
    except ValueError:
        raise VibroError(f"{field}: expected LO:HI, got {text!r}") from None
    low = 0 if positive else -math.inf
    if not sep or not all(map(math.isfinite, bounds)) or not low < bounds[0] < bounds[1]:
        raise VibroError(f"{field}: expected finite {'0 < ' if positive else ''}LO < HI, got {text!r}")
    return bounds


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
    if args.param_range is not None:
        name, sep, text = args.param_range.partition("=")
        if not sep or not name.strip():
            raise VibroError(f"param-range: expected NAME=LO:HI, got {args.param_range!r}")
        name = name.strip()
        if args.from_sweep is not None:
            raise VibroError("param-range: a continuation in a parameter starts from --omega, not a sweep")
        bounds = _bounds(text, "param-range", positive=False)
    else:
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
        _, description, params = system_params(args)
        if name != "omega" and name not in params.names:
            raise VibroError(f"param-range: unknown parameter {name!r}; accepted: {', '.join(params.names)}")
        if not (math.isfinite(omega) and omega > 0):
            raise VibroError(f"omega: must be a finite number > 0 rad/s, got {omega:g}")
        start = omega if name == "omega" else params[name]
        if not bounds[0] <= start <= bounds[1]:
            where = "--omega-range" if name == "omega" else f"--param-range (its value {start:g})"
            raise VibroError(f"{'omega' if name == 'omega' else 'param-range'}: must start inside {where}")
        dim = 2 * len(description.masses)
        if args.state is not None and len(args.state) != dim:
            raise VibroError(f"state: expected {dim} numbers Q1,V1,...,QN,VN, got {len(args.state)} values")
        state = args.state
    family = Family(param=name, description=description, params=params, omega=omega, obstacle_force=force)
    value = omega if name == "omega" else params[name]
    if state is None:
        from vibro.dynamics.poincare import first_section

        engine = family.engine(value)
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
        log=print,
    )
    args.out.mkdir(exist_ok=True)
    paths = save_continuation(result, args.out)
    paths.append(plot_branches(args.out / "orbits_branches.png", result, sweep=sweep))
    paths.append(plot_multipliers(args.out / "orbits_multipliers.png", result))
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
