"""The stepping interface shared by the engines.

Time is counted in quarter periods of the excitation, q, so t = q T / 4 with
T = 2 pi / omega: the stroboscopic section t_k = (pi/2 + 2 pi k) / omega is q = 1 + 4k,
and every engine can land on it exactly. States are (q1, q1', ..., qN, qN') in m and m/s,
d = 2N components (``System.dim``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from vibro.systems.base import System


@dataclass(frozen=True)
class Segment:
    """States of n simulations sampled evenly over an advance.

    t: (n, s) sample times, s.
    state: (n, s, d) states at t; NaN after a failure.
    force: (n, s) impact force, N, >= 0, of the step that ends at t, evaluated at that
      step's start (as a stepping engine applies it); an exact engine, whose step is 0,
      gives the force at t.
    failed: (n,) True where the run diverged or the engine reported an error.
    reason: (n,) why it failed, '' where it did not.
    """

    t: np.ndarray
    state: np.ndarray
    force: np.ndarray
    failed: np.ndarray
    reason: np.ndarray

    @property
    def last(self) -> np.ndarray:
        """(n, d) final states."""
        return self.state[:, -1]


class Engine(Protocol):
    """n simulations of one system, one excitation frequency each.

    name: the engine's registry name.
    system: the simulated system.
    omega: (n,) rad/s.
    dt: (n,) timestep of each simulation, s; NaN for an exact engine.
    lyapunov_methods: the LLE methods it supports (``vibro.dynamics.lyapunov``), the default first.
    section_tolerance: (n, d) the engine's own error bound on a section point, per state
      component (m, m/s): two points closer than this are one state as far as this engine can
      tell, so a period or a bifurcation below it is not reported as dynamics.
    uniform_steps: every simulation at one frequency takes the same steps from any state (an
      exact engine has none), so copies of a state differ by the dynamics alone: what finite
      differences across copies need (``vibro.orbits.shooting.fd_monodromy``).
    """

    name: str
    system: System
    omega: np.ndarray
    dt: np.ndarray
    lyapunov_methods: tuple[str, ...]
    section_tolerance: np.ndarray
    uniform_steps: bool

    def advance(
        self,
        state: np.ndarray,
        q0: np.ndarray,
        nq: int | np.ndarray,
        *,
        samples: int = 1,
        active: np.ndarray | None = None,
    ) -> Segment:
        """Advance each state from t = q0 T / 4 by nq quarter periods.

        Args:
          state: (n, d) initial states.
          q0: (n,) integer start times in quarter periods.
          nq: quarter periods to advance, an int or one per simulation (n,).
          samples: evenly spaced samples to return over (t0, t1], t1 included.
          active: (n,) bool, or None for all; inactive simulations do not move
            (their samples repeat the initial state).
        """
        ...

    def with_omega(self, omega: np.ndarray) -> Engine:
        """The same engine and settings for other frequencies (n',)."""
        ...

    def twins(self) -> Engine:
        """Each frequency twice, (2n,): simulation n + i is the twin of i and takes the same steps."""
        ...


class TangentEngine(Engine, Protocol):
    """An engine that also carries tangent (variational) vectors: ``"tangent" in lyapunov_methods``."""

    def advance_tangent(
        self,
        state: np.ndarray,
        q0: np.ndarray,
        nq: int | np.ndarray,
        tangent: np.ndarray,
        *,
        active: np.ndarray | None = None,
    ) -> tuple[Segment, np.ndarray]:
        """As ``advance`` with one sample, also mapping tangent vectors (n, d) by the flow's Jacobian."""
        ...


def period(omega: np.ndarray) -> np.ndarray:
    """(n,) excitation periods 2 pi / omega, s."""
    return 2.0 * np.pi / np.asarray(omega, dtype=float)


def failure_mask(state: np.ndarray, *, position_limit: float, velocity_limit: float) -> np.ndarray:
    """(n,) True where any sample of (n, s, d) states is NaN or past the runaway limits."""
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(state).all(axis=-1)
        bad |= (np.abs(state[..., 0::2]) > position_limit).any(axis=-1)
        bad |= (np.abs(state[..., 1::2]) > velocity_limit).any(axis=-1)
    return bad.reshape(state.shape[0], -1).any(axis=1)
