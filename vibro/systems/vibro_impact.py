"""The seed's 2-DOF vibro-impact oscillator as a ``System``.

m1 x1'' + c1 x1 + c2 (x1 - x2) + b1 x1' + b2 (x1' - x2') = a1 sin(wt)
m2 x2'' + F3 - c2 (x1 - x2) - b2 (x1' - x2') = a2 sin(wt)
F3 = 0 for x2 <= B;  c3 (x2 - B) ("offset") or c3 x2 ("literal") for x2 > B
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from vibro.errors import VibroError
from vibro.models import (
    MJCF_DIR,
    ModelOptions,
    add_deadband_spring,
    compile_spec,
    direct_solref,
    load_spec,
    solver_params,
    write_obstacle,
)
from vibro.params import OBSTACLE_FORCES, VibroImpactParams
from vibro.systems.base import Surface

MODEL_FILE = MJCF_DIR / "vibro_impact.xml"
# names the driver relies on in any vibro-impact MJCF (bundled or --model)
REQUIRED_NAMES = {
    "joint": ("x1", "x2"),
    "actuator": ("F1", "F2"),
    "geom": ("impactor", "wall"),
    "body": ("m1", "m2", "wall"),
    "tendon": ("coupling",),
}


@dataclass(frozen=True)
class VibroImpact:
    """The vibro-impact system with its parameters and obstacle force form."""

    params: VibroImpactParams = field(default_factory=VibroImpactParams)
    obstacle_force: str = "offset"

    name = "vibro-impact"
    state_labels = ("x1", "x1'", "x2", "x2'")
    forcing_actuators = ("F1", "F2")
    # Euler at 2.5e-5 s around impacts, RK4 at 3e-3 s in free flight: at 1e-4 the LLE of orbits
    # with a grazing impact (omega ~ 6) depends on the step (-0.13 at 1e-4, +0.72 at 9.7e-5 1/s);
    # from 2.5e-5 down it is negative, as in the exact solution (docs/contact-vs-penalty.md).
    # RK4 at 3e-3 is stable through the contact (sqrt((c3 + c2) / m2) h = 2.1 < 2.8), so a coarse
    # window's undone tail never blows up (at 5e-3 it does, with MuJoCo warnings); it moves period-1
    # section points by ~2e-6 m from the exact ones, within the declared section error (2.3e-5 m)
    mujoco_stepping = (2.5e-5, 3e-3)

    def __post_init__(self) -> None:
        if self.obstacle_force not in OBSTACLE_FORCES:
            raise VibroError(
                f"obstacle-force: unknown {self.obstacle_force!r}; accepted: {', '.join(OBSTACLE_FORCES)}"
            )

    @property
    def surfaces(self) -> tuple[Surface, ...]:
        return (Surface((0.0, 0.0, 1.0, 0.0), self.params.B, "obstacle"),)

    @property
    def _offset(self) -> float:
        return self.params.B if self.obstacle_force == "offset" else 0.0

    # -- reference -----------------------------------------------------------------
    def generators(self, omega: float) -> np.ndarray:
        """(2, 7, 7): free flight, then contact."""
        p = self.params
        out = np.zeros((2, 7, 7))
        for region, k3 in enumerate((0.0, p.c3)):
            g = out[region]
            g[0, 1] = 1.0
            g[1, :] = np.array([-(p.c1 + p.c2), -(p.b1 + p.b2), p.c2, p.b2, p.a1, 0, 0]) / p.m1
            g[2, 3] = 1.0
            g[3, :] = np.array([p.c2, p.b2, -(p.c2 + k3), -p.b2, p.a2, 0, k3 * self._offset]) / p.m2
            g[4, 5], g[5, 4] = omega, -omega
        return out

    def impact_force(self, state: np.ndarray) -> np.ndarray:
        x2 = state[..., 2]
        return np.where(x2 > self.params.B, self.params.c3 * (x2 - self._offset), 0.0)

    def impact_gap(self, state: np.ndarray) -> np.ndarray:
        """Distance B - x2 to the obstacle for states (..., 4), m (< 0 in contact)."""
        return self.params.B - state[..., 2]

    def runaway_limits(self) -> tuple[float, float]:
        return 1e3, 1e5

    # -- MuJoCo ----------------------------------------------------------------------
    def build_model(self, options: ModelOptions, path: Path | str | None = None) -> mujoco.MjModel:
        if self.obstacle_force != "offset":
            raise VibroError(
                "obstacle-force: MuJoCo's obstacle is c3 (x2 - B); 'literal' needs --engine reference"
            )
        spec = load_spec(path or MODEL_FILE, REQUIRED_NAMES)
        self._write(spec, options)
        return compile_spec(spec, options)

    def mujoco_impact_force(
        self, options: ModelOptions, step_start: np.ndarray, qfrc_constraint: np.ndarray
    ) -> np.ndarray:
        if options.obstacle == "spring":  # the tendon spring's own law, at the step's start
            return self.impact_force(step_start)
        return -qfrc_constraint[..., 1]

    def _write(self, spec: mujoco.MjSpec, options: ModelOptions) -> None:
        """Write the physical parameters and the obstacle variant into the spec."""
        p = self.params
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

        solref = direct_solref(p.c3, 1.0 / p.m2, options)
        write_obstacle(spec, ("impactor", "wall"), options, solref)

        if options.obstacle == "limit":
            x2.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            x2.range = [-1e3, p.B]
            x2.solref_limit, x2.solimp_limit = solver_params(options, solref)
            x2.margin = 0.0
        elif options.obstacle == "spring":
            # dead-band spring: no force for x2 in [-1000, B], c3 (x2 - B) beyond B
            add_deadband_spring(spec, "obstacle_spring", {"x2": 1.0}, p.c3, (-1e3, p.B))
