"""MJCF -> MjModel through MjSpec, with parameter overrides and obstacle variants.

The XML in ``mjcf/`` holds the paper's case; everything a study changes (masses,
springs, dampers, forcing amplitudes, B, the contact stiffness factor, timestep,
integrator, the obstacle model) is written here into the spec, never into XML.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco

from vibro.errors import VibroError
from vibro.params import VibroImpactParams

MJCF_DIR = Path(__file__).resolve().parent.parent / "mjcf"
MODEL_FILES = {"vibro-impact": MJCF_DIR / "vibro_impact.xml"}

OBSTACLES = ("contact", "limit", "spring", "mujoco-default")
INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
}

# impedance pinned at mjMINIMP: the constraint becomes the direct-format spring
MIN_SOLIMP = (1e-4, 1e-4, 1e-3, 0.5, 2.0)
DEFAULT_SOLREF = (0.02, 1.0)
DEFAULT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
# names the driver relies on in any vibro-impact MJCF (bundled or --model)
REQUIRED_NAMES = {
    "joint": ("x1", "x2"),
    "actuator": ("F1", "F2"),
    "geom": ("impactor", "wall"),
    "body": ("m1", "m2", "wall"),
    "tendon": ("coupling",),
}


@dataclass(frozen=True, kw_only=True)
class ModelOptions:
    """How MuJoCo integrates the model: obstacle variant, timestep (s), integrator."""

    obstacle: str = "contact"
    timestep: float = 1e-4
    integrator: str = "Euler"
    contact_damping: float = 0.0  # direct-format solref damping, 1/s

    def __post_init__(self) -> None:
        if self.obstacle not in OBSTACLES:
            raise VibroError(f"obstacle: unknown {self.obstacle!r}; accepted: {', '.join(OBSTACLES)}")
        if self.integrator not in INTEGRATORS:
            raise VibroError(f"integrator: unknown {self.integrator!r}; accepted: {', '.join(INTEGRATORS)}")
        if not (math.isfinite(self.timestep) and self.timestep > 0):
            raise VibroError(f"dt: must be a finite number > 0 s, got {self.timestep}")
        if not (math.isfinite(self.contact_damping) and self.contact_damping >= 0):
            raise VibroError(f"contact_damping: must be >= 0, got {self.contact_damping}")


def load_spec(path: Path | str | None = None) -> mujoco.MjSpec:
    """Parse an MJCF file (default: the bundled vibro-impact model) into an MjSpec."""
    path = Path(path) if path is not None else MODEL_FILES["vibro-impact"]
    if not path.is_file():
        raise VibroError(f"model: no such file {str(path)!r}")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # mujoco raises ValueError with a multi-line message
        raise VibroError(f"model {path.name}: malformed MJCF: {_one_line(exc)}") from None
    for kind, names in REQUIRED_NAMES.items():
        for name in names:
            if getattr(spec, kind)(name) is None:
                raise VibroError(
                    f"model {path.name}: missing {kind} {name!r}; a vibro-impact model needs "
                    + "; ".join(f"{k} {', '.join(v)}" for k, v in REQUIRED_NAMES.items())
                )
    return spec


def build_model(
    params: VibroImpactParams,
    options: ModelOptions | None = None,
    *,
    path: Path | str | None = None,
) -> mujoco.MjModel:
    """Compile the vibro-impact model with ``params`` and ``options`` written into it."""
    spec = load_spec(path)
    apply_params(spec, params, options or ModelOptions())
    try:
        return spec.compile()
    except Exception as exc:
        raise VibroError(f"model: MuJoCo could not compile it: {_one_line(exc)}") from None


def apply_params(spec: mujoco.MjSpec, p: VibroImpactParams, options: ModelOptions) -> None:
    """Write physical parameters, the obstacle variant and the integration options."""
    spec.option.timestep = options.timestep
    spec.option.integrator = INTEGRATORS[options.integrator]
    spec.option.gravity = [0.0, 0.0, 0.0]

    spec.body("m1").mass = p.m1
    spec.body("m2").mass = p.m2
    x1, x2, coupling = spec.joint("x1"), spec.joint("x2"), spec.tendon("coupling")
    x1.stiffness[0], x1.damping[0], x1.springref = p.c1, p.b1, 0.0
    x2.stiffness[0], x2.damping[0] = 0.0, 0.0
    coupling.stiffness[0], coupling.damping[0] = p.c2, p.b2
    coupling.springlength = [0.0, 0.0]
    spec.actuator("F1").gear[0] = p.a1
    spec.actuator("F2").gear[0] = p.a2

    # the wall plane sits where the impactor's surface is when x2 = B
    impactor, wall = spec.geom("impactor"), spec.geom("wall")
    contact_x = spec.body("m2").pos[0] + impactor.pos[0] + impactor.size[0]
    spec.body("wall").pos[0] = contact_x + p.B - wall.pos[0]

    solref = (-p.c3 / p.m2, -options.contact_damping)
    geoms_collide = options.obstacle in ("contact", "mujoco-default")
    for geom in (impactor, wall):
        geom.contype = geom.conaffinity = int(geoms_collide)
        geom.condim = 1
        geom.margin = geom.gap = 0.0
        if options.obstacle == "mujoco-default":
            geom.solref, geom.solimp = DEFAULT_SOLREF, DEFAULT_SOLIMP
        else:
            geom.solref, geom.solimp = solref, MIN_SOLIMP

    if options.obstacle == "limit":
        x2.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        x2.range = [-1e3, p.B]
        x2.solref_limit, x2.solimp_limit = solref, MIN_SOLIMP
        x2.margin = 0.0
    elif options.obstacle == "spring":
        # dead-band spring: no force for x2 in [-1000, B], K (x2 - B) beyond B
        tendon = spec.add_tendon(name="obstacle_spring")
        tendon.wrap_joint("x2", 1.0)
        tendon.stiffness[0] = p.c3
        tendon.springlength = [-1e3, p.B]


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())
