"""What an engine needs to know about a system: the ``System`` protocol.

A system is an N-DOF mechanism with state s = (q1, q1', ..., qN, qN') (SI units),
harmonically forced at omega, and piecewise linear: switching surfaces
n . s = offset split the state space into regions, each with its own linear
vector field. The reference engine solves it exactly from ``generators``; the
MuJoCo engine steps the MJCF model ``vibro.engines.mujoco.mjcf`` builds of it. vibro's one
implementation is ``vibro.systems.oscillator.ImpactOscillator``, built from a system file.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Surface:
    """A switching surface normal . s = offset; its bit in the region index is 1 beyond it."""

    normal: tuple[float, float, float, float]
    offset: float
    name: str = ""


class System(Protocol):
    """A piecewise-linear, harmonically forced N-DOF system.

    dim: the state dimension 2N; state_labels: (2N,) names; plotted: the state index the
    bifurcation diagrams draw; coordinates: (N,) the masses' coordinate names.
    """

    name: str
    dim: int
    coordinates: tuple[str, ...]
    state_labels: tuple[str, ...]
    plotted: int
    surfaces: tuple[Surface, ...]
    # the index in surfaces of each stop's contact, a surface over the positions: its gap is
    # offset - normal . s, m, and impact_gap the least of them
    stop_surfaces: tuple[int, ...]
    # base wavelength, m, for speeds v = omega L / (2 pi); None without one
    wavelength: float | None

    def generators(self, omega: float) -> np.ndarray:
        """(2**len(surfaces), dim + 3, dim + 3) generators G of z' = G z, z = (s, sin wt, cos wt, 1).

        Region r has bit j set when surface j's function is positive.
        """
        ...

    def impact_force(self, state: np.ndarray) -> np.ndarray:
        """Total force of the stops for states (..., dim), N, >= 0 unless a stop is damped."""
        ...

    def impact_gap(self, state: np.ndarray) -> np.ndarray:
        """Distance to the nearest stop for states (..., dim), m, < 0 engaged (inf: none).

        The MuJoCo engine's impact-refined stepping integrates at its fine dt wherever it is small.
        """
        ...

    def runaway_limits(self) -> tuple[float, float]:
        """(position m, velocity m/s) beyond which a run counts as diverged."""
        ...
