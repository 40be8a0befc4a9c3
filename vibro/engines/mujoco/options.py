"""MjSpec -> MjModel: integration options, checks of a user's MJCF file, and the stops'
solver parameters.

The models are built through MjSpec from the system files (``vibro.engines.mujoco.mjcf``);
everything a study changes is written into the spec, never into XML.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco

from vibro._kinds import check_types
from vibro.errors import VibroError

# MuJoCo settings a sweep can vary by number (``--param mujoco.NAME=START:STOP:STEP``): name -> unit
SWEEPABLE = {
    "timeconst": "s",
    "dampratio": "",
    "dt": "s",
    "dmin": "",
    "dmax": "",
    "width": "m",
    "midpoint": "",
    "power": "",
}
SWEEP_PREFIX = "mujoco."


def with_setting(options: ModelOptions, name: str, value: float | str) -> ModelOptions:
    """``options`` with one MuJoCo setting (``SWEEPABLE``, or a ``CATEGORICAL`` one by name) at
    ``value``: timeconst and dampratio are the standard-format solref's of every stop (the other
    from the options' solref, else MuJoCo's default (0.02 s, 1)), dmin ... power the solimp's (the
    others from the options' solimp, else MuJoCo's default), dt the timestep, integrator its name.
    Per-stop settings (``stop_solref``, ``stop_solimp``) still override the swept one."""
    if name in CATEGORICAL:
        return dataclasses.replace(options, **{name: value})
    if name == "dt":
        return dataclasses.replace(options, timestep=value)
    if name in ("timeconst", "dampratio"):
        base = options.solref if options.solref is not None and options.solref[0] > 0 else DEFAULT_SOLREF
        solref = (value, base[1]) if name == "timeconst" else (base[0], value)
        return dataclasses.replace(options, solref=solref)
    if name in SWEEPABLE:
        solimp = list(options.solimp if options.solimp is not None else DEFAULT_SOLIMP)
        solimp[("dmin", "dmax", "width", "midpoint", "power").index(name)] = value
        return dataclasses.replace(options, solimp=tuple(solimp))
    accepted = ", ".join([*SWEEPABLE, *CATEGORICAL])
    raise VibroError(f"param {SWEEP_PREFIX}{name}: not a MuJoCo setting; accepted: {accepted}")


def contain_mujoco_log() -> Path:
    """Send MuJoCo's warnings to vibro's own log file, never to the working folder's
    MUJOCO_LOG.TXT nor the console (vibro reports an unstable run itself, in one line).

    The file: $VIBRO_MUJOCO_LOG, else $XDG_CACHE_HOME/vibro/mujoco.log (~/.cache). Returns it."""
    default = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "vibro" / "mujoco.log"
    path = Path(os.environ.get("VIBRO_MUJOCO_LOG") or default)
    config = mujoco.MjLogConfig.get()
    config.logto_console = False
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        config.logfile, config.logto_file = str(path), True
    except OSError:  # no writable cache: drop the log rather than write into the user's folder
        config.logto_file = False
    config.set()
    return path


MUJOCO_LOG = contain_mujoco_log()
OBSTACLES = ("contact", "limit", "spring", "mujoco-default")
INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE,
}
# MuJoCo settings a sweep can vary by name (``--param mujoco.integrator=Euler,RK4``): name -> names
CATEGORICAL = {"integrator": tuple(INTEGRATORS)}

# impedance pinned at mjMINIMP: the constraint becomes the direct-format spring
MIN_SOLIMP = (1e-4, 1e-4, 1e-3, 0.5, 2.0)
DEFAULT_SOLREF = (0.02, 1.0)
DEFAULT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)


@dataclass(frozen=True, kw_only=True)
class ModelOptions:
    """How MuJoCo integrates the model: obstacle variant, timestep (s), integrator.

    timestep: MuJoCo's target step, s; None for the system's
    (``vibro.engines.mujoco.mjcf.system_stepping``: 2.5e-5 s for the paper's oscillator), resolved by
    ``RunConfig`` and ``MujocoEngine``.
    refine: every step of the stepping the timestep makes (``MujocoEngine``: dt = T / N, and the
      coarse step) split into this many: 2 is exactly dt / 2 and coarse dt / 2 at every omega (a
      sweep's confirmation pass, ``vibro.sweeps.run``).

    solref, solimp: MuJoCo solver parameters of every stop ("contact", "limit",
    "mujoco-default"), replacing the variant's own. solref is (timeconst s, dampratio),
    both > 0 (standard format), or (-stiffness 1/s^2 < 0, -damping 1/s <= 0) (direct
    format); solimp is (dmin, dmax, width m, midpoint, power). None keeps the variant's.
    stop_solref, stop_solimp: the same for single stops, by the name the system file gives
    them (``SystemDescription.stop_names``), overriding solref / solimp there: a mapping
    name -> values, kept as ((name, values), ...) sorted by name.
    """

    obstacle: str = "contact"
    timestep: float | None = None
    integrator: str = "Euler"
    refine: int = 1
    contact_damping: float = 0.0  # direct-format solref damping, 1/s
    solref: tuple[float, float] | None = None
    solimp: tuple[float, float, float, float, float] | None = None
    stop_solref: tuple[tuple[str, tuple[float, float]], ...] = ()
    stop_solimp: tuple[tuple[str, tuple[float, float, float, float, float]], ...] = ()

    def __post_init__(self) -> None:
        check_types(self)
        if self.obstacle not in OBSTACLES:
            raise VibroError(f"obstacle: unknown {self.obstacle!r}; accepted: {', '.join(OBSTACLES)}")
        if self.integrator not in INTEGRATORS:
            raise VibroError(f"integrator: unknown {self.integrator!r}; accepted: {', '.join(INTEGRATORS)}")
        if self.timestep is not None and not (
            isinstance(self.timestep, (int, float)) and math.isfinite(self.timestep) and self.timestep > 0
        ):
            raise VibroError(f"dt: must be a finite number > 0 s, got {self.timestep}")
        if isinstance(self.refine, bool) or not isinstance(self.refine, int) or self.refine < 1:
            raise VibroError(f"refine: must be an integer >= 1, got {self.refine!r}")
        if not (math.isfinite(self.contact_damping) and self.contact_damping >= 0):
            raise VibroError(f"contact_damping: must be >= 0, got {self.contact_damping}")
        if self.solref is not None:
            object.__setattr__(self, "solref", _solref("solref", self.solref, self.timestep))
        if self.solimp is not None:
            object.__setattr__(self, "solimp", _solimp("solimp", self.solimp))
        checks = (("stop_solref", lambda f, v: _solref(f, v, self.timestep)), ("stop_solimp", _solimp))
        for name, check in checks:
            given = getattr(self, name)
            pairs = given.items() if isinstance(given, Mapping) else given
            try:
                pairs = {str(stop): values for stop, values in pairs}
            except (TypeError, ValueError):
                raise VibroError(f"{name}: expected stop name -> values, got {given!r}") from None
            field = name.removeprefix("stop_")
            checked = tuple((stop, check(f"{field} {stop}", pairs[stop])) for stop in sorted(pairs))
            object.__setattr__(self, name, checked)
        given = self.solref is not None or self.solimp is not None or self.stop_solref or self.stop_solimp
        if self.obstacle == "spring" and given:
            raise VibroError("solref/solimp: the 'spring' obstacle (a tendon spring) has no solver options")


def check_stops(options: ModelOptions, names: Sequence[str]) -> None:
    """A one-line VibroError if ``options`` sets a stop that is not one of ``names`` (the system's)."""
    for field in ("stop_solref", "stop_solimp"):
        for stop, _ in getattr(options, field):
            if stop not in names:
                accepted = ", ".join(names) or "none (the system has no stops)"
                raise VibroError(f"{field.removeprefix('stop_')} {stop}: no such stop; accepted: {accepted}")


def _solref(name: str, values, timestep: float | None = None) -> tuple[float, float]:
    """A checked solref (``ModelOptions``), refused below 2 ``timestep`` (s) if given."""
    solref = _numbers(name, values, 2)
    if not (all(v > 0 for v in solref) or (solref[0] < 0 and solref[1] <= 0)):
        raise VibroError(
            f"{name}: expected timeconst,dampratio > 0 or -stiffness < 0,-damping <= 0, got {values}"
        )
    if timestep is not None and 0 < solref[0] < 2 * timestep:
        raise VibroError(
            f"{name}: timeconst {solref[0]:g} s is below 2 dt = {2 * timestep:g} s, "
            "which MuJoCo would silently clamp it to; a larger timeconst or a smaller dt"
        )
    return solref


def _solimp(name: str, values) -> tuple[float, float, float, float, float]:
    """A checked solimp (``ModelOptions``)."""
    solimp = _numbers(name, values, 5)
    dmin, dmax, width, midpoint, power = solimp
    if not (0 < dmin < 1 and 0 < dmax < 1 and width > 0 and 0 < midpoint < 1 and power >= 1):
        raise VibroError(
            f"{name}: expected dmin, dmax in (0, 1), width > 0, midpoint in (0, 1), power >= 1, got {values}"
        )
    return solimp


def _numbers(name: str, values, count: int) -> tuple[float, ...]:
    """``values`` as a tuple of ``count`` finite floats, or a one-line VibroError."""
    try:
        if isinstance(values, str) or any(isinstance(v, bool) for v in values):
            raise TypeError
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise VibroError(f"{name}: expected {count} numbers, got {values!r}") from None
    if len(out) != count or not all(map(math.isfinite, out)):
        raise VibroError(f"{name}: expected {count} finite numbers, got {values!r}")
    return out


def load_spec(path: Path | str, required: Mapping[str, Sequence[str]] = {}) -> mujoco.MjSpec:
    """Parse an MJCF file into an MjSpec and check it names what the driver needs.

    required: element kind ("joint", "body", ...) -> names that must exist.
    """
    path = Path(path)
    if not path.is_file():
        raise VibroError(f"model: no such file {str(path)!r}")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # mujoco raises ValueError with a multi-line message
        raise VibroError(f"model {path.name}: malformed MJCF: {one_line(exc)}") from None
    for kind, names in required.items():
        for name in names:
            if getattr(spec, kind)(name) is None:
                needs = "; ".join(f"{k} {', '.join(v)}" for k, v in required.items())
                raise VibroError(f"model {path.name}: missing {kind} {name!r}; the model needs {needs}")
    return spec


def compile_spec(spec: mujoco.MjSpec, options: ModelOptions) -> mujoco.MjModel:
    """Write the integration options and compile, with a one-line error on failure."""
    if options.timestep is not None:
        spec.option.timestep = options.timestep
    spec.option.integrator = INTEGRATORS[options.integrator]
    spec.option.gravity = [0.0, 0.0, 0.0]
    try:
        return spec.compile()
    except Exception as exc:
        raise VibroError(f"model: MuJoCo could not compile it: {one_line(exc)}") from None


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def direct_solref(
    stiffness: float, inverse_mass: float, options: ModelOptions, *, damping: float = 0.0
) -> tuple[float, float]:
    """Direct-format solref (-stiffness, -damping) for a penalty spring ``stiffness`` N/m and
    damper ``damping`` N*s/m, plus the study's ``options.contact_damping`` (1/s).

    inverse_mass: A = J M^-1 J^T of the constraint, 1/kg (exact with ``diagexact``).
    With the impedance at mjMINIMP the constraint force is then stiffness * penetration
    + damping * its rate.
    """
    return (-stiffness * inverse_mass, -(damping * inverse_mass + options.contact_damping))


def solver_params(options: ModelOptions, solref: tuple[float, float], stop: str = "") -> tuple[tuple, tuple]:
    """The (solref, solimp) of the stop named ``stop``: its own override in ``options``
    (``stop_solref``, ``stop_solimp``), else the one of every stop, else the variant's own.

    The variant's own are MuJoCo's defaults for "mujoco-default", else the tuned
    direct-format ``solref`` at minimal impedance.
    """
    own = (DEFAULT_SOLREF, DEFAULT_SOLIMP) if options.obstacle == "mujoco-default" else (solref, MIN_SOLIMP)
    return (
        dict(options.stop_solref).get(stop) or options.solref or own[0],
        dict(options.stop_solimp).get(stop) or options.solimp or own[1],
    )


def write_obstacle(
    spec: mujoco.MjSpec,
    geoms: Sequence[str],
    options: ModelOptions,
    solref: tuple[float, float],
    *,
    stop: str = "",
    enabled: bool = True,
) -> None:
    """Make ``geoms`` the normal-only contact pair of the obstacle variant in ``options``.

    They collide for "contact" and "mujoco-default", and only when ``enabled``; their
    solver parameters are ``solver_params(options, solref, stop)``.
    """
    collide = enabled and options.obstacle in ("contact", "mujoco-default")
    for name in geoms:
        geom = spec.geom(name)
        geom.contype = geom.conaffinity = int(collide)
        geom.condim = 1
        geom.margin = geom.gap = 0.0
        geom.solref, geom.solimp = solver_params(options, solref, stop)


def add_deadband_spring(
    spec: mujoco.MjSpec, name: str, coefs: Mapping[str, float], stiffness: float, free: tuple[float, float]
) -> None:
    """A fixed tendon sum(coef * joint) with a spring that is slack on the interval ``free`` (m)."""
    tendon = spec.add_tendon(name=name)
    for joint, coef in coefs.items():
        tendon.wrap_joint(joint, coef)
    tendon.stiffness[0] = stiffness
    tendon.springlength = list(free)
