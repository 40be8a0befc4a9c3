"""``vibro sweep`` and ``vibro figures``: their options, the TOML merge, the runs.

Precedence: a command-line option overrides the ``--config`` file, which
overrides the defaults below.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np

from vibro._plan import Output, assignments, check_output, check_outputs, initial_state
from vibro.cli.args import (
    add_contact_args,
    add_force_arg,
    add_initial_state_arg,
    add_quiet_arg,
    add_yes_arg,
    contact_settings,
    integer,
    number,
    path_arg,
    renamed,
)
from vibro.cli.config_file import load_config, range_text
from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.options import (
    CATEGORICAL,
    INTEGRATORS,
    OBSTACLES,
    SWEEP_PREFIX,
    SWEEPABLE,
    ModelOptions,
)
from vibro.engines.registry import ENGINES
from vibro.errors import VibroError
from vibro.sweeps.classify import category, classify, write_windows_csv
from vibro.sweeps.config import SWEEP_PERIODS, SweepConfig, axis_values, parse_range
from vibro.sweeps.labels import step_dependent, step_labels
from vibro.sweeps.run import run_sweep
from vibro.systems.oscillator import OBSTACLE_FORCES, speed_to_omega
from vibro.systems.registry import SYSTEM_FILES, load_system

# sweep defaults; coarse_dt "auto" = impact-refined stepping for MuJoCo vibro-impact sweeps
_SWEEP = {f.name: f.default for f in dataclasses.fields(SweepConfig)}
_RUN = {f.name: f.default for f in dataclasses.fields(RunConfig)}
DEFAULTS: dict[str, Any] = {
    "system": _RUN["system"],
    "engine": _RUN["engine"],
    "obstacle": "contact",
    "obstacle_force": _RUN["obstacle_force"],
    "transient": None,  # the system's
    "periods": SWEEP_PERIODS,
    "dt": "auto",
    "coarse_dt": "auto",
    "integrator": "Euler",
    "solref": None,  # the stop variant's own
    "solimp": None,
    "stop_solref": None,  # stop name -> solref, over solref
    "stop_solimp": None,
    **{
        key: _SWEEP[key]
        for key in ("lyapunov", "early_stop", "tol", "min_points", "min_time", "extend", "confirm")
    },
    "follow": None,
    "chunk": _SWEEP["chunk"],
    "threads": _SWEEP["nthread"],
    "initial_state": None,  # at rest
    "out": "sweep.npz",
}


def add_parsers(sub) -> None:
    """Register ``sweep`` and ``figures`` on the ``vibro`` subparsers."""
    sw = sub.add_parser("sweep", help="bifurcation diagram and LLE over omega (and one more parameter)")
    sw.add_argument(
        "--config", type=path_arg, help="a TOML file with the same keys (see vibro.cli.config_file)"
    )
    sw.add_argument(
        "--system",
        metavar="NAME|FILE",
        help=f"a shipped system ({', '.join(SYSTEM_FILES)}) or a system .toml file "
        f"(default: {DEFAULTS['system']})",
    )
    sw.add_argument("--engine", choices=ENGINES, help="default: mujoco")
    sw.add_argument("--obstacle", choices=OBSTACLES, help="MuJoCo obstacle model (default: contact)")
    sw.add_argument(
        "--obstacle-force", choices=OBSTACLE_FORCES, help="reference force form (default: offset)"
    )
    sw.add_argument("--omega", help="start:stop:step (stop included), a list a,b,c, or a number; rad/s")
    sw.add_argument("--speed", help="quarter car: speeds start:stop:step, m/s (omega = 2 pi v / L)")
    sw.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE|NAME=START:STOP:STEP",
        help="override a parameter; a range makes it the second sweep axis (one at most): a parameter "
        f"or a MuJoCo setting {', '.join(SWEEP_PREFIX + n for n in SWEEPABLE)}, or "
        f"{SWEEP_PREFIX}integrator=A,B,... (names: {', '.join(INTEGRATORS)})",
    )
    sw.add_argument(
        "--transient",
        type=number,
        help="seconds discarded at most (default: the system's, "
        "60 decay times of its slowest free mode: 150 s for vibro-impact)",
    )
    sw.add_argument("--periods", type=integer, help="section points kept at most (default: 100)")
    add_stepping_args(sw)
    sw.add_argument("--integrator", choices=list(INTEGRATORS), help="MuJoCo integrator (default: Euler)")
    add_contact_args(sw)
    sw.add_argument("--lyapunov", action=argparse.BooleanOptionalAction, help="compute the LLE per point")
    sw.add_argument(
        "--early-stop",
        action=argparse.BooleanOptionalAction,
        help="stop runs whose section points have become periodic (default: on)",
    )
    sw.add_argument(
        "--tol",
        type=number,
        help=f"early-stop tolerance, a fraction of the state scale (default: {DEFAULTS['tol']:g})",
    )
    sw.add_argument("--min-points", type=integer, help="points kept before an early stop (default: 8)")
    sw.add_argument(
        "--min-time",
        type=number,
        help="seconds kept before an early stop (default: the system's, 12 decay times; 30 for vibro-impact)",
    )
    sw.add_argument(
        "--extend",
        type=integer,
        help="undecided runs (no period, not chaotic) go on to this many times --periods "
        f"(default: {DEFAULTS['extend']}; 1: no extension)",
    )
    sw.add_argument(
        "--confirm",
        action=argparse.BooleanOptionalAction,
        help="re-run the points whose label is uncertain at dt/2 (MuJoCo), labelling those whose label "
        "changes step-dependent (default: on; the reference engine has no step)",
    )
    sw.add_argument("--chunk", type=integer, help="frequencies per batch (default: 64)")
    sw.add_argument(
        "--threads",
        type=integer,
        help="cores: worker processes, a chunk each (one chunk: batch threads); 0 for all (default: 0)",
    )
    where = sw.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="run the chunks on this dask scheduler (tcp://HOST:8786)"
    )
    where.add_argument(
        "--workers", type=integer, metavar="N", help="run the chunks on a dask LocalCluster of N processes"
    )
    sw.add_argument(
        "--follow",
        choices=("up", "down", "both"),
        help="hysteresis: each omega starts from the previous one's final state; both: up and down "
        "batched, into OUT_up.npz, OUT_down.npz, OUT_hysteresis.png and the multistable windows",
    )
    add_initial_state_arg(sw, "the state at t = 0 (default: at rest)")
    sw.add_argument(
        "--out", type=path_arg, help="results file, written after every chunk (default: sweep.npz)"
    )
    sw.add_argument("--resume", action="store_true", help="continue an interrupted sweep in --out")
    sw.add_argument("--classify", type=path_arg, help="also write the periodic/chaotic windows (CSV)")
    sw.add_argument(
        "--figure",
        type=path_arg,
        help="also draw a 1-D sweep: bifurcation diagram and LLE (.png, .pdf, .svg)",
    )
    sw.add_argument("--rrd", type=path_arg, help="also log the bifurcation diagram for the Rerun viewer")
    add_quiet_arg(sw)
    add_force_arg(sw)
    add_yes_arg(sw, "a sweep")

    fig = sub.add_parser("figures", help="reproduce the seed's figures 2-7, 9-10 as PNG files")
    out = fig.add_argument(
        "--out-dir", type=path_arg, default=Path("figures"), metavar="DIR", help="folder (default: figures/)"
    )
    renamed(fig, "--out", out)
    fig.add_argument("--quick", action="store_true", help="coarse grids and short runs (a smoke test)")
    fig.add_argument("--rrd", type=path_arg, help="also log the bifurcation diagrams for the Rerun viewer")
    add_quiet_arg(fig)
    fig.add_argument(
        "--force",
        action="store_true",
        help="write into a folder that holds files (its finished sweeps of the same configuration are "
        "reused, an interrupted one resumed)",
    )
    fig.add_argument(
        "--maps", action="store_true", help="also the omega x B example map (exact engine, 66 x 11 points)"
    )


def add_stepping_args(parser: argparse.ArgumentParser) -> None:
    """--dt and --coarse-dt, whose defaults are the system's
    (``vibro.engines.mujoco.mjcf.system_stepping``)."""
    parser.add_argument(
        "--dt", type=number, help="MuJoCo timestep, s (default: the system's; 2.5e-5 for vibro-impact)"
    )
    parser.add_argument(
        "--coarse-dt",
        help="MuJoCo free-flight timestep for impact-refined stepping, s, or 'none' "
        "(default: the system's; 3e-3 for vibro-impact, none for the quarter car)",
    )


def stepping(dt: Any, coarse: Any) -> tuple[float | None, float | str | None]:
    """(dt, coarse dt) for ``RunConfig`` from option values: None or "auto" is the system's
    (``vibro.dynamics.simulate.default_stepping``), "none" no coarse step."""
    dt = None if dt in (None, "auto") else _float(str(dt), "dt")
    if coarse in (None, "auto"):
        coarse = "auto"
    elif isinstance(coarse, str):
        coarse = None if coarse.lower() == "none" else _float(coarse, "coarse-dt")
    return dt, coarse


def sweep_config(args: argparse.Namespace) -> tuple[SweepConfig, dict[str, Any]]:
    """Merge defaults, the TOML file and the options into a SweepConfig (and the merged keys)."""
    merged = dict(DEFAULTS)
    params: dict[str, Any] = {}
    if args.config is not None:
        data = load_config(args.config)
        params.update(data.pop("params", {}))
        merged.update(data)
    given = {**vars(args), **contact_settings(args)}
    for key in DEFAULTS:
        value = given.get(key)
        if value is not None:
            merged[key] = value
    for key in ("omega", "speed"):
        if getattr(args, key) is not None:
            merged[key] = getattr(args, key)
            merged.pop("speed" if key == "omega" else "omega", None)
    params.update(assignments(args.param, "param", lambda name: name, value=str))  # checked below

    system = str(merged["system"])
    if args.config is not None and system not in SYSTEM_FILES and not Path(system).is_absolute():
        beside = args.config.parent / system  # a system file named in a sweep file: beside it
        system = str(beside) if beside.exists() else system
    description = load_system(system)
    names = description.parameters.names
    fixed, axis = {}, None
    for name, value in params.items():
        setting = name.startswith(SWEEP_PREFIX)
        if not setting and name not in names:
            raise VibroError(
                f"param {name}: unknown parameter for {system}; accepted: {', '.join(names)}, "
                f"or {', '.join(SWEEP_PREFIX + n for n in [*SWEEPABLE, *CATEGORICAL])} as a sweep axis"
            )
        text = range_text(value)
        if setting and not (":" in text or "," in text):
            raise VibroError(
                f"param {name}: a MuJoCo setting is a sweep axis (START:STOP:STEP, or names A,B); "
                "give one value with --solref, --solimp, --dt or --integrator"
            )
        if ":" in text or "," in text:
            if axis is not None:
                raise VibroError(f"param {name}: only one parameter can be swept (already {axis[0]})")
            axis = (name, *axis_values(name, text))
        else:
            fixed[name] = _float(text, f"param {name}")
    base = description.parameters.replace(**fixed)
    probe = RunConfig(system=system, engine="reference", description=description, params=base)

    if "omega" in merged:
        omega = parse_range(range_text(merged["omega"]), name="omega")
    elif "speed" in merged:
        wavelength = probe.make_system().wavelength
        if wavelength is None:
            raise VibroError(
                f"speed: {system} has no base wavelength to turn a speed into omega; use --omega"
            )
        speed = parse_range(range_text(merged["speed"]), name="speed")
        if not (speed > 0).all():
            raise VibroError("speed: every value must be > 0 m/s")
        omega = speed_to_omega(speed, wavelength)
    else:
        raise VibroError(
            "omega: give --omega start:stop:step (or --speed for a system with a base wavelength)"
        )

    if merged["follow"] not in (None, "up", "down", "both"):
        raise VibroError(f"follow: {merged['follow']!r}; accepted: up, down, both")
    dt, coarse = stepping(merged["dt"], merged["coarse_dt"])
    given = merged["initial_state"]  # NAME=VALUE,... or all values; a TOML list: all values
    state = initial_state(None if given is None else range_text(given), probe.make_system())
    run = RunConfig(
        system=system,
        description=description,
        engine=merged["engine"],
        omega=1.0,  # unused: the sweep's frequencies are SweepConfig.omega
        params=base,
        model=ModelOptions(
            obstacle=merged["obstacle"],
            timestep=dt,
            integrator=merged["integrator"],
            solref=merged["solref"],
            solimp=merged["solimp"],
            stop_solref=merged["stop_solref"] or (),
            stop_solimp=merged["stop_solimp"] or (),
        ),
        coarse_dt=coarse,
        obstacle_force=merged["obstacle_force"],
        transient=None if merged["transient"] is None else float(merged["transient"]),
        periods=merged["periods"],
        initial_state=(0.0,) * probe.dim if state is None else state,
    )
    config = SweepConfig(
        run=run,
        omega=tuple(float(w) for w in omega),
        param=axis[0] if axis else None,
        values=axis[1] if axis else (),
        categories=axis[2] if axis else (),
        lyapunov=bool(merged["lyapunov"]),
        early_stop=bool(merged["early_stop"]),
        tol=float(merged["tol"]),
        min_points=merged["min_points"],
        min_time=None if merged["min_time"] is None else float(merged["min_time"]),
        extend=merged["extend"],
        confirm=bool(merged["confirm"]),
        follow=merged["follow"] if merged["follow"] in ("up", "down") else None,
        chunk=merged["chunk"],
        nthread=merged["threads"],
    )
    return config, merged


def run_sweep_command(args: argparse.Namespace) -> int:
    config, merged = sweep_config(args)
    out = Path(merged["out"])
    check_output(out, "out", "npz")  # the config file may name it
    if config.param and args.figure is not None:
        raise VibroError("figure: a 2-D sweep's figure is `vibro map`")
    if config.param and args.classify is not None:
        raise VibroError("classify: the windows table is for 1-D sweeps")
    if merged["follow"] is not None and (args.scheduler is not None or args.workers is not None):
        raise VibroError("follow: a hysteresis sweep runs here (each omega needs the one before)")
    plan = {"resume": args.resume, "force": args.force, "progress": not args.quiet, "yes": args.yes}
    if merged["follow"] == "both":
        paths = {d: out.with_name(f"{out.stem}_{d}.npz") for d in ("up", "down")}
        figure = out.with_name(f"{out.stem}_hysteresis.png")
        outputs = [Output("out", p, "npz", resumable=True) for p in paths.values()]
        check_outputs([*outputs, Output("out", figure, "figure")], force=args.force, resume=args.resume)
        return _run_both_directions(config, paths, figure, plan)
    if config.follow is not None:
        from vibro.sweeps.hysteresis import follow_sweeps

        result = follow_sweeps(config, {config.follow: out}, **plan)[config.follow]
    elif args.scheduler is None and args.workers is None:
        result = run_sweep(config, out=out, **plan)
    else:
        check_outputs([Output("out", out, "npz", resumable=True)], force=args.force, resume=args.resume)
        from vibro.jobs.cluster import connect

        with connect(scheduler=args.scheduler, workers=args.workers) as client:
            result = run_sweep(config, out=out, client=client, **plan)
    if args.rrd is not None:
        from vibro.studies.figures import log_sweeps

        log_sweeps(args.rrd, {config.run.engine: result})
    if args.figure is not None:
        from vibro.plots.paper import plot_sweep

        plot_sweep(args.figure, result)
    if args.classify is not None:
        write_windows_csv(args.classify, result.omega, classify(result), config.run.engine)
    if not args.quiet:
        _print_sweep_summary(result, out)
    return 0 if (result.status == "ok").all() else 1


def _run_both_directions(config: SweepConfig, paths: dict[str, Path], figure: Path, plan: dict) -> int:
    """``--follow both``: the up and down sweeps (into ``paths``, direction -> file), their overlay
    (``figure``) and the multistable windows; plan: resume, force, progress and yes."""
    from vibro.plots.hysteresis import plot_hysteresis
    from vibro.sweeps.hysteresis import follow_sweeps, multistable_windows

    results = follow_sweeps(config, paths, **plan)
    found = multistable_windows(results["up"], results["down"])
    plot_hysteresis(figure, results["up"], results["down"])
    if plan["progress"]:
        print(f"{paths['up']}, {paths['down']}, {figure}", file=sys.stderr)
        windows = ", ".join(f"{a:g}-{b:g} ({k})" for a, b, k in found) or "none"
        print(f"  multistable (up and down end on different attractors): {windows}", file=sys.stderr)
    return 0 if all((r.status == "ok").all() for r in results.values()) else 1


def run_figures(args: argparse.Namespace) -> int:
    from vibro.studies.figures import reproduce

    files = reproduce(args.out_dir, quick=args.quick, progress=not args.quiet, rrd=args.rrd, maps=args.maps)
    if not args.quiet:
        for f in files:
            print(f)
    return 0


def _print_sweep_summary(result, out: Path) -> None:
    cfg = result.config
    status, counts = np.unique(result.status, return_counts=True)
    print(
        f"{cfg.run.system} {cfg.run.engine}: {result.status.size} points, {result.wall_time:.1f} s -> {out}",
        file=sys.stderr,
    )
    print("  status: " + ", ".join(f"{s} {c}" for s, c in zip(status, counts, strict=True)), file=sys.stderr)
    if not cfg.param:
        cats, n = np.unique(category(classify(result)), return_counts=True)
        print("  classes: " + ", ".join(f"{c} {k}" for c, k in zip(cats, n, strict=True)), file=sys.stderr)
    if cfg.confirm:
        at_dt, at_half = step_labels(result)
        changed = np.flatnonzero(step_dependent(result).reshape(-1))
        print(
            f"  confirmation at dt/2: {int(result.confirmed.sum())} uncertain re-run, "
            f"{changed.size} step-dependent" + (":" if changed.size else ""),
            file=sys.stderr,
        )
        for i in changed[:10]:
            where = _point(cfg, i)
            print(f"    {where}: {at_dt.flat[i]} at dt, {at_half.flat[i]} at dt/2", file=sys.stderr)
    for i in np.flatnonzero(result.status.reshape(-1) != "ok")[:10]:
        print(f"  {_point(cfg, i)}: {result.message.reshape(-1)[i]}", file=sys.stderr)


def _point(cfg: SweepConfig, i: int) -> str:
    """'omega=W' (a 1-D sweep) or 'PARAM=V omega=W' of the flat grid index i."""
    n = len(cfg.omega)
    omega = f"omega={cfg.omega[i % n]:g}"
    if not cfg.param:
        return omega
    value = cfg.values[i // n]
    return f"{cfg.param}={cfg.categories[int(value)] if cfg.categories else f'{value:g}'} {omega}"


def _float(text: str, name: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise VibroError(f"{name}: expected a number, got {text!r}") from None
