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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vibro.engines.base import Segment, failure_mask, period
from vibro.errors import VibroError
from vibro.systems.base import System
from vibro.systems.scales import state_scale

# phase advanced per event-check step, rad, at the region's fastest rate
DEFAULT_RESOLUTION = 0.1
# error bound of a section point in units of the state scale: rounding, amplified by the
# eigenvector conditioning, and event location (points move < 1e-8 m when checks are 5x denser)
SECTION_ERROR = 1e-9
# sub-intervals, each with its own bound, of an interval tried in one step
SUBDIVISIONS = 32
# event-check steps tried first in a region just entered
STEPS_AFTER_SWITCH = 128
# relative rounding allowance of a mode sum evaluated in double precision
ROUNDING = 1e-14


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
        generator = np.stack([system.generators(w) for w in self.omega])  # (n, 2**J, d + 3, d + 3)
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
                and np.abs(np.abs(modes.imag) - self.omega[i]).min() < (1e-6 * self.omega[i])
                and np.abs(modes.real).min() < 1e-6 * self.omega[i]
            )
            why = (
                "the forcing is resonant with an undamped mode (add damping or change omega)"
                if resonant
                else "the system's values span too many orders of magnitude (rates "
                f"{np.nanmin(rates):.2g} to {np.nanmax(rates):.2g} 1/s, forcing and all); rescale its units"
            )
            raise VibroError(f"omega={self.omega[i]:g}: the exact solution is ill-conditioned: {why}")
        # the markers' bits above the surfaces': region r has the dynamics of region r mod 2**J
        copies = 2 ** len(self.markers)
        self.generator = np.tile(generator, (1, copies, 1, 1))  # (n, R, d + 3, d + 3)
        self.eigval, self.eigvec = np.tile(eigval, (1, copies, 1)), np.tile(eigvec, (1, copies, 1, 1))
        self.eigvec_inv = np.linalg.inv(self.eigvec)
        self.step = resolution / np.abs(self.eigval).max(axis=-1)  # (n, R) s
        surfaces = np.array([sf.normal for sf in system.surfaces], dtype=float).reshape(-1, d)
        self.normals = np.concatenate([surfaces, self.markers])  # (J + m, d)
        self.offsets = np.concatenate([[sf.offset for sf in system.surfaces], np.zeros(len(self.markers))])
        self.limits = system.runaway_limits()
        self.bits = 1 << np.arange(len(self.offsets))  # (J + m,)
        # surface functions g = sign (n . x - offset), > 0 once the state leaves region r
        sign = np.where(np.arange(self.generator.shape[1])[:, None] & self.bits, -1.0, 1.0)  # (R, J)
        self.surface_offsets = sign * self.offsets  # (R, J) m
        # g(s) = Re sum_k surface_modes[..., k] coef_k exp(eigval_k s) - surface_offsets
        self.surface_modes = sign[:, :, None] * np.einsum(
            "jd,nrdk->nrjk", self.normals, self.eigvec[:, :, :d]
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
        segment, _ = self._run(state, q0, nq, samples, tangent=None, active=active)
        return segment

    def advance_crossings(
        self, state: np.ndarray, q0: np.ndarray, nq: int | np.ndarray, *, samples: int = 1
    ) -> tuple[Segment, Crossings]:
        """As ``advance``, also returning every crossing of a switching surface or a marker."""
        none = (np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0, dtype=bool), np.zeros(0))
        found = [(*none, np.zeros((0, self.dim)))]
        segment, _ = self._run(state, q0, nq, samples, tangent=None, active=None, crossings=found)
        row, surface, beyond, t, at = (np.concatenate(part) for part in zip(*found, strict=True))
        order = np.argsort(row, kind="stable")  # each simulation's crossings were found in time order
        return segment, Crossings(row[order], surface[order], beyond[order], t[order], at[order])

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
        return self._run(state, q0, nq, 1, tangent=tangent, active=active)

    # -- integration ---------------------------------------------------------------------
    def region_of(self, state: np.ndarray) -> np.ndarray:
        """(n,) region index of states (n, d): bit j set beyond surface j."""
        beyond = state @ self.normals.T > self.offsets
        return (beyond * self.bits).sum(axis=-1)

    def _run(self, state, q0, nq, samples, tangent, active, crossings=None):
        """Advance as ``advance``; with a list ``crossings``, append (rows, surface, beyond, t, state)
        of the crossings of each step taken."""
        n = len(self.omega)
        d = self.dim
        state = np.asarray(state, dtype=float).reshape(n, d)
        q0 = np.broadcast_to(np.asarray(q0), (n,))
        nq = np.broadcast_to(np.asarray(nq), (n,))
        quarter = period(self.omega) / 4.0
        t0 = q0 * quarter
        targets = t0[:, None] + (quarter * nq)[:, None] * np.arange(1, samples + 1) / samples
        ncol = 1 if tangent is None else 2
        z = np.zeros((n, d + 3, ncol))
        z[:, :d, 0] = state
        z[:, d, 0], z[:, d + 1, 0], z[:, d + 2, 0] = np.sin(self.omega * t0), np.cos(self.omega * t0), 1
        if tangent is not None:
            z[:, :d, 1] = tangent
        t = t0.copy()
        span = np.full(n, np.inf)  # longest interval to try next, s
        region = self.region_of(np.nan_to_num(state))
        out = np.full((n, samples, d), np.nan)
        done = np.zeros(n, dtype=int)  # samples recorded per simulation
        failed = ~np.isfinite(state).all(axis=1)
        reason = np.where(failed, "non-finite initial state", "").astype(object)
        rows = np.arange(n)
        idle = np.zeros(n, dtype=bool) if active is None else ~np.asarray(active, dtype=bool)
        out[idle] = state[idle, None]
        while True:
            act = rows[(done < samples) & ~failed & ~idle]
            if act.size == 0:
                break
            reg = region[act]
            # each step goes as far as the last sample (or a switch); the samples it passes are
            # read off its exact solution at once, not stepped to one by one
            target = targets[act, -1]
            limit = span[act] if self.skip_clear else self.step[act, reg]
            tau = np.minimum(limit, target - t[act])
            lam = self.eigval[act, reg]  # (m, d + 3)
            coef = self.eigvec_inv[act, reg] @ z[act]  # (m, d + 3, ncol) modal coefficients
            modes = self.surface_modes[act, reg] * coef[:, None, :, 0]  # (m, J, d + 3)
            advance, surface, span[act] = self._plan(act, reg, lam, modes, tau)
            z_new = (self.eigvec[act, reg] @ (coef * np.exp(lam * advance[:, None])[:, :, None])).real
            hit = np.flatnonzero(surface >= 0)
            if hit.size:
                new_region = reg[hit] ^ self.bits[surface[hit]]
                if tangent is not None:
                    salt = self._saltation(act[hit], reg[hit], new_region, surface[hit], z_new[hit, :, 0])
                    z_new[hit, :d, 1] = np.einsum("mij,mj->mi", salt, z_new[hit, :d, 1])
                region[act[hit]] = new_region
                if crossings is not None:
                    beyond = (new_region & self.bits[surface[hit]]) > 0
                    at = t[act[hit]] + advance[hit]
                    crossings.append((act[hit], surface[hit], beyond, at, z_new[hit, :d, 0].copy()))
            reached = advance >= target - t[act]
            end = np.where(reached, target, t[act] + advance)
            passed = (targets[act] <= end[:, None]).sum(axis=1) - done[act]  # samples in this step
            some = np.flatnonzero(passed > 0)
            if some.size:  # every passed sample of every row at once: (m', d + 3, k) waves
                rows_p, k = act[some], np.arange(passed[some].max())
                index = np.minimum(done[rows_p, None] + k, samples - 1)  # (m', k)
                valid = k < passed[some, None]
                wave = np.exp(
                    lam[some, :, None] * (targets[rows_p[:, None], index] - t[rows_p, None])[:, None]
                )
                states = (self.eigvec[rows_p, reg[some]] @ (coef[some, :, :1] * wave)).real[:, :d]
                out[np.broadcast_to(rows_p[:, None], index.shape)[valid], index[valid]] = states.transpose(
                    0, 2, 1
                )[valid]
                done[rows_p] += passed[some]
            t[act] = end
            z[act] = z_new
            hit_rows = act[reached]
            if hit_rows.size:
                w = self.omega[hit_rows] * t[hit_rows]
                z[hit_rows, d, 0], z[hit_rows, d + 1, 0] = np.sin(w), np.cos(w)  # no phase drift
                out[hit_rows, -1] = z[hit_rows, :d, 0]  # the last sample is the state carried on
                span[hit_rows] = np.inf
            bad = failure_mask(
                z_new[:, :d, :1].transpose(0, 2, 1),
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
        return seg, (z[:, :d, 1] if tangent is not None else None)

    def _plan(self, act, reg, lam, modes, tau):
        """One step of m simulations over at most tau (m,) s from their current states.

        lam: (m, d + 3) eigenvalues, 1/s; modes: (m, J, d + 3) mode weights of the surface functions.
        Returns the time to advance (m,) s, the surface crossed at its end (m,) (-1: none)
        and the longest interval to try next (m,) s.
        """
        m, n_surf = modes.shape[:2]
        offset = self.surface_offsets[reg]  # (m, J)
        parts = SUBDIVISIONS if self.skip_clear else 1
        s = tau[:, None] * (np.arange(parts + 1) / parts)  # (m, K+1) sample times
        h = tau / parts  # (m,) sub-interval length
        wave = _powers(np.exp(lam * h[:, None]), parts)  # (m, K+1, d + 3) exp(lam s) at the samples
        weights = modes.transpose(0, 2, 1)  # (m, d + 3, J)
        g = (wave @ weights).real - offset[:, None, :]  # (m, K+1, J) m
        slope = (wave @ (lam[:, :, None] * weights)).real  # (m, K+1, J) m/s
        rows = np.arange(m)
        if self.skip_clear:
            clear, crossing = _classify(wave, weights, lam, g, slope, offset, h)
            first = np.where(clear.all(axis=1), parts, np.argmin(clear, axis=1))  # (m, J)
            part = first.min(axis=1)  # (m,) first sub-interval not proven clear
            open_ = part < parts
            part = np.minimum(part, parts - 1)
            undecided = first == part[:, None]
            located = open_ & (~undecided | crossing[rows, part]).all(axis=1)
        else:
            open_ = np.ones(m, dtype=bool)
            part = np.zeros(m, dtype=int)
            undecided = np.ones((m, n_surf), dtype=bool)
            located = np.zeros(m, dtype=bool)
        fine = h <= self.step[act, reg] * (1 + 1e-9)
        search = open_ & ~located & fine
        zoom = open_ & ~located & ~fine
        lo, hi = s[rows, part], s[rows, part + 1]
        advance = np.where(open_, np.where(zoom, lo, hi), tau)
        next_span = np.where(zoom, h, np.where(search, tau, np.inf))

        # switch times per (simulation, surface): a located crossing, or the plain event search
        g_start, g_end = g[rows, part], g[rows, part + 1]  # (m, J)
        slope_lo, slope_hi = slope[rows, part], slope[rows, part + 1]
        bracket = (located[:, None] & undecided) | (search[:, None] & (g_end > 0))
        turning = search[:, None] & ~(g_end > 0) & (slope_lo > 0) & (slope_hi < 0)
        lam_pair = np.broadcast_to(lam[:, None], modes.shape)
        start = np.broadcast_to(lo[:, None], (m, n_surf))
        end = np.broadcast_to(hi[:, None], (m, n_surf)).copy()  # upper end of each bracket
        if turning.any():
            # leaving only around the extremum: the root of -g', then g must be > 0 there
            w = -modes[turning] * lam_pair[turning]
            a, b = start[turning], end[turning]
            guess = _secant(a, b, -slope_lo[turning], -slope_hi[turning])
            peak = _root(w, lam_pair[turning], np.zeros(w.shape[0]), a, b, guess)
            terms_peak = modes[turning] * np.exp(lam_pair[turning] * peak[:, None])
            g_end[turning] = terms_peak.sum(axis=-1).real - offset[turning]
            end[turning] = peak
            bracket[turning] = g_end[turning] > 0
        switch = np.full((m, n_surf), np.inf)
        if bracket.any():
            a, b = start[bracket], end[bracket]
            guess = _secant(a, b, g_start[bracket], g_end[bracket])
            switch[bracket] = _root(modes[bracket], lam_pair[bracket], offset[bracket], a, b, guess)
        surface = np.argmin(switch, axis=1)
        first_switch = switch[rows, surface]
        switched = np.isfinite(first_switch)
        advance = np.where(switched, first_switch, advance)
        # a new region starts with the surface just crossed at g = 0: try about one of its fastest cycles
        entered = np.where(switched, reg ^ self.bits[surface], reg)
        next_span = np.where(switched, STEPS_AFTER_SWITCH * self.step[act, entered], next_span)
        return advance, np.where(switched, surface, -1), next_span

    def _saltation(self, i, reg, new_reg, surface, z) -> np.ndarray:
        """Saltation matrices I + (f+ - f-) n^T / (n . f-), (..., d, d), at augmented states z (..., d + 3).

        i, reg, new_reg, surface: simulation, regions before and after, surface crossed (scalars or (...)).
        """
        d = self.dim
        f_minus = np.einsum("...ij,...j->...i", self.generator[i, reg, :d], z)
        f_plus = np.einsum("...ij,...j->...i", self.generator[i, new_reg, :d], z)
        normal = self.normals[surface]
        rate = np.einsum("...i,...i->...", normal, f_minus)[..., None, None]
        return np.eye(d) + (f_plus - f_minus)[..., :, None] * normal[..., None, :] / rate


def _powers(w, count):
    """(m, count + 1, k) powers w**p, p = 0..count, of complex w (m, k), by doubling."""
    out = np.empty((w.shape[0], count + 1, w.shape[1]), dtype=complex)
    out[:, 0] = 1.0
    filled, factor = 1, w
    while filled <= count:
        take = min(filled, count + 1 - filled)
        out[:, filled : filled + take] = out[:, :take] * factor[:, None]
        filled, factor = filled + take, factor * factor
    return out


def _classify(wave, weights, lam, g, slope, offset, h):
    """Which sub-intervals are proven clear (g <= 0), and which hold exactly one crossing, (m, K, J) bool.

    wave: (m, K+1, k) exp(lam s) at the K+1 sample times; weights: (m, k, J) the surface
    functions' mode weights; g, slope: (m, K+1, J) the surface functions (m) and their
    rates (m/s) at the samples; offset: (m, J) m; h: (m,) sub-interval length, s.
    Bounds: |g''| and |g'''| over a sub-interval by the modes' magnitudes at its start
    (grown by exp(Re lam h) where a mode grows); then g <= the smallest of the chord
    and the two one-sided Taylor bounds, and g' >= its own chord and Taylor bounds.
    """
    reach = np.abs(wave)  # (m, K+1, k)
    size = np.abs(weights)  # (m, k, J)
    rate = np.abs(lam)[:, :, None]  # (m, k, 1)
    growth = np.exp(np.maximum(lam.real, 0.0) * h[:, None])[:, :, None]
    g_err = ROUNDING * (reach @ size + np.abs(offset)[:, None, :])
    slope_err = ROUNDING * (reach @ (size * rate))
    curvature = reach[:, :-1] @ (size * rate**2 * growth)  # (m, K, J) bound on |g''|
    jerk = reach[:, :-1] @ (size * rate**3 * growth)  # bound on |g'''|
    g_up = g + g_err
    g_up[:, 0] = np.minimum(g_up[:, 0], 0.0)  # each state starts inside its region
    slope_up, slope_down = slope + slope_err, slope - slope_err
    h = h[:, None, None]
    bend = curvature * h**2
    upper = np.minimum(
        np.maximum(g_up[:, :-1], g_up[:, 1:]) + bend / 8,
        np.minimum(
            g_up[:, :-1] + np.maximum(0.0, slope_up[:, :-1] * h + bend / 2),
            g_up[:, 1:] + np.maximum(0.0, -slope_down[:, 1:] * h + bend / 2),
        ),
    )
    min_slope = np.maximum(
        np.maximum(slope_down[:, :-1], slope_down[:, 1:]) - curvature * h,
        np.minimum(slope_down[:, :-1], slope_down[:, 1:]) - jerk * h**2 / 8,
    )
    crossing = (g[:, 1:] - g_err[:, 1:] > 0) & (min_slope > 0)
    return upper <= 0, crossing


def _secant(a, b, fa, fb):
    """(e,) the secant root of f between a (f = fa <= 0) and b (f = fb > 0), inside [a, b]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = a + (b - a) * fa / (fa - fb)
    return np.where((s >= a) & (s <= b), s, 0.5 * (a + b))


def _root(weights, lam, shift, a, b, guess):
    """Roots of f(s) = Re sum_k weights_k exp(lam_k s) - shift on [a, b], f(a) <= 0 < f(b).

    weights, lam: (e, k); shift, a, b, guess: (e,). Halley from guess, safeguarded by
    bisection; each Halley point is evaluated with probes on either side, so the
    bracket collapses as soon as Halley has converged. Returns points within
    4e-16 max(1, |s|) of the roots on the positive side (the state there is already
    in the new region).
    """
    a, b, s = a.astype(float), b.astype(float), guess.astype(float)
    # tol/2 either side collapses the bracket once Halley has converged; the wider pairs
    # catch a root blurred by rounding (a shallow crossing), where Halley stalls
    probes = np.array([0.0, -0.5, 0.5, -4.0, 4.0, -32.0, 32.0, -256.0, 256.0, -2048.0, 2048.0])
    weights, lam, shift = weights[:, None], lam[:, None], shift[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(100):
            tol = 4e-16 * np.maximum(1.0, np.abs(b))
            # never at a itself: with every point positive the bracket shrinks to a + tol / 2,
            # so a root at the very start still moves the state across (rounding may put f(a) > 0)
            points = np.clip(s[:, None] + tol[:, None] * probes, (a + 0.5 * tol)[:, None], b[:, None])
            terms = weights * np.exp(lam * points[:, :, None])  # (e, probes, k)
            value = terms.sum(axis=-1).real - shift
            positive = value > 0
            b = np.minimum(b, np.where(positive, points, np.inf).min(axis=1))
            a = np.maximum(a, np.where(positive, -np.inf, points).max(axis=1))
            if not (b - a > 4e-16 * np.maximum(1.0, np.abs(b))).any():
                break
            rate = terms[:, 0] * lam[:, 0]
            slope, bend = rate.sum(axis=-1).real, (rate * lam[:, 0]).sum(axis=-1).real
            step = value[:, 0] / slope
            halley = s - step / (1.0 - 0.5 * step * bend / slope)
            s = np.where((a < halley) & (halley < b), halley, 0.5 * (a + b))
    return b
