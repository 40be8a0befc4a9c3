"""The penalty-spring ODE of the seed, solved exactly region by region.

In each region (free flight x2 <= B, contact x2 > B) the system is linear with
sinusoidal forcing. Augmenting the state with (sin wt, cos wt, 1) makes it
homogeneous, z' = G z with a constant 7 x 7 generator G, so

    z(t + s) = Re(V exp(L s) V^-1) z(t),      G = V diag(L) V^-1,

is exact for any s. The switch x2 = B is located as an event by safeguarded
Newton on that closed form; steps inside a region only bound the spacing of
the event checks (at most one extremum of x2 per step), never the accuracy.

The tangent (variational) flow uses the same propagator on (dx, 0, 0, 0); at a
switch it is mapped by the saltation matrix S = I + (f+ - f-) n^T / (n^T f-),
n = grad(x2 - B), which is the identity for the continuous "offset" force.
"""

from __future__ import annotations

import numpy as np

from vibro.engines.base import Segment, failure_mask, period
from vibro.errors import VibroError
from vibro.params import OBSTACLE_FORCES, VibroImpactParams

FREE, CONTACT = 0, 1
# phase advanced per check step, rad, at the region's fastest rate
DEFAULT_RESOLUTION = 0.1
POSITION_LIMIT = 1e3  # m
VELOCITY_LIMIT = 1e5  # m/s


class ReferenceEngine:
    """Exact piecewise-linear solution for n excitation frequencies.

    Args:
      params: the physical parameters.
      omega: (n,) excitation frequencies, rad/s.
      obstacle_force: "offset" for c3 (x2 - B), "literal" for c3 x2 as printed.
      resolution: phase per event-check step, rad; smaller only adds checks.
    """

    name = "reference"

    def __init__(
        self,
        params: VibroImpactParams,
        omega: np.ndarray,
        *,
        obstacle_force: str = "offset",
        resolution: float = DEFAULT_RESOLUTION,
    ) -> None:
        if obstacle_force not in OBSTACLE_FORCES:
            raise VibroError(
                f"obstacle_force: unknown {obstacle_force!r}; accepted: {', '.join(OBSTACLE_FORCES)}"
            )
        if not 0 < resolution <= 0.5:
            raise VibroError(f"resolution: must be in (0, 0.5] rad, got {resolution}")
        self.params = params
        self.omega = np.atleast_1d(np.asarray(omega, dtype=float))
        self.obstacle_force = obstacle_force
        self.generator = np.stack(
            [[self._generator(w, region) for region in (FREE, CONTACT)] for w in self.omega]
        )  # (n, 2, 7, 7)
        self.eigval, self.eigvec = np.linalg.eig(self.generator)
        cond = np.linalg.cond(self.eigvec)
        if not np.all(cond < 1e10):
            i = int(np.argmax(cond))
            raise VibroError(
                f"omega={self.omega[i]:g}: the forcing is resonant with an undamped mode; "
                "the exact solution is not diagonalisable (add damping or change omega)"
            )
        self.eigvec_inv = np.linalg.inv(self.eigvec)
        self.resolution = resolution
        self.step = resolution / np.abs(self.eigval).max(axis=-1)  # (n, 2) s

    def with_omega(self, omega: np.ndarray) -> ReferenceEngine:
        """The same engine and settings for other frequencies (n',)."""
        return ReferenceEngine(
            self.params, omega, obstacle_force=self.obstacle_force, resolution=self.resolution
        )

    # -- model ---------------------------------------------------------------------------
    def _generator(self, omega: float, region: int) -> np.ndarray:
        p = self.params
        k3 = p.c3 if region == CONTACT else 0.0
        offset = p.B if self.obstacle_force == "offset" else 0.0
        g = np.zeros((7, 7))
        g[0, 1] = 1.0
        g[1, :] = [-(p.c1 + p.c2), -(p.b1 + p.b2), p.c2, p.b2, p.a1, 0.0, 0.0]
        g[1] /= p.m1
        g[2, 3] = 1.0
        g[3, :] = [p.c2, p.b2, -(p.c2 + k3), -p.b2, p.a2, 0.0, k3 * offset]
        g[3] /= p.m2
        g[4, 5], g[5, 4] = omega, -omega
        return g

    def obstacle_force_of(self, x2: np.ndarray) -> np.ndarray:
        """Obstacle force on m2 (N, >= 0 when pushing back) for positions x2 (m)."""
        p = self.params
        offset = p.B if self.obstacle_force == "offset" else 0.0
        return np.where(x2 > p.B, p.c3 * (x2 - offset), 0.0)

    # -- stepping interface --------------------------------------------------------------
    def advance(
        self, state: np.ndarray, q0: np.ndarray, nq: int | np.ndarray, *, samples: int = 1
    ) -> Segment:
        """Advance from t = q0 T/4 by nq quarter periods; see ``Engine.advance``."""
        segment, _ = self._run(state, q0, nq, samples, tangent=None)
        return segment

    def advance_tangent(
        self, state: np.ndarray, q0: np.ndarray, nq: int | np.ndarray, tangent: np.ndarray
    ) -> tuple[Segment, np.ndarray]:
        """As ``advance`` with one sample, also carrying tangent vectors (n, 4) along."""
        return self._run(state, q0, nq, 1, tangent=tangent)

    # -- integration ---------------------------------------------------------------------
    def _run(self, state, q0, nq, samples, tangent):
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
        region = np.where(state[:, 2] > self.params.B, CONTACT, FREE)
        out = np.full((n, samples, 4), np.nan)
        done = np.zeros(n, dtype=int)  # samples recorded per simulation
        failed = ~np.isfinite(state).all(axis=1)
        reason = np.where(failed, "non-finite initial state", "").astype(object)
        rows = np.arange(n)
        B = self.params.B
        while True:
            act = rows[(done < samples) & ~failed]
            if act.size == 0:
                break
            reg = region[act]
            target = targets[act, done[act]]
            tau = np.minimum(self.step[act, reg], target - t[act])
            z_old = z[act]
            z_new = self._flow(act, reg, z_old, tau)
            g_new = z_new[:, 2, 0] - B
            v_old, v_new = z_old[:, 3, 0], z_new[:, 3, 0]
            free = reg == FREE
            suspect = np.where(
                free, (g_new > 0) | ((v_old > 0) & (v_new < 0)), (g_new <= 0) | ((v_old < 0) & (v_new > 0))
            )
            for j in np.flatnonzero(suspect):
                i = act[j]
                s = self._event_time(i, region[i], z_old[j, :, 0], tau[j])
                if s is None:
                    continue
                z_new[j] = self._flow(np.array([i]), np.array([region[i]]), z_old[j][None], np.array([s]))[0]
                if tangent is not None:
                    z_new[j, :4, 1] = self._saltation(i, region[i], z_new[j, :, 0]) @ z_new[j, :4, 1]
                region[i] = 1 - region[i]
                tau[j] = s
            reached = tau >= target - t[act]
            t[act] = np.where(reached, target, t[act] + tau)
            z[act] = z_new
            hit = act[reached]
            if hit.size:
                w = self.omega[hit] * t[hit]
                z[hit, 4, 0], z[hit, 5, 0] = np.sin(w), np.cos(w)  # no phase drift
                out[hit, done[hit]] = z[hit, :4, 0]
                done[hit] += 1
            bad = failure_mask(
                z_new[:, :4, :1].transpose(0, 2, 1),
                position_limit=POSITION_LIMIT,
                velocity_limit=VELOCITY_LIMIT,
            )
            if bad.any():
                failed[act[bad]] = True
                reason[act[bad]] = "diverged: non-finite or runaway state"
        out[failed] = np.nan
        seg = Segment(
            t=targets,
            state=out,
            force=self.obstacle_force_of(out[..., 2]),
            failed=failed,
            reason=reason.astype(str),
        )
        return seg, (z[:, :4, 1] if tangent is not None else None)

    def _flow(self, idx, reg, z, tau):
        """z (m, 7, k) advanced by tau (m,) s in regions reg (m,) of simulations idx."""
        coef = np.einsum("mij,mjk->mik", self.eigvec_inv[idx, reg], z.astype(complex))
        coef *= np.exp(self.eigval[idx, reg] * tau[:, None])[:, :, None]
        return np.einsum("mij,mjk->mik", self.eigvec[idx, reg], coef).real

    def _event_time(self, i: int, reg: int, z0: np.ndarray, tau: float) -> float | None:
        """First time s in (0, tau] at which x2 crosses B leaving region reg, or None."""
        lam, vec = self.eigval[i, reg], self.eigvec[i, reg]
        coef = self.eigvec_inv[i, reg] @ z0
        sign = 1.0 if reg == FREE else -1.0  # sign * (x2 - B) > 0 means leaving

        def g(s: float) -> tuple[float, float]:
            e = np.exp(lam * s) * coef
            return sign * ((vec[2] @ e).real - self.params.B), sign * (vec[3] @ e).real

        def falling(s: float) -> tuple[float, float]:  # > 0 once x2 turns back
            e = np.exp(lam * s) * coef
            return -sign * (vec[3] @ e).real, -sign * (vec[3] @ (lam * e)).real

        g_end, _ = g(tau)
        if g_end > 0:
            return _root(g, 0.0, tau)
        # both ends inside: leaving happens only around an extremum of x2 inside the step
        _, slope0 = g(0.0)
        _, slope1 = g(tau)
        if not (slope0 > 0 > slope1):
            return None
        s_peak = _root(falling, 0.0, tau)
        if g(s_peak)[0] <= 0:
            return None
        return _root(g, 0.0, s_peak)

    def _saltation(self, i: int, reg: int, z: np.ndarray) -> np.ndarray:
        """4 x 4 saltation matrix for leaving region reg at augmented state z (7,)."""
        f_minus = self.generator[i, reg] @ z
        f_plus = self.generator[i, 1 - reg] @ z
        s = np.eye(4)
        s[:, 2] += (f_plus[:4] - f_minus[:4]) / f_minus[2]
        return s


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
