"""Piecewise-linear systems (the seed's penalty-spring ODE), solved exactly region by region.

In each region (for the vibro-impact oscillator: free flight x2 <= B, contact
x2 > B) the system is linear with sinusoidal forcing. Augmenting the state with (sin wt, cos wt, 1) makes it
homogeneous, z' = G z with a constant (2N + 3) x (2N + 3) generator G, so

    z(t + s) = Re(V exp(L s) V^-1) z(t),      G = V diag(L) V^-1,

is exact for any s. Each surface function g(s) = +-(n . x(s) - offset) is then a
sum of modes, Re sum_k c_k exp(lam_k s). An interval is crossed in one step when a
rigorous bound (samples, slopes and the modes' bounds on |g''| and |g'''|) proves
g <= 0 on all of it (touching is not leaving); where it proves exactly one
transversal crossing, the switch is located by safeguarded Halley iterations on
the closed form. Only what the bound cannot decide (near-grazing) is checked step
by step, at most ``resolution`` rad of the fastest mode per step (at most one
extremum of g per step), as a plain event search. Steps never limit the accuracy.

Markers are hyperplanes m . x = 0 whose crossings are located as switches are, without changing
the vector field: each doubles the regions with a copy of the system's (``advance_crossings`` reports
every crossing, e.g. of a stop's rate d' = 0: the gap's extrema).

The tangent (variational) flow uses the same propagator on (dx, 0, 0, 0); at a
switch it is mapped by the saltation matrix S = I + (f+ - f-) n^T / (n^T f-),
n the surface normal; it is the identity where the vector field is continuous
(the "offset" obstacle force).

Each simulation is integrated alone by a compiled loop (``vibro.engines._exact``, numba); this
module sets up the regions' eigensystems and surfaces, and assembles the results.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vibro.engines import _exact
from vibro.engines.base import Segment, period
from vibro.errors import VibroError
from vibro.systems.base import System
from vibro.systems.scales import state_scale

# phase advanced per event-check step, rad, at the region's fastest rate
DEFAULT_RESOLUTION = 0.1
# error bound of a section point in units of the state scale: rounding, amplified by the
# eigenvector conditioning, and event location (points move < 1e-8 m when checks are 5x denser)
SECTION_ERROR = 1e-9
# a failed run's reason, indexed by the compiled loop's code (OK, NON_FINITE_START, DIVERGED)
FAILURES = np.array(["", "non-finite initial state", "diverged: non-finite or runaway state"])


@dataclass(frozen=True)
class Crossings:
    """The switching surfaces and markers crossed by n simulations, e crossings in all, each
    simulation's in time order.

    row: (e,) the simulation; surface: (e,) its index in the system's surfaces, then the markers;
    beyond: (e,) True when crossed to the positive side; t: (e,) when, s; state: (e, d) just past
    the crossing, m and m/s.
    """

    row: np.ndarray
    surface: np.ndarray
    beyond: np.ndarray
    t: np.ndarray
    state: np.ndarray


class ReferenceEngine:
    """Exact piecewise-linear solution of a ``System`` for n excitation frequencies.

    Args:
      system: the system (parameters, regions, switching surfaces).
      omega: (n,) excitation frequencies, rad/s.
      resolution: phase per event-check step where the bound cannot decide, rad;
        smaller only adds checks.
      skip_clear: step over intervals proven free of switches; False checks events at
        every resolution step instead (slow, the plain event search, for cross-checks).
      markers: (m, d) normals of hyperplanes through the origin whose crossings are located too,
        the vector field the same on both sides; None for none.
    """

    name = "reference"
    lyapunov_methods = ("tangent", "benettin")
    uniform_steps = True  # exact: no steps (``Engine``)

    def __init__(
        self,
        system: System,
        omega: np.ndarray,
        *,
        resolution: float = DEFAULT_RESOLUTION,
        skip_clear: bool = True,
        markers: np.ndarray | None = None,
    ) -> None:
        if not 0 < resolution <= 0.5:
            raise VibroError(f"resolution: must be in (0, 0.5] rad, got {resolution}")
        self.system = system
        self.omega = np.atleast_1d(np.asarray(omega, dtype=float))
        self.resolution = resolution
        self.skip_clear = skip_clear
        self.dim = d = system.dim  # state dimension 2N; z has d + 3 components
        self.markers = (
            np.zeros((0, d)) if markers is None else np.asarray(markers, dtype=float).reshape(-1, d)
        )
        # each distinct frequency once (a basin map's runs share one): (u, 2**J, d + 3, d + 3)
        distinct, which = np.unique(self.omega, return_inverse=True)
        generator = np.stack([system.generators(w) for w in distinct])
        eigval, eigvec = np.linalg.eig(generator)
        with np.errstate(all="ignore"):
            cond = np.linalg.cond(eigvec)
        if not np.all(cond < 1e10):
            i, r = (
                int(v)
                for v in np.unravel_index(np.nanargmax(np.where(np.isfinite(cond), cond, np.inf)), cond.shape)
            )
            modes = np.linalg.eigvals(generator[i, r, :d, :d])
            rates = np.abs(modes)
            # resonance: a free mode at the forcing's own eigenvalue i omega
            resonant = (
                np.isfinite(modes).all()
                and np.abs(np.abs(modes.imag) - distinct[i]).min() < (1e-6 * distinct[i])
                and np.abs(modes.real).min() < 1e-6 * distinct[i]
            )
            why = (
                "the forcing is resonant with an undamped mode (add damping or change omega)"
                if resonant
                else "the system's values span too many orders of magnitude (rates "
                f"{np.nanmin(rates):.2g} to {np.nanmax(rates):.2g} 1/s, forcing and all); rescale its units"
            )
            raise VibroError(f"omega={distinct[i]:g}: the exact solution is ill-conditioned: {why}")
        # the markers' bits above the surfaces': region r has the dynamics of region r mod 2**J
        copies = 2 ** len(self.markers)
        # (the compiled loop's arrays: contiguous, complex where eig may return real)
        self.generator = np.tile(generator, (1, copies, 1, 1)).astype(float)[which]  # (n, R, d + 3, d + 3)
        self.eigval = np.tile(eigval, (1, copies, 1)).astype(complex)[which]  # (n, R, d + 3)
        eigvec = np.tile(eigvec, (1, copies, 1, 1)).astype(complex)
        self.eigvec, self.eigvec_inv = eigvec[which], np.linalg.inv(eigvec)[which]
        self.step = resolution / np.abs(self.eigval).max(axis=-1)  # (n, R) s
        surfaces = np.array([sf.normal for sf in system.surfaces], dtype=float).reshape(-1, d)
        self.normals = np.concatenate([surfaces, self.markers])  # (J + m, d)
        self.offsets = np.concatenate([[sf.offset for sf in system.surfaces], np.zeros(len(self.markers))])
        self.limits = system.runaway_limits()
        self.bits = 1 << np.arange(len(self.offsets), dtype=np.int64)  # (J + m,)
        # surface functions g = sign (n . x - offset), > 0 once the state leaves region r
        sign = np.where(np.arange(self.generator.shape[1])[:, None] & self.bits, -1.0, 1.0)  # (R, J)
        self.surface_offsets = sign * self.offsets  # (R, J) m
        # g(s) = Re sum_k surface_modes[..., k] coef_k exp(eigval_k s) - surface_offsets
        self.surface_modes = np.ascontiguousarray(
            sign[:, :, None] * np.einsum("jd,nrdk->nrjk", self.normals, self.eigvec[:, :, :d])
        )

    @property
    def dt(self) -> np.ndarray:
        """(n,) NaN: the solution is exact, there is no step."""
        return np.full(len(self.omega), np.nan)

    @property
    def section_tolerance(self) -> np.ndarray:
        """(n, d) error bound of a section point, m and m/s (``Engine``)."""
        return np.tile(SECTION_ERROR * state_scale(self.system), (len(self.omega), 1))

    def with_omega(self, omega: np.ndarray) -> ReferenceEngine:
        """The same engine and settings for other frequencies (n',)."""
        return ReferenceEngine(
            self.system, omega, resolution=self.resolution, skip_clear=self.skip_clear, markers=self.markers
        )

    def with_markers(self, markers: np.ndarray) -> ReferenceEngine:
        """The same engine and settings, with the markers (m, d) instead of its own."""
        return ReferenceEngine(
            self.system, self.omega, resolution=self.resolution, skip_clear=self.skip_clear, markers=markers
        )

    def twins(self) -> ReferenceEngine:
        """Each frequency twice, (2n,), for two-trajectory methods (the solution is exact)."""
        return self.with_omega(np.concatenate([self.omega, self.omega]))

    # -- stepping interface --------------------------------------------------------------
    def advance(
        self,
        state: np.ndarray,
        q0: np.ndarray,
        nq: int | np.ndarray,
        *,
        samples: int = 1,
        active: np.ndarray | None = None,
    ) -> Segment:
        """Advance from t = q0 T/4 by nq quarter periods; see ``Engine.advance``."""
        return self._run(state, q0, nq, samples, tangent=None, active=active)[0]

    def advance_crossings(
        self, state: np.ndarray, q0: np.ndarray, nq: int | np.ndarray, *, samples: int = 1
    ) -> tuple[Segment, Crossings]:
        """As ``advance``, also returning every crossing of a switching surface or a marker."""
        segment, _, found = self._run(state, q0, nq, samples, tangent=None, active=None, record=True)
        return segment, Crossings(*found)

    def advance_tangent(
        self,
        state: np.ndarray,
        q0: np.ndarray,
        nq: int | np.ndarray,
        tangent: np.ndarray,
        *,
        active: np.ndarray | None = None,
    ) -> tuple[Segment, np.ndarray]:
        """As ``advance`` with one sample, also carrying tangent vectors (n, d) along.

        Inactive simulations keep their state and tangent.
        """
        return self._run(state, q0, nq, 1, tangent=tangent, active=active)[:2]

    # -- integration ---------------------------------------------------------------------
    def region_of(self, state: np.ndarray) -> np.ndarray:
        """(n,) region index of states (n, d): bit j set beyond surface j."""
        beyond = state @ self.normals.T > self.offsets
        return (beyond * self.bits).sum(axis=-1)

    def _run(self, state, q0, nq, samples, tangent, active, record=False):
        """Advance as ``advance`` by the compiled loop (``vibro.engines._exact.run``). Returns the
        segment, the tangents (n, d) (None without), and with record the crossings' fields
        (``Crossings``), else None."""
        n = len(self.omega)
        d = self.dim
        state = np.asarray(state, dtype=float).reshape(n, d)
        q0 = np.broadcast_to(np.asarray(q0), (n,))
        nq = np.broadcast_to(np.asarray(nq), (n,))
        quarter = period(self.omega) / 4.0
        t0 = q0 * quarter
        targets = t0[:, None] + (quarter * nq)[:, None] * np.arange(1, samples + 1) / samples
        z = np.zeros((n, d + 3, 1 if tangent is None else 2))
        z[:, :d, 0] = state
        z[:, d, 0], z[:, d + 1, 0], z[:, d + 2, 0] = np.sin(self.omega * t0), np.cos(self.omega * t0), 1
        if tangent is not None:
            z[:, :d, 1] = tangent
        active = np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        out, code, *found = _exact.run(
            self.eigval,
            self.eigvec,
            self.eigvec_inv,
            self.generator,
            self.surface_modes,
            self.surface_offsets,
            self.step,
            self.normals,
            self.bits,
            self.omega,
            z,
            t0,
            self.region_of(np.nan_to_num(state)),
            np.ascontiguousarray(targets, dtype=float),
            np.broadcast_to(active, (n,)).copy(),
            self.skip_clear,
            np.array(self.limits, dtype=float),
            record,
        )
        failed = code != _exact.OK
        seg = Segment(
            t=targets,
            state=out,
            force=self.system.impact_force(out),
            failed=failed,
            reason=FAILURES[code],
        )
        return seg, (z[:, :d, 1] if tangent is not None else None), (found if record else None)
