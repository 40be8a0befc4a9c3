"""Argument types and options shared by the ``vibro`` subcommands: each rejects bad text in one line."""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from vibro._plan import assignments
from vibro.engines.mujoco.options import ModelOptions
from vibro.errors import VibroError, VibroWarning
from vibro.systems.description import Parameters, SystemDescription
from vibro.systems.registry import SYSTEM_FILES, load_system


def number(text: str) -> float:
    """A float option."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def path_arg(text: str) -> Path:
    """A file or folder option: empty text is refused (``Path("")`` would be the working folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; give a file or folder name")
    return Path(text)


def names(text: str, what: str) -> tuple[str, ...]:
    """A comma-separated list of ``what`` ("variants", ...): at least one, each at most once."""
    items = tuple(n.strip() for n in text.split(","))
    if not all(items):
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of {what}, got {text!r}")
    if len(set(items)) != len(items):
        raise argparse.ArgumentTypeError(f"each of the {what} at most once, got {text!r}")
    return items


def integer(text: str) -> int:
    """An integer option."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


STATE_HELP = (
    "by the system's state labels, NAME=VALUE,... (vibro-impact: x1, x1', x2, x2'; a velocity "
    "q' is also vq, x2' is v2), the others 0; or all 2N values q1,q1',...,qN,qN' in state order"
)


def add_initial_state_arg(parser: argparse.ArgumentParser, what: str) -> argparse.Action:
    """--initial-state NAME=VALUE,... (``vibro._plan.initial_state``): ``what`` says what it is and
    its default."""
    return parser.add_argument(
        "--initial-state", metavar="NAME=VALUE,...", help=f"{what}, m and m/s, {STATE_HELP}"
    )


class _Renamed(argparse.Action):
    """An option's old name: stores into the new one's field after a deprecation warning."""

    def __init__(self, option_strings, dest, new: str, **kwargs) -> None:
        super().__init__(option_strings, dest, **kwargs)
        self.new = new

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        warnings.warn(
            f"{option_string} is now {self.new} for this command (the old name goes in 0.4)",
            VibroWarning,
            stacklevel=2,
        )
        setattr(namespace, self.dest, values)


def renamed(container, old: str, new: argparse.Action) -> None:
    """Accept ``old`` (hidden from the help) for the option ``new`` for this release."""
    container.add_argument(
        old,
        dest=new.dest,
        type=new.type,
        metavar=new.metavar,
        default=argparse.SUPPRESS,
        help=argparse.SUPPRESS,
        action=_Renamed,
        new=new.option_strings[0],
    )


def add_quiet_arg(parser: argparse.ArgumentParser) -> None:
    """--quiet: no progress or summary (errors and warnings still print)."""
    parser.add_argument("--quiet", action="store_true", help="no progress or summary on stdout or stderr")


def add_force_arg(parser: argparse.ArgumentParser) -> None:
    """--force: write over existing outputs (refused otherwise, before any work)."""
    parser.add_argument("--force", action="store_true", help="write over existing outputs")


def add_yes_arg(parser: argparse.ArgumentParser, what: str) -> None:
    """--yes: run a job (``what``: "a sweep") estimated above an hour of one core (``vibro._plan``)."""
    help = f"run {what} estimated above an hour of one core (refused otherwise)"
    parser.add_argument("--yes", action="store_true", help=help)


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


def stop_numbers(count: int, form: str):
    """An option ``VALUES`` or ``STOP=VALUES`` of ``count`` comma-separated numbers (``form`` names
    them in the error): (the stop's name or None for every stop, the numbers)."""
    values = numbers(count, form)

    def parse(text: str) -> tuple[str | None, tuple[float, ...]]:
        stop, sep, rest = text.rpartition("=")
        try:
            if sep and not stop.strip():
                raise argparse.ArgumentTypeError
            return (stop.strip() if sep else None), values(rest)
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(f"expected [STOP=]{form}, got {text!r}") from None

    return parse


def add_contact_args(parser: argparse.ArgumentParser) -> None:
    """--solref and --solimp: MuJoCo's solver parameters of every stop, or of one stop
    (``STOP=VALUES``, repeatable; ``vibro.engines.mujoco.options.ModelOptions``)."""
    parser.add_argument(
        "--solref",
        action="append",
        type=stop_numbers(2, "TIMECONST,DAMPRATIO (> 0) or -STIFFNESS,-DAMPING (< 0, <= 0)"),
        metavar="[STOP=]TIMECONST,DAMPRATIO",
        help="MuJoCo solref of every stop, or of the stop STOP (as the system file names it; "
        "repeatable): standard timeconst s,dampratio, or direct -stiffness,-damping; "
        "default: the stop variant's own (contact and limit: tuned to the penalty spring)",
    )
    parser.add_argument(
        "--solimp",
        action="append",
        type=stop_numbers(5, "DMIN,DMAX,WIDTH,MID,POWER"),
        metavar="[STOP=]DMIN,DMAX,WIDTH,MID,POWER",
        help="MuJoCo solimp of every stop, or of the stop STOP (repeatable; default: the stop variant's own)",
    )


def contact_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The ``ModelOptions`` fields solref, solimp, stop_solref and stop_solimp from --solref and
    --solimp (None where not given); one line for a setting given twice."""
    out: dict[str, Any] = {}
    for field in ("solref", "solimp"):
        every, stops = None, {}
        for stop, values in getattr(args, field, None) or ():
            if (every if stop is None else stops.get(stop)) is not None:
                raise VibroError(f"{field}: given twice for {'every stop' if stop is None else stop}")
            if stop is None:
                every = values
            else:
                stops[stop] = values
        out[field], out[f"stop_{field}"] = every, stops or None
    return out


def model_options(args: argparse.Namespace, timestep: float | None) -> ModelOptions:
    """MuJoCo's options from --obstacle, --integrator, --solref and --solimp, at ``timestep`` s
    (None: the system's)."""
    given = {k: v for k, v in contact_settings(args).items() if v is not None}
    return ModelOptions(obstacle=args.obstacle, timestep=timestep, integrator=args.integrator, **given)


def parse_overrides(items: Iterable[str], parameters: Parameters) -> dict[str, float]:
    """``NAME=VALUE`` strings as overrides of ``parameters`` (``vibro._plan.assignments``): one line
    naming the item for an unknown name, a name given twice or a non-number."""

    def known(name: str) -> str:
        if name not in parameters.names:
            raise VibroError(f"param {name}: unknown parameter; accepted: {', '.join(parameters.names)}")
        return name

    return assignments(items, "param", known)
