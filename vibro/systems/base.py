"""What an engine needs to know about a system: the ``System`` protocol.

A system is a 2-DOF mechanism with state s = (q1, q1', q2, q2') (SI units),
harmonically forced at omega, and piecewise linear: switching surfaces
n . s = offset split the state space into regions, each with its own linear
vector field. The reference engine solves it exactly from ``generators``; the
MuJoCo engine steps the MJCF model from ``build_model``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import mujoco
import numpy as np

from vibro.models import ModelOptions


@dataclass(frozen=True)
class Surface:
    """A switching surface normal . s = offset; its bit in the region index is 1 beyond it."""

    normal: tuple[float, float, float, float]
    offset: float
    name: str = ""


class System(Protocol):
    """A piecewise-linear, harmonically forced 2-DOF system, with its MJCF model."""

    name: str
    state_labels: tuple[str, str, str, str]
    surfaces: tuple[Surface, ...]
    # MuJoCo's default (dt, coarse dt or None) for this system, s: the stepping its sweeps trust
    mujoco_stepping: tuple[float, float | None]

    def generators(self, omega: float) -> np.ndarray:
        """(2**len(surfaces), 7, 7) generators G of z' = G z, z = (s, sin wt, cos wt, 1).

        Region r has bit j set when surface j's function is positive.
        """
        ...

    def impact_force(self, state: np.ndarray) -> np.ndarray:
        """Force of the impact element (obstacle, bump stop) for states (..., 4), N, >= 0."""
        ...

    def build_model(self, options: ModelOptions, path: Path | str | None = None) -> mujoco.MjModel:
        """The MJCF model with this system's parameters and ``options`` written into it.

        Its qpos and qvel are (q1, q2) and (q1', q2'); the actuators named in
        ``forcing_actuators`` apply gear * sin(wt).
        """
        ...

    @property
    def forcing_actuators(self) -> tuple[str, ...]: ...

    def mujoco_impact_force(
        self, options: ModelOptions, step_start: np.ndarray, qfrc_constraint: np.ndarray
    ) -> np.ndarray:
        """(m, s) impact force of s MuJoCo steps, from the states at their starts (m, s, 4) and
        their qfrc_constraint (m, s, nv), which mj_step computes at the step's start."""
        ...

    def impact_gap(self, state: np.ndarray) -> np.ndarray:
        """Distance to the impact surface for states (..., 4), m, < 0 in contact (inf: none).

        The MuJoCo engine's impact-refined stepping integrates at its fine dt wherever it is small.
        """
        ...

    def runaway_limits(self) -> tuple[float, float]:
        """(position m, velocity m/s) beyond which a run counts as diverged."""
        ...


def free_rate(system: System) -> float:
    """The fastest rate of the impact-free (region 0) dynamics, max |eigenvalue|, 1/s."""
    return float(np.abs(np.linalg.eigvals(system.generators(1.0)[0, :4, :4])).max())


def state_scale(system: System) -> np.ndarray:
    """(4,) typical magnitudes of (q1, q1', q2, q2'), m and m/s: tolerances scale with them.

    The length is the largest static deflection under the forcing amplitudes (the paper's
    oscillator: 0.029 m, the quarter car: its road amplitude), or the largest switching
    offset if the system is unforced; velocities are that length times ``free_rate``.
    """
    g = system.generators(1.0)[0]
    static = np.linalg.lstsq(g[:4, :4], -g[:4, 4] - g[:4, 6], rcond=None)[0]
    length = float(np.abs(static[0::2]).max())
    if not length > 0:
        length = max((abs(s.offset) for s in system.surfaces), default=1.0) or 1.0
    return np.array([length, length * free_rate(system)] * 2)
