"""The seed's quarter car, with its asymmetric damper and an optional bump stop, as a ``System``.

m1 z1'' + c1 z1 + c2 (z1 - z2) + b (z1' - z2') + F3 = c1 a sin(wt)
m2 z2'' + c2 (z2 - z1) + b (z2' - z1') - F3 = 0
b = b_rebound for (z2 - z1)' > 0 (extension), b_compression otherwise
F3 = bump_stiffness (z1 - z2 - clearance) for z1 - z2 > clearance, else 0

State s = (z1, z1', z2, z2') in m and m/s, measured from static equilibrium. The
road z0 = a sin(wt) enters as the force c1 z0 on m1 (the tyre is undamped, so this
is the same as moving the tyre's base). Both switches, the damper's at zero
suspension velocity and the bump stop's at the clearance, leave the vector field
continuous: the saltation matrices are the identity.
"""

from __future__ import annotations

import math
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
from vibro.params import QuarterCarParams
from vibro.systems.base import Surface

MODEL_FILE = MJCF_DIR / "quarter_car.xml"
# names the driver relies on in any quarter-car MJCF (bundled or --model)
REQUIRED_NAMES = {
    "joint": ("z1", "z2"),
    "actuator": ("road", "damper_rebound", "damper_compression"),
    "geom": ("pad", "bumper"),
    "body": ("m1", "m2"),
    "tendon": ("suspension",),
}
SUSPENSION = {"z1": -1.0, "z2": 1.0}  # the suspension tendon z2 - z1: > 0 extension
DAMPER_FORCE_BOUND = 1e9  # N: the one-sided force limits' open end


def speed_to_omega(speed: float | np.ndarray, wavelength: float) -> float | np.ndarray:
    """Road excitation frequency omega = 2 pi v / L, rad/s, for speed v (m/s) over wavelength L (m).

    Accepts a scalar or an array of speeds; raises VibroError for v <= 0 or L <= 0.
    """
    v = np.asarray(speed, dtype=float)
    if not (math.isfinite(wavelength) and wavelength > 0):
        raise VibroError(f"L: the road wavelength must be a finite number > 0 m, got {wavelength}")
    if not (np.isfinite(v).all() and (v > 0).all()):
        bad = v[~(np.isfinite(v) & (v > 0))].ravel()[0]
        raise VibroError(f"speed: must be a finite number > 0 m/s, got {bad:g}")
    omega = 2.0 * np.pi * v / wavelength
    return float(omega) if omega.ndim == 0 else omega


def omega_to_speed(omega: float | np.ndarray, wavelength: float) -> float | np.ndarray:
    """Vehicle speed v = omega L / (2 pi), m/s, for omega in rad/s and wavelength L in m."""
    return np.asarray(omega, dtype=float) * wavelength / (2.0 * np.pi)


@dataclass(frozen=True)
class QuarterCar:
    """The quarter car with its parameters; the bump stop is on when ``params.bump_stiffness > 0``."""

    params: QuarterCarParams = field(default_factory=QuarterCarParams)

    name = "quarter-car"
    state_labels = ("z1", "z1'", "z2", "z2'")
    forcing_actuators = ("road",)

    @property
    def has_bump_stop(self) -> bool:
        return self.params.bump_stiffness > 0

    @property
    def surfaces(self) -> tuple[Surface, ...]:
        """The damper's switch (bit 0: rebound), then the bump stop's (bit 1: in contact), if any."""
        damper = Surface((0.0, -1.0, 0.0, 1.0), 0.0, "damper rebound")
        if not self.has_bump_stop:
            return (damper,)
        return damper, Surface((1.0, 0.0, -1.0, 0.0), self.params.clearance, "bump stop")

    # -- reference -----------------------------------------------------------------
    def generators(self, omega: float) -> np.ndarray:
        """(2 or 4, 7, 7): region bit 0 selects the rebound damper, bit 1 the bump-stop contact."""
        p = self.params
        out = np.zeros((2 ** len(self.surfaces), 7, 7))
        for region, g in enumerate(out):
            b = p.b_rebound if region & 1 else p.b_compression
            k3 = p.bump_stiffness if region & 2 else 0.0
            # suspension force on m2 (minus it on m1), as rows over (z1, z1', z2, z2', sin, cos, 1)
            k = p.c2 + k3
            spring = np.array([k, b, -k, -b, 0.0, 0.0, -k3 * p.clearance])
            g[0, 1] = 1.0
            g[1] = -spring / p.m1
            g[1, 0] = (-p.c1 - p.c2 - k3) / p.m1  # the tyre and suspension forces summed, then / m1
            g[1, 4] = p.c1 * p.a / p.m1
            g[2, 3] = 1.0
            g[3] = spring / p.m2
            g[4, 5], g[5, 4] = omega, -omega
        return out

    def impact_force(self, state: np.ndarray) -> np.ndarray:
        """Bump-stop force F3 >= 0 (N) for states (..., 4); zeros without a bump stop."""
        compression = state[..., 0] - state[..., 2] - self.params.clearance
        return self.params.bump_stiffness * np.clip(compression, 0.0, None)

    def impact_gap(self, state: np.ndarray) -> np.ndarray:
        """Travel left before the bump stop, clearance - (z1 - z2), m (< 0 in contact; inf: none)."""
        if not self.has_bump_stop:
            return np.full(np.shape(state)[:-1], np.inf)
        return self.params.clearance - (state[..., 0] - state[..., 2])

    def damper_force(self, state: np.ndarray) -> np.ndarray:
        """Damper force on m2 (N) for states (..., 4): -b (z2' - z1'), b by the sign of (z2 - z1)'."""
        rate = state[..., 3] - state[..., 1]
        return -np.where(rate > 0, self.params.b_rebound, self.params.b_compression) * rate

    def runaway_limits(self) -> tuple[float, float]:
        return 1e2, 1e4

    # -- MuJoCo ----------------------------------------------------------------------
    def build_model(self, options: ModelOptions, path: Path | str | None = None) -> mujoco.MjModel:
        spec = load_spec(path or MODEL_FILE, REQUIRED_NAMES)
        self._write(spec, options)
        return compile_spec(spec, options)

    mujoco_stepping = (1e-4, None)  # Euler at 1e-4 s: within 3.1e-6 m of the exact orbit at 20 m/s

    def mujoco_impact_force(
        self, options: ModelOptions, step_start: np.ndarray, qfrc_constraint: np.ndarray
    ) -> np.ndarray:
        if options.obstacle == "spring":  # the tendon spring's own law, at the step's start
            return self.impact_force(step_start)
        return qfrc_constraint[..., 1]  # the bump stop pushes m2 up (+z)

    def _write(self, spec: mujoco.MjSpec, options: ModelOptions) -> None:
        """Write the physical parameters and the bump-stop variant into the spec."""
        p = self.params
        spec.body("m1").mass = p.m1
        spec.body("m2").mass = p.m2
        z1, z2, suspension = spec.joint("z1"), spec.joint("z2"), spec.tendon("suspension")
        z1.stiffness[0], z1.damping[0], z1.springref = p.c1, 0.0, 0.0
        z2.stiffness[0], z2.damping[0] = 0.0, 0.0
        suspension.stiffness[0], suspension.damping[0] = p.c2, 0.0
        suspension.springlength = [0.0, 0.0]
        spec.actuator("road").gear[0] = p.c1 * p.a
        for name, kv, forcerange in (
            ("damper_rebound", p.b_rebound, (-DAMPER_FORCE_BOUND, 0.0)),
            ("damper_compression", p.b_compression, (0.0, DAMPER_FORCE_BOUND)),
        ):
            damper = spec.actuator(name)
            damper.gainprm[0], damper.biasprm[2] = kv, -kv
            damper.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            damper.forcerange = list(forcerange)

        # the bumper touches the pad when z1 - z2 = clearance
        pad, bumper = spec.geom("pad"), spec.geom("bumper")
        pad_top = spec.body("m1").pos[2] + pad.pos[2] + pad.size[2]
        bumper.pos[2] = pad_top + p.clearance + bumper.size[0] - spec.body("m2").pos[2]
        solref = direct_solref(p.bump_stiffness, 1.0 / p.m1 + 1.0 / p.m2, options)
        write_obstacle(spec, ("pad", "bumper"), options, solref, enabled=self.has_bump_stop)
        if not self.has_bump_stop:
            return
        if options.obstacle == "limit":
            suspension.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            suspension.range = [-p.clearance, 1e3]
            suspension.solref_limit, suspension.solimp_limit = solver_params(options, solref)
            suspension.margin = 0.0
        elif options.obstacle == "spring":
            # dead-band spring: no force for z2 - z1 in [-clearance, 1000]
            add_deadband_spring(spec, "bump_spring", SUSPENSION, p.bump_stiffness, (-p.clearance, 1e3))
