"""``vibro basins``: a basin map at one omega, or basin fractions across omega
(``vibro.attractors.basins``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vibro._plan import assignments, state_components
from vibro.attractors.basins import CHUNK, STEPPING, BasinConfig, BasinResult, run_basins
from vibro.cli.args import (
    add_contact_args,
    add_force_arg,
    add_initial_state_arg,
    add_quiet_arg,
    add_system_args,
    add_yes_arg,
    integer,
    model_options,
    number,
    path_arg,
    renamed,
    system_params,
)
from vibro.cli.map import VIEWER_FORMATS
from vibro.dynamics.poincare import PERIOD_RTOL
from vibro.dynamics.settle import EXTEND
from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.options import INTEGRATORS, OBSTACLES
from vibro.engines.registry import ENGINE_KINDS, ENGINES
from vibro.errors import VibroError
from vibro.sweeps.config import SweepConfig, parse_bounds, parse_range
from vibro.systems.oscillator import ImpactOscillator, component

# s, the most discarded before the kept part: at omega = 3.4 and 6 every run of the exact engine
# from the default box settles by 130 s (docs/basins.md)
# runs stop early once their last 4k points repeat to 1e-6 m (the reference's label tolerance),
# not the sweeps' 1e-9 m, and they are within the label tolerance of their limit (settle): which
# orbit a run is on needs no more (``vibro.attractors.identify``)
EARLY_STOP_RTOL = PERIOD_RTOL
PERIODS = 30  # section points kept at most
DEFAULT_BOX = "x2=-0.05:0.03,v2=-0.5:0.5"  # m, m/s: the paper's oscillator, from below the wall


def add_parsers(sub) -> None:
    """Register ``basins`` on the ``vibro`` subparsers."""
    bs = sub.add_parser("basins", help="basins of attraction: a map at one omega, or fractions across omega")
    bs.add_argument("--omega", required=True, help="rad/s: one number (a map), or start:stop:step / a,b,c")
    what = bs.add_mutually_exclusive_group(required=True)
    what.add_argument(
        "--grid",
        metavar="NAME=START:STOP:STEP,NAME=START:STOP:STEP",
        help="a basin map over two state components, by the system's state labels (x2, x2' or v2; m, m/s)",
    )
    what.add_argument("--samples", type=integer, help="fractions: random initial states per omega")
    bs.add_argument(
        "--box",
        metavar="NAME=LO:HI,...",
        help=f"fractions: the box the states are drawn from (default for vibro-impact: {DEFAULT_BOX})",
    )
    bs.add_argument("--seed", type=integer, default=0, help="fractions: the sampling seed (default: 0)")
    renamed(bs, "--state", add_initial_state_arg(bs, "the other state components at t = 0 (default: 0)"))
    bs.add_argument("--engine", default="mujoco", choices=ENGINES, help="default: mujoco")
    bs.add_argument(
        "--obstacle", default="contact", choices=OBSTACLES, help="MuJoCo obstacle (default: contact)"
    )
    bs.add_argument(
        "--dt",
        type=number,
        help=f"MuJoCo timestep, s (default: {STEPPING[0]:g} for vibro-impact, else the system's)",
    )
    bs.add_argument(
        "--coarse-dt",
        type=number,
        help=f"MuJoCo free-flight timestep, s (default: {STEPPING[1]:g} for vibro-impact, else the system's)",
    )
    bs.add_argument(
        "--transient",
        type=number,
        help="seconds discarded at most (default: the system's, "
        "60 decay times of its slowest free mode: 150 s for vibro-impact)",
    )
    bs.add_argument(
        "--periods", type=integer, default=PERIODS, help=f"points kept at most (default: {PERIODS})"
    )
    bs.add_argument(
        "--extend",
        type=integer,
        default=EXTEND,
        help=f"undecided runs go on to this many times --periods (default: {EXTEND})",
    )
    add_system_args(bs)
    add_contact_args(bs)
    bs.add_argument(
        "--integrator", default="Euler", choices=list(INTEGRATORS), help="MuJoCo integrator (default: Euler)"
    )
    bs.add_argument("--chunk", type=integer, default=CHUNK, help=f"runs per batch (default: {CHUNK})")
    bs.add_argument("--threads", type=integer, default=0, help="cores, worker processes (default: 0, all)")
    bs.add_argument("--out", type=path_arg, default=Path("basins.npz"), help="results (default: basins.npz)")
    bs.add_argument(
        "--figure", type=path_arg, default=Path("basins.png"), help="figure (default: basins.png)"
    )
    bs.add_argument("--rrd", type=path_arg, help="also write a map for the Rerun viewer (.rrd)")
    bs.add_argument("--resume", action="store_true", help="continue an interrupted run in --out")
    add_quiet_arg(bs)
    add_force_arg(bs)
    add_yes_arg(bs, "basins")


def _components(text: str, field: str, system: ImpactOscillator) -> dict[str, str]:
    """NAME=TEXT,NAME=TEXT as state component -> text, NAME a state component of the system
    (``vibro.systems.oscillator.component``; ``vibro._plan.assignments``)."""

    def named(name: str) -> str:
        component(system, name, field)
        return name

    found = assignments(filter(None, (t.strip() for t in text.split(","))), field, named, value=str)
    if not found:
        raise VibroError(f"{field}: empty; expected NAME=...,NAME=..., NAME a state component")
    return found


def basin_config(args: argparse.Namespace) -> BasinConfig:
    """The BasinConfig of the options."""
    omega = parse_range(args.omega, name="omega")
    system_name, description, params = system_params(args)
    system = RunConfig(
        system=system_name, engine="reference", description=description, params=params
    ).make_system()
    state = [0.0] * system.dim
    fixed = {} if args.initial_state is None else state_components(args.initial_state, system)
    for i, value in fixed.items():
        state[i] = value
    axes: tuple = ()
    box: tuple = ()
    if args.grid is not None:
        for name, text in _components(args.grid, "grid", system).items():
            if ":" not in text:
                raise VibroError(f"grid {name}: expected START:STOP:STEP, got {text!r}")
            axes += ((name, tuple(parse_range(text, name=f"grid {name}").tolist())),)
        swept = {component(system, name) for name, _ in axes}
    else:
        if args.box is None and system_name != "vibro-impact":
            raise VibroError(
                f"box: give --box NAME=LO:HI,... for {system.name} (the default is vibro-impact's)"
            )
        for name, text in _components(DEFAULT_BOX if args.box is None else args.box, "box", system).items():
            box += ((name, *parse_bounds(text, name=f"box {name}")),)
        swept = {component(system, name) for name, _, _ in box}
    if both := sorted(swept & fixed.keys()):
        raise VibroError(
            f"initial-state: {system.state_labels[both[0]]} is on the grid or in the box; "
            "give the other components by name"
        )
    mujoco = ENGINE_KINDS[args.engine].mujoco_model
    # the basins' stepping was measured on the paper's oscillator; any other system steps at its own
    dt, coarse = STEPPING if system_name == "vibro-impact" else (None, "auto")
    dt = dt if args.dt is None else args.dt
    coarse = coarse if args.coarse_dt is None else args.coarse_dt
    run = RunConfig(
        system=system_name,
        description=description,
        engine=args.engine,
        params=params,
        model=model_options(args, dt),
        coarse_dt=coarse if mujoco else None,
        transient=args.transient,
        periods=args.periods,
        initial_state=tuple(state),
    )
    sweep = SweepConfig(
        run=run,
        omega=tuple(omega.tolist()),
        lyapunov=True,  # the chaotic sets are told apart by their LLE
        tol=EARLY_STOP_RTOL,
        extend=args.extend,
        settle=True,
        confirm=False,  # a basin map has no confirmation pass (``vibro.attractors.basins``)
        chunk=args.chunk,
        nthread=args.threads,
    )
    return BasinConfig(sweep=sweep, axes=axes, box=box, samples=args.samples or 0, seed=args.seed)


def run_basins_command(args: argparse.Namespace) -> int:
    config = basin_config(args)
    result = run_basins(config, out=args.out, resume=args.resume, progress=not args.quiet, yes=args.yes)
    from vibro.plots.basins import plot_basin_map, plot_fractions

    try:
        (plot_basin_map if config.axes else plot_fractions)(args.figure, result)
    except OSError as exc:
        raise VibroError(f"figure: cannot write {str(args.figure)!r}: {exc.strerror}") from None
    if args.rrd is not None:
        if not config.axes:
            raise VibroError("rrd: only a basin map (--grid) is logged to Rerun")
        _write_rrd(args.rrd, result, args.figure)
    if not args.quiet:
        _summary(result, args.out, args.figure)
    return 0 if (result.status == "ok").all() else 1


def _write_rrd(path: Path, result: BasinResult, figure: Path) -> None:
    from vibro.plots.basins import basin_classes, run_title
    from vibro.viz.rerun import write_basins

    ids, classes = basin_classes(result)
    (_, xs), (_, ys) = result.config.axes
    legend = "\n".join(
        [f"**Basins at omega = {result.config.omega[0]:g} rad/s**  ", run_title(result), ""]
        + [f"- class {i}: {name}" for i, (name, _) in enumerate(classes)]
    )
    figure_path = figure if figure.suffix.lower() in VIEWER_FORMATS else None
    write_basins(path, ids.reshape(len(ys), len(xs)), classes, legend=legend, figure=figure_path)


def _summary(result: BasinResult, out: Path, figure: Path) -> None:
    cfg = result.config
    rate = result.steps() / max(result.wall_time, 1e-9) / 1e6
    speed = "" if ENGINE_KINDS[cfg.sweep.run.engine].exact else f" ({rate:.2f} M sim-steps/s at dt)"
    print(
        f"basins {cfg.sweep.run.engine}: {result.status.size} runs at {len(cfg.omega)} omega(s), "
        f"{result.wall_time:.1f} s{speed} -> {out}, {figure}",
        file=sys.stderr,
    )
    for w, found in zip(cfg.omega, result.identifications(), strict=True):
        print(f"  omega {w:g}: {found.summary()}", file=sys.stderr)
