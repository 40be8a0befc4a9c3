"""Piecewise-linear systems (the seed's penalty-spring ODE), solved exactly region by region.

In each region (for the vibro-impact oscillator: free flight x2 <= B, contact
x2 > B) the system is linear with sinusoidal forcing. Augmenting the state with (sin wt, cos wt, 1) makes it
homogeneous, z' = G z with a constant 7 x 7 generator G, so

    z(t + s) = Re(V exp(L s) V^-1) z(t),      G = V diag(L) V^-1,

is exact for any s. A switch (x2 = B) is located as an event by safeguarded
Newton on that closed form; steps inside a region only bound the spacing of
the event checks (at most one extremum of a surface function per step), never
the accuracy.

The tangent (variational) flow uses the same propagator on (dx, 0, 0, 0); at a
switch it is mapped by the saltation matrix S = I + (f+ - f-) n^T / (n^T f-),
n the surface normal; it is the identity where the vector field is continuous
(the "offset" obstacle force).
"""

from __future__ import annotations

import numpy as np

from vibro.engines.base import Segment, failure_mask, period
from vibro.errors import VibroError
from vibro.systems.base import System, state_scale

# phase advanced per check step, rad, at the region's fastest rate
DEFAULT_RESOLUTION = 0.1
# error bound of a section point in units of the state scale: rounding, amplified by the
# eigenvector conditioning, and event location (points move < 1e-8 m when checks are 5x denser)
SECTION_ERROR = 1e-9


class ReferenceEngine:
    """Exact piecewise-linear solution of a ``System`` for n excitation frequencies.

    Args:
      system: the system (parameters, regions, switching surfaces).
      omega: (n,) excitation frequencies, rad/s.
      resolution: phase per event-check step, rad; smaller only adds checks.
    """

    name = "reference"
    lyapunov_methods = ("tangent", "benettin")

    def __init__(self, system: System, omega: np.ndarray, *, resolution: float = DEFAULT_RESOLUTION) -> None:
        if not 0 < resolution <= 0.5:
            raise VibroError(f"resolution: must be in (0, 0.5] rad, got {resolution}")
        self.system = system
        self.omega = np.atleast_1d(np.asarray(omega, dtype=float))
        self.resolution = resolution
        self.generator = np.stack([system.generators(w) for w in self.omega])  # (n, R, 7, 7)
        self.eigval, self.eigvec = np.linalg.eig(self.generator)
        cond = np.linalg.cond(self.eigvec)
        if not np.all(cond < 1e10):
            i = int(np.unravel_index(np.argmax(cond), cond.shape)[0])
            raise VibroError(
                f"omega={self.omega[i]:g}: the forcing is resonant with an undamped mode; "
                "the exact solution is not diagonalisable (add damping or change omega)"
            )
        self.eigvec_inv = np.linalg.inv(self.eigvec)
        self.step = resolution / np.abs(self.eigval).max(axis=-1)  # (n, R) s
        self.normals = np.array([sf.normal for sf in system.surfaces], dtype=float)  # (J, 4)
        self.offsets = np.array([sf.offset for sf in system.surfaces], dtype=float)  # (J,)
        self.limits = system.runaway_limits()

    @property
    def dt(self) -> np.ndarray:
        """(n,) NaN: the solution is exact, there is no step."""
        return np.full(len(self.omega), np.nan)

    @property
    def section_tolerance(self) -> np.ndarray:
        """(n, 4) error bound of a section point, m and m/s (``Engine``)."""
        return np.tile(SECTION_ERROR * state_scale(self.system), (len(self.omega), 1))

    def with_omega(self, omega: np.ndarray) -> ReferenceEngine:
        """The same engine and settings for other frequencies (n',)."""
        return ReferenceEngine(self.system, omega, resolution=self.resolution)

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
        segment, _ = self._run(state, q0, nq, samples, tangent=None, active=active)
        return segment

    def advance_tangent(
        self,
        state: np.ndarray,
        q0: np.ndarray,
        nq: int | np.ndarray,
        tangent: np.ndarray,
        *,
        active: np.ndarray | None = None,
    ) -> tuple[Segment, np.ndarray]:
        """As ``advance`` with one sample, also carrying tangent vectors (n, 4) along."""
        return self._run(state, q0, nq, 1, tangent=tangent, active=active)

    # -- integration ---------------------------------------------------------------------
    def region_of(self, state: np.ndarray) -> np.ndarray:
        """(n,) region index of states (n, 4): bit j set beyond surface j."""
        beyond = state @ self.normals.T > self.offsets
        return (beyond * (1 << np.arange(len(self.offsets)))).sum(axis=-1)

    def _run(self, state, q0, nq, samples, tangent, active):
        n = len(self.omega)
        state = np.asarray(state, dtype=float).reshape(n, 4)
        q0 = np.broadcast_to(np.asarray(q0), (n,))
        nq = np.broadcast_to(np.asarray(nq), (n,))
        quarter = period(self.omega) / 4.0
        t0 = q0 * quarter
        targets = t0[:, None] + (quarter * nq)[:, None] * np.arange(1, samples + 1) / samples
        ncol = 1 if tangent is None else 2
        z = np.zeros((n, 7, ncol))
        z[:, :4, 0] = state
        z[:, 4, 0], z[:, 5, 0], z[:, 6, 0] = np.sin(self.omega * t0), np.cos(self.omega * t0), 1
        if tangent is not None:
            z[:, :4, 1] = tangent
        t = t0.copy()
        region = self.region_of(np.nan_to_num(state))
        out = np.full((n, samples, 4), np.nan)
        done = np.zeros(n, dtype=int)  # samples recorded per simulation
        failed = ~np.isfinite(state).all(axis=1)
        reason = np.where(failed, "non-finite initial state", "").astype(object)
        rows = np.arange(n)
        bits = 1 << np.arange(len(self.offsets))
        idle = np.zeros(n, dtype=bool) if active is None else ~np.asarray(active, dtype=bool)
        out[idle] = state[idle, None]
        while True:
            act = rows[(done < samples) & ~failed & ~idle]
            if act.size == 0:
                break
            reg = region[act]
            target = targets[act, done[act]]
            tau = np.minimum(self.step[act, reg], target - t[act])
            z_old = z[act]
            z_new = self._flow(act, reg, z_old, tau)
            # leaving a region: a surface function changes sign, or turns back inside the step
            sign = np.where(reg[:, None] & bits, -1.0, 1.0)  # (m, J): + where below surface j
            g_new = sign * (z_new[:, :4, 0] @ self.normals.T - self.offsets)
            slope_old = sign * (self._rate(act, reg, z_old) @ self.normals.T)
            slope_new = sign * (self._rate(act, reg, z_new) @ self.normals.T)
            suspect = ((g_new > 0) | ((slope_old > 0) & (slope_new < 0))).any(axis=1)
            for j in np.flatnonzero(suspect):
                i = act[j]
                hit = self._event(i, region[i], z_old[j, :, 0], tau[j])
                if hit is None:
                    continue
                s, surface = hit
                one = np.array([i])
                z_new[j] = self._flow(one, np.array([region[i]]), z_old[j][None], np.array([s]))[0]
                new_region = region[i] ^ bits[surface]
                if tangent is not None:
                    salt = self._saltation(i, region[i], new_region, surface, z_new[j, :, 0])
                    z_new[j, :4, 1] = salt @ z_new[j, :4, 1]
                region[i] = new_region
                tau[j] = s
            reached = tau >= target - t[act]
            t[act] = np.where(reached, target, t[act] + tau)
            z[act] = z_new
            hit_rows = act[reached]
            if hit_rows.size:
                w = self.omega[hit_rows] * t[hit_rows]
                z[hit_rows, 4, 0], z[hit_rows, 5, 0] = np.sin(w), np.cos(w)  # no phase drift
                out[hit_rows, done[hit_rows]] = z[hit_rows, :4, 0]
                done[hit_rows] += 1
            bad = failure_mask(
                z_new[:, :4, :1].transpose(0, 2, 1),
                position_limit=self.limits[0],
                velocity_limit=self.limits[1],
            )
            if bad.any():
                failed[act[bad]] = True
                reason[act[bad]] = "diverged: non-finite or runaway state"
        out[failed] = np.nan
        seg = Segment(
            t=targets,
            state=out,
            force=self.system.impact_force(out),
            failed=failed,
            reason=reason.astype(str),
        )
        return seg, (z[:, :4, 1] if tangent is not None else None)

    def _flow(self, idx, reg, z, tau):
        """z (m, 7, k) advanced by tau (m,) s in regions reg (m,) of simulations idx."""
        coef = np.einsum("mij,mjk->mik", self.eigvec_inv[idx, reg], z.astype(complex))
        coef *= np.exp(self.eigval[idx, reg] * tau[:, None])[:, :, None]
        return np.einsum("mij,mjk->mik", self.eigvec[idx, reg], coef).real

    def _rate(self, idx, reg, z):
        """(m, 4) time derivative of the states in z (m, 7, k)."""
        return np.einsum("mij,mj->mi", self.generator[idx, reg, :4], z[:, :, 0])

    def _event(self, i: int, reg: int, z0: np.ndarray, tau: float) -> tuple[float, int] | None:
        """Earliest (time in (0, tau], surface) at which the state leaves region reg, or None."""
        lam, vec = self.eigval[i, reg], self.eigvec[i, reg]
        coef = self.eigvec_inv[i, reg] @ z0
        best = None
        for j, (normal, offset) in enumerate(zip(self.normals, self.offsets, strict=True)):
            sign = -1.0 if (reg >> j) & 1 else 1.0  # sign * (n . s - offset) > 0: leaving
            row = sign * (normal @ vec[:4])  # (7,) complex

            def g(s: float, row=row, offset=sign * offset) -> tuple[float, float]:
                e = np.exp(lam * s) * coef
                return (row @ e).real - offset, (row @ (lam * e)).real

            def turning(s: float, row=row) -> tuple[float, float]:  # > 0 once g turns back
                e = np.exp(lam * s) * coef
                return -(row @ (lam * e)).real, -(row @ (lam * lam * e)).real

            s = _first_crossing(g, turning, tau)
            if s is not None and (best is None or s < best[0]):
                best = (s, j)
        return best

    def _saltation(self, i: int, reg: int, new_reg: int, surface: int, z: np.ndarray) -> np.ndarray:
        """4 x 4 saltation matrix I + (f+ - f-) n^T / (n . f-) at augmented state z (7,)."""
        f_minus = self.generator[i, reg, :4] @ z
        f_plus = self.generator[i, new_reg, :4] @ z
        normal = self.normals[surface]
        return np.eye(4) + np.outer(f_plus - f_minus, normal) / (normal @ f_minus)


def _first_crossing(g, turning, tau: float) -> float | None:
    """First root in (0, tau] of g (value, slope), g(0) <= 0, with at most one extremum."""
    if g(tau)[0] > 0:
        return _root(g, 0.0, tau)
    # both ends inside: leaving happens only around an extremum inside the step
    if not (g(0.0)[1] > 0 > g(tau)[1]):
        return None
    s_peak = _root(turning, 0.0, tau)
    if g(s_peak)[0] <= 0:
        return None
    return _root(g, 0.0, s_peak)


def _root(fun, a: float, b: float) -> float:
    """Root of fun on [a, b] with fun(a) <= 0 < fun(b): Newton safeguarded by bisection.

    fun returns (value, derivative). Returns a point on the positive side, so the
    state there is already in the new region.
    """
    for _ in range(100):
        mid = 0.5 * (a + b)
        value, slope = fun(mid)
        if value > 0:
            b = mid
        else:
            a = mid
        # a Newton step from the better end, kept only if it stays inside the bracket
        if slope != 0:
            guess = mid - value / slope
            if a < guess < b:
                value_guess, _ = fun(guess)
                if value_guess > 0:
                    b = guess
                else:
                    a = guess
        if b - a <= 4e-16 * max(1.0, abs(b)):
            break
    return b
