"""Argument types and options shared by the ``vibro`` subcommands: each rejects bad text in one line."""

from __future__ import annotations

import argparse
from collections.abc import Iterable

from vibro.engines.mujoco.options import ModelOptions
from vibro.errors import VibroError
from vibro.systems.description import Parameters, SystemDescription
from vibro.systems.registry import SYSTEM_FILES, load_system


def number(text: str) -> float:
    """A float option."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def integer(text: str) -> int:
    """An integer option."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def state(text: str) -> tuple[float, ...]:
    """A state q1,q1',...,qN,qN' (m, m/s); its length is checked against the system."""
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers q1,q1',...,qN,qN', got {text!r}") from None


def parameter_names(system: str | None = None) -> str:
    """The --param names from the system files: "m1 m2 ..." of one system, or of each shipped one
    ("vibro-impact: m1 m2 ...; quarter-car: ...")."""
    if system is not None:
        return " ".join(load_system(system).parameters.names)
    return "; ".join(f"{name}: {parameter_names(name)}" for name in SYSTEM_FILES)


def add_system_args(parser: argparse.ArgumentParser, *, system: bool = True) -> None:
    """--system NAME|FILE (unless ``system`` is False: the command studies one system) and --param."""
    if system:
        parser.add_argument(
            "--system",
            default=None,
            metavar="NAME|FILE",
            help=f"a shipped system ({', '.join(SYSTEM_FILES)}) or a system .toml file "
            "(default: vibro-impact)",
        )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=f"override a parameter of the system (SI units), repeatable; {parameter_names()}",
    )


def system_params(
    args: argparse.Namespace, default: str = "vibro-impact"
) -> tuple[str, SystemDescription, Parameters]:
    """(--system, its description, its parameters with --param applied)."""
    name = getattr(args, "system", None)
    name = default if name is None else name  # "" is refused by load_system, not the default
    description = load_system(name)
    params = description.parameters.replace(**parse_overrides(args.param, description.parameters))
    return name, description, params


def numbers(count: int, form: str):
    """An option of ``count`` comma-separated numbers (``form`` names them in the error)."""

    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            values = ()
        if len(values) != count:
            raise argparse.ArgumentTypeError(f"expected {form}, got {text!r}")
        return values

    return parse


def add_contact_args(parser: argparse.ArgumentParser) -> None:
    """--solref and --solimp: MuJoCo's solver parameters of every stop
    (``vibro.engines.mujoco.options.ModelOptions``)."""
    parser.add_argument(
        "--solref",
        type=numbers(2, "TIMECONST,DAMPRATIO (> 0) or -STIFFNESS,-DAMPING (<= 0)"),
        metavar="TIMECONST,DAMPRATIO",
        help="MuJoCo solref of every stop (standard: timeconst s, dampratio; or -stiffness,-damping); "
        "default: the stop variant's own (contact and limit: tuned to the penalty spring)",
    )
    parser.add_argument(
        "--solimp",
        type=numbers(5, "DMIN,DMAX,WIDTH,MID,POWER"),
        metavar="DMIN,DMAX,WIDTH,MID,POWER",
        help="MuJoCo solimp of every stop (default: the stop variant's own)",
    )


def model_options(args: argparse.Namespace, timestep: float | None) -> ModelOptions:
    """MuJoCo's options from --obstacle, --integrator, --solref and --solimp, at ``timestep`` s
    (None: the system's)."""
    return ModelOptions(
        obstacle=args.obstacle,
        timestep=timestep,
        integrator=args.integrator,
        solref=args.solref,
        solimp=args.solimp,
    )


def parse_overrides(items: Iterable[str], parameters: Parameters) -> dict[str, float]:
    """Parse ``name=value`` strings into overrides of ``parameters``.

    Raises VibroError naming the offending item for unknown names or non-numbers.
    """
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep:
            raise VibroError(f"--param {item!r}: expected name=value")
        if name not in parameters.names:
            raise VibroError(f"--param {name}: unknown parameter; accepted: {', '.join(parameters.names)}")
        try:
            out[name] = float(text)
        except ValueError:
            raise VibroError(f"--param {name}: expected a number, got {text!r}") from None
    return out
