"""The ``vibro`` command line: ``vibro simulate ...``.

Every bad input ends in one line on stderr, ``vibro: error: <field>: <what is
accepted>``, and exit code 2; never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path

from vibro._plan import Output, check_outputs, initial_state
from vibro._version import __version__
from vibro.cli import basins as cli_basins
from vibro.cli import compare as cli_compare
from vibro.cli import continuation as cli_continue
from vibro.cli import map as cli_map
from vibro.cli import sweep as cli_sweep
from vibro.cli.args import (
    add_contact_args,
    add_force_arg,
    add_initial_state_arg,
    add_quiet_arg,
    add_system_args,
    integer,
    model_options,
    names,
    number,
    path_arg,
    renamed,
    system_params,
)
from vibro.dynamics.simulate import DEFAULT_LYAPUNOV_TIME, LYAPUNOV_METHODS, RunConfig, save_run, simulate
from vibro.engines.mujoco.mjcf import model_files, system_stepping
from vibro.engines.mujoco.options import INTEGRATORS, OBSTACLES, ModelOptions
from vibro.engines.registry import ENGINE_KINDS, ENGINES
from vibro.errors import VibroError, VibroWarning
from vibro.systems.oscillator import OBSTACLE_FORCES, speed_to_omega

NUMBER = r"-?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?"
NEGATIVE_NUMBERS = re.compile(rf"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(,{NUMBER})*$")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # a value that starts with "-" and is numbers (--solref -1000,-10: the direct form) is a
        # value, not an option
        self._negative_number_matcher = NEGATIVE_NUMBERS

    def error(self, message: str):  # type: ignore[override]
        raise VibroError(message)


def _add_obstacle_args(parser: argparse.ArgumentParser) -> None:
    """--obstacle (MuJoCo) and --obstacle-force (reference), shared by simulate and replay."""
    parser.add_argument(
        "--obstacle", default="contact", choices=OBSTACLES, help="MuJoCo obstacle model (default: contact)"
    )
    parser.add_argument(
        "--obstacle-force",
        default="offset",
        choices=OBSTACLE_FORCES,
        help="reference stop force: stiffness (d - gap) or stiffness d (default: offset)",
    )


def _add_state_args(parser: argparse.ArgumentParser) -> None:
    """--system, --param and --initial-state, shared by simulate and replay."""
    add_system_args(parser)
    add_initial_state_arg(parser, "the state at t = 0 of every engine run (default: at rest)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="vibro",
        description=__doc__.splitlines()[0].replace("``", ""),
        epilog="exit codes: 0 done; 1 done, but some run diverged or failed (reported); 2 bad input "
        "(one line naming the field, before any work); 130 interrupted (what finished is saved)",
    )
    parser.add_argument("--version", action="version", version=f"vibro {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sim = sub.add_parser("simulate", help="one run at one excitation frequency")
    sim.add_argument("--engine", default="mujoco", choices=ENGINES, help="default: mujoco")
    _add_obstacle_args(sim)
    drive = sim.add_mutually_exclusive_group(required=True)
    drive.add_argument("--omega", type=number, help="excitation frequency, rad/s")
    drive.add_argument(
        "--speed", type=number, help="a system with a base wavelength L: speed v, m/s (omega = 2 pi v / L)"
    )
    sim.add_argument(
        "--transient",
        type=number,
        help="seconds discarded before the kept part (default: the system's, "
        "60 decay times of its slowest free mode: 150 s for vibro-impact)",
    )
    sim.add_argument(
        "--periods",
        type=integer,
        default=20,
        help="forcing periods kept, one section point each (default: 20)",
    )
    cli_sweep.add_stepping_args(sim)
    add_contact_args(sim)
    sim.add_argument(
        "--integrator", default="Euler", choices=list(INTEGRATORS), help="MuJoCo integrator (default: Euler)"
    )
    sim.add_argument(
        "--sample-dt",
        type=number,
        default=1e-3,
        help="spacing of saved trajectory samples, s (default: 1e-3)",
    )
    sim.add_argument("--lyapunov", action="store_true", help="compute the largest Lyapunov exponent")
    sim.add_argument(
        "--lyapunov-time",
        type=number,
        default=DEFAULT_LYAPUNOV_TIME,
        help=f"LLE averaging time, s (default: {DEFAULT_LYAPUNOV_TIME:g})",
    )
    sim.add_argument(
        "--lyapunov-method",
        default="",
        choices=["", *LYAPUNOV_METHODS],
        help="default: the engine's, "
        + ", ".join(f"{k.lyapunov_method} for {k.name}" for k in ENGINE_KINDS.values()),
    )
    _add_state_args(sim)
    sim.add_argument(
        "--model",
        type=path_arg,
        help="an MJCF file (as `vibro model` writes) to step instead of the generated one",
    )
    sim.add_argument("--out", type=path_arg, help="save trajectory, section points and config (.npz)")
    sim.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    sim.add_argument("--rrd", type=path_arg, help="also write the run for the Rerun viewer (.rrd)")
    add_quiet_arg(sim)
    add_force_arg(sim)
    _add_replay_parser(sub)
    mod = sub.add_parser("model", help="write a system's MuJoCo model (MJCF) and a viewing scene.xml")
    add_system_args(mod)
    mod.add_argument(
        "--obstacle", default="contact", choices=OBSTACLES, help="stop variant (default: contact)"
    )
    out = mod.add_mutually_exclusive_group(required=True)
    renamed(
        out, "--out", out.add_argument("--out-dir", type=path_arg, metavar="DIR", help="folder (created)")
    )
    add_force_arg(mod)
    cli_sweep.add_parsers(sub)
    cli_compare.add_parsers(sub)
    cli_map.add_parsers(sub)
    cli_continue.add_parsers(sub)
    cli_basins.add_parsers(sub)
    return parser


def run_simulate(args: argparse.Namespace) -> int:
    system, description, params = system_params(args)
    probe = RunConfig(system=system, engine="reference", description=description, params=params)
    omega = args.omega
    oscillator = probe.make_system()
    state = initial_state(args.initial_state, oscillator)
    if args.speed is not None:
        wavelength = oscillator.wavelength
        if wavelength is None:
            raise VibroError(f"speed: {system} has no base wavelength; give --omega")
        omega = speed_to_omega(args.speed, wavelength)
    dt, coarse_dt = cli_sweep.stepping(args.dt, args.coarse_dt)
    config = RunConfig(
        system=system,
        description=description,
        engine=args.engine,
        omega=omega,
        params=params,
        model=model_options(args, dt),
        coarse_dt=coarse_dt,
        obstacle_force=args.obstacle_force,
        transient=args.transient,
        periods=args.periods,
        sample_dt=args.sample_dt,
        lyapunov_time=args.lyapunov_time if args.lyapunov else 0.0,
        lyapunov_method=args.lyapunov_method,
        initial_state=state,
        model_path=str(args.model) if args.model else None,
    )
    if args.model is not None:  # fail on a bad file before the run
        from vibro.engines.mujoco.options import load_spec

        load_spec(args.model)
    result = simulate(config)
    if args.out is not None:
        save_run(result, args.out)
    summary = result.summary()
    if args.json:
        print(json.dumps(summary))
    elif not args.quiet:
        _print_summary(result, summary)
    if args.rrd is not None:
        saved = [] if args.out is None else [args.out]
        _write_rrd({config.engine: result}, args.rrd, spawn=False, saved=saved, quiet=args.json or args.quiet)
    return 1 if result.failed else 0


def _print_summary(result, summary: dict) -> None:
    c = result.config
    dt = "exact" if math.isnan(result.dt) else f"dt={result.dt:.4g} s, {c.model.integrator}"
    obstacle = c.model.obstacle if ENGINE_KINDS[c.engine].mujoco_model else f"penalty ({c.obstacle_force})"
    speed = "" if c.speed is None else f" (v={c.speed:g} m/s)"
    print(f"{c.system}  engine={c.engine}  obstacle={obstacle}  omega={c.omega:g} rad/s{speed}  {dt}")
    if result.failed:
        print(f"status: diverged: {result.reason}")
        return
    k = result.period
    kind = f"period-{k}" if k else "no period found (chaotic or quasi-periodic?)"
    print(f"section points: {len(result.poincare)} kept after {c.transient:g} s; {kind}")
    labels = c.make_system().state_labels
    for p in result.poincare[-min(5, len(result.poincare)) :]:
        print("  " + " ".join(f"{label}={value:+.8f}" for label, value in zip(labels, p, strict=True)))
    if result.lle is not None:
        print(f"LLE: {result.lle:+.4f} 1/s ({summary['lle_method']}, {c.lyapunov_time:g} s)")
    print(f"wall time: {result.wall_time:.2f} s")


def _engines(text: str) -> tuple[str, ...]:
    engines = names(text, "engines")
    for name in engines:
        if name not in ENGINES:
            raise argparse.ArgumentTypeError(f"unknown engine {name!r}; accepted: {', '.join(ENGINES)}")
    return engines


def _add_replay_parser(sub) -> None:
    rep = sub.add_parser(
        "replay", help="run the engines at one omega from the same state and replay them in Rerun"
    )
    rep.add_argument("--omega", type=number, required=True, help="excitation frequency, rad/s")
    rep.add_argument(
        "--engines",
        type=_engines,
        default=ENGINES,
        metavar="NAME,NAME",
        help=f"engines to run, comma-separated (default: {','.join(ENGINES)})",
    )
    _add_obstacle_args(rep)
    rep.add_argument(
        "--transient",
        type=number,
        help="seconds discarded before the replay (default: the system's, "
        "60 decay times of its slowest free mode: 150 s for vibro-impact)",
    )
    rep.add_argument("--periods", type=integer, default=20, help="forcing periods replayed (default: 20)")
    cli_sweep.add_stepping_args(rep)
    add_contact_args(rep)
    rep.add_argument(
        "--integrator", default="Euler", choices=list(INTEGRATORS), help="MuJoCo integrator (default: Euler)"
    )
    _add_state_args(rep)
    rep.add_argument("--rrd", type=path_arg, metavar="FILE", help="write the recording to this .rrd file")
    rep.add_argument(
        "--spawn",
        action="store_true",
        help="open the Rerun viewer (default when there is a display and no --rrd)",
    )
    out = rep.add_mutually_exclusive_group()
    renamed(
        out,
        "--out",
        out.add_argument(
            "--out-dir",
            type=path_arg,
            metavar="DIR",
            help="also save each run to DIR/<engine>.npz (full resolution)",
        ),
    )
    add_quiet_arg(rep)
    add_force_arg(rep)


def run_replay(args: argparse.Namespace) -> int:
    display = _display_available()
    if args.spawn and not display:
        raise VibroError("spawn: no display to open the viewer on (DISPLAY is not set); give --rrd FILE")
    if args.rrd is None and not display:
        raise VibroError("rrd: no display to open the viewer on; give --rrd FILE")
    spawn = args.spawn or args.rrd is None
    system, description, params = system_params(args)
    probe = RunConfig(system=system, engine="reference", description=description, params=params)
    state = initial_state(args.initial_state, probe.make_system())
    dt, coarse_dt = cli_sweep.stepping(args.dt, args.coarse_dt)
    configs = {
        engine: RunConfig(
            system=system,
            description=description,
            engine=engine,
            omega=args.omega,
            params=params,
            model=model_options(args, dt),
            coarse_dt=coarse_dt,
            obstacle_force="offset" if ENGINE_KINDS[engine].mujoco_model else args.obstacle_force,
            transient=args.transient,
            periods=args.periods,
            initial_state=state,
        )
        for engine in args.engines
    }
    runs = {}
    for engine, config in configs.items():
        runs[engine] = result = simulate(config)
        status = f"diverged: {result.reason}" if result.failed else _period(result.period)
        if not args.quiet:
            print(f"{engine}: omega={args.omega:g} rad/s, {status}, {result.wall_time:.2f} s")
    saved = []
    if args.out_dir is not None:
        args.out_dir.mkdir(exist_ok=True)
        for engine, result in runs.items():
            saved.append(args.out_dir / replay_file(engine))
            save_run(result, saved[-1])
    _write_rrd(runs, args.rrd, spawn=spawn, saved=saved, quiet=args.quiet)
    return 1 if any(r.failed for r in runs.values()) else 0


def replay_file(engine: str) -> str:
    """The file of ``engine``'s run in ``vibro replay --out-dir``."""
    return f"{engine}.npz"


def _period(k: int) -> str:
    return f"period-{k}" if k else "no period found"


def _write_rrd(runs: dict, path: Path | None, *, spawn: bool, saved: list[Path], quiet: bool) -> None:
    """Write runs (prefix -> RunResult) to the .rrd ``path`` and/or a viewer; errors name ``saved``."""
    from vibro.viz.rerun import write_runs

    start = time.perf_counter()
    try:
        write_runs(runs, path, spawn=spawn)
    except VibroError as exc:
        if saved:
            raise VibroError(f"{exc} (the results are saved in {', '.join(map(str, saved))})") from None
        raise
    if path is not None and not quiet:
        size = path.stat().st_size / 1e6
        print(f"wrote {path}: {size:.2f} MB, logged in {time.perf_counter() - start:.2f} s")


def _display_available() -> bool:
    return sys.platform in ("darwin", "win32") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )


def run_model(args: argparse.Namespace) -> int:
    from vibro.engines.mujoco.mjcf import write_model

    system, description, params = system_params(args)
    config = RunConfig(system=system, engine="reference", description=description, params=params)
    oscillator = config.make_system()
    args.out_dir.mkdir(exist_ok=True)
    dt, _ = system_stepping(oscillator)
    for path in write_model(oscillator, ModelOptions(obstacle=args.obstacle, timestep=dt), args.out_dir):
        print(path)
    return 0


COMMANDS = {
    "simulate": run_simulate,
    "model": run_model,
    "replay": run_replay,
    "sweep": cli_sweep.run_sweep_command,
    "figures": cli_sweep.run_figures,
    "compare": cli_compare.run_compare,
    "map": cli_map.run_map,
    "continue": cli_continue.run_continue,
    "basins": cli_basins.run_basins_command,
}


# every command's outputs, by option, and what each must be (``vibro._plan.Output``): checked
# before any work (``vibro._plan.check_outputs``), so that no computed result is lost to a path
# that cannot be written, and none is written over without --force
OUTPUTS: dict[str, dict[str, str]] = {
    "simulate": {"out": "npz", "rrd": "rrd"},
    "replay": {"out-dir": "dir", "rrd": "rrd"},
    "model": {"out-dir": "dir"},
    "sweep": {"out": "npz", "figure": "figure", "classify": "csv", "rrd": "rrd"},
    "figures": {"out-dir": "dir", "rrd": "rrd"},
    "compare": {"out-dir": "dir", "rrd": "rrd"},
    "map": {"figure": "figure", "rrd": "rrd"},
    "continue": {"out-dir": "dir"},
    "basins": {"out": "npz", "figure": "figure", "rrd": "rrd"},
}
# the files each --out-dir gets, by command (None: any file in it, the folder is the command's own)
FOLDER_FILES: dict[str, Callable[[argparse.Namespace], Iterable[str] | None]] = {
    "replay": lambda args: [replay_file(engine) for engine in args.engines],
    "model": lambda args: model_files(system_params(args)[1].name),
    "figures": lambda args: None,
    "compare": cli_compare.folder_files,
    "continue": lambda args: cli_continue.FILES,
}
# outputs whose command checks them itself, once its configuration is complete (sweep: --config
# may name the file, and --follow both writes two files beside it)
CHECKED_LATER = {("sweep", "out")}


def command_outputs(args: argparse.Namespace) -> list[Output]:
    """The outputs of ``args.command`` that its options name (``OUTPUTS``, ``FOLDER_FILES``), but
    those ``CHECKED_LATER``."""
    outputs = []
    for option, kind in OUTPUTS[args.command].items():
        if (args.command, option) in CHECKED_LATER:
            continue
        path = getattr(args, option.replace("-", "_"), None)
        files = FOLDER_FILES[args.command](args) if kind == "dir" and path is not None else None
        resumable = option == "out" and hasattr(args, "resume")
        outputs.append(Output(option, path, kind, files=files, resumable=resumable))
    return outputs


def _stop(signum, frame) -> None:
    raise KeyboardInterrupt  # a kill (SIGTERM) stops like Ctrl-C: what finished is saved first


def _warn(message, category, filename, lineno, file=None, line=None) -> None:
    """A VibroWarning as one line on stderr; others as Python prints them."""
    if issubclass(category, VibroWarning):
        print(f"vibro: warning: {message}", file=sys.stderr)
    else:
        _show(message, category, filename, lineno, file, line)


_show = warnings.showwarning


def main(argv: list[str] | None = None) -> int:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _stop)
    warnings.showwarning = _warn
    try:
        args = build_parser().parse_args(argv)
        check_outputs(
            command_outputs(args), force=getattr(args, "force", False), resume=getattr(args, "resume", False)
        )
        return COMMANDS[args.command](args)
    except VibroError as exc:
        print(f"vibro: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vibro: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
