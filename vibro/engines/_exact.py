"""The exact engine's integration loop (``vibro.engines.reference``), compiled with numba.

Each simulation is advanced alone, switch after switch, with the algorithm the engine's docstring
states: exact modal propagation, intervals proven free of switches by rigorous bounds
(``_classify``), switches located by safeguarded Halley iterations (``_root``). A simulation's
result depends on nothing but its own inputs: not on the others, nor on their order.

Arrays, for n simulations, R regions, J surfaces (and markers), k = d + 3 augmented components
and c columns (the state, and the tangent vector if one is carried):

    eigval (n, R, k), eigvec and eigvec_inv (n, R, k, k): the regions' generators' eigensystems;
    generator (n, R, k, k) real; surface_modes (n, R, J, k); surface_offsets (R, J) m;
    step (n, R) s, the event-check step; normals (J, d); bits (J,) the region bit of each surface.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# sub-intervals, each with its own bound, of an interval tried in one step
SUBDIVISIONS = 32
# event-check steps tried first in a region just entered
STEPS_AFTER_SWITCH = 128
# relative rounding allowance of a mode sum evaluated in double precision
ROUNDING = 1e-14
# why a simulation failed (``run``'s reason codes)
OK, NON_FINITE_START, DIVERGED = 0, 1, 2
# probes either side of a Halley point, in units of the tolerance (``_root``)
PROBES = np.array([0.0, -0.5, 0.5, -4.0, 4.0, -32.0, 32.0, -256.0, 256.0, -2048.0, 2048.0])

_jit = njit(cache=True, error_model="numpy", nogil=True)


@_jit
def run(
    eigval,
    eigvec,
    eigvec_inv,
    generator,
    surface_modes,
    surface_offsets,
    step,
    normals,
    bits,
    omega,
    z,
    t,
    region,
    targets,
    active,
    skip_clear,
    limits,
    record,
):
    """Advance each active simulation from t (n,) s in region (n,) to its last target (n, s) s.

    z: (n, k, c) augmented states (and tangents), updated in place, as t and region are.
    limits: (2,) the runaway position (m) and velocity (m/s). record: whether to return the
    crossings. Returns the samples (n, s, d) at the targets (NaN where failed, the state where
    inactive), the reason codes (n,) (OK, NON_FINITE_START, DIVERGED), and the crossings in
    simulation then time order: row (e,), surface (e,), beyond (e,), t (e,) s, state (e, d).
    """
    n, k, ncol = z.shape
    d = k - 3
    samples = targets.shape[1]
    out = np.full((n, samples, d), np.nan)
    reason = np.zeros(n, dtype=np.int64)
    capacity = 64 if record else 0
    c_row = np.empty(capacity, dtype=np.int64)
    c_surface = np.empty(capacity, dtype=np.int64)
    c_beyond = np.empty(capacity, dtype=np.bool_)
    c_t = np.empty(capacity)
    c_state = np.empty((capacity, d))
    count = 0
    coef = np.empty((k, ncol), dtype=np.complex128)
    modes = np.empty((surface_modes.shape[2], k), dtype=np.complex128)
    z_new = np.empty((k, ncol))
    wave = np.empty(k, dtype=np.complex128)
    for i in range(n):
        if not np.isfinite(z[i, :d, 0]).all():
            reason[i] = NON_FINITE_START
            continue
        if not active[i]:
            for j in range(samples):
                out[i, j] = z[i, :d, 0]
            continue
        done = 0
        span = np.inf
        target = targets[i, samples - 1]
        while done < samples:
            reg = region[i]
            lam = eigval[i, reg]
            limit = span if skip_clear else step[i, reg]
            tau = min(limit, target - t[i])
            _matmul(eigvec_inv[i, reg], z[i], coef)
            for j in range(modes.shape[0]):
                for m in range(k):
                    modes[j, m] = surface_modes[i, reg, j, m] * coef[m, 0]
            advance, surface, span = _plan(
                lam, modes, surface_offsets[reg], tau, step[i], reg, bits, skip_clear
            )
            for m in range(k):
                wave[m] = np.exp(lam[m] * advance)
            _propagate(eigvec[i, reg], coef, wave, z_new)
            if surface >= 0:
                new_region = reg ^ bits[surface]
                if ncol > 1:
                    _saltate(generator[i, reg], generator[i, new_region], normals[surface], z_new)
                region[i] = new_region
                if record:
                    if count == capacity:
                        capacity *= 2
                        c_row = _grow(c_row, capacity)
                        c_surface = _grow(c_surface, capacity)
                        c_beyond = _grow(c_beyond, capacity)
                        c_t = _grow(c_t, capacity)
                        c_state = _grow(c_state, capacity)
                    c_row[count], c_surface[count] = i, surface
                    c_beyond[count] = (new_region & bits[surface]) > 0
                    c_t[count] = t[i] + advance
                    c_state[count] = z_new[:d, 0]
                    count += 1
            reached = advance >= target - t[i]
            end = target if reached else t[i] + advance
            # every sample this step passes, read off its exact solution
            while done < samples and targets[i, done] <= end:
                for m in range(k):
                    wave[m] = np.exp(lam[m] * (targets[i, done] - t[i]))
                for a in range(d):
                    total = 0.0
                    for m in range(k):
                        total += (eigvec[i, reg, a, m] * (coef[m, 0] * wave[m])).real
                    out[i, done, a] = total
                done += 1
            t[i] = end
            z[i] = z_new
            if reached:
                w = omega[i] * t[i]
                z[i, d, 0], z[i, d + 1, 0] = np.sin(w), np.cos(w)  # no phase drift
                out[i, samples - 1] = z[i, :d, 0]  # the last sample is the state carried on
                span = np.inf
            if _runaway(z_new[:d, 0], limits):
                reason[i] = DIVERGED
                break
        if reason[i] != OK:
            out[i] = np.nan
    return out, reason, c_row[:count], c_surface[:count], c_beyond[:count], c_t[:count], c_state[:count]


@_jit
def _grow(a, capacity):
    """a (m, ...) copied into a new array of capacity rows."""
    b = np.empty((capacity,) + a.shape[1:], dtype=a.dtype)
    b[: a.shape[0]] = a
    return b


@_jit
def _matmul(a, x, out):
    """out (k, c) = a (k, k) complex @ x (k, c) real."""
    k, ncol = x.shape
    for r in range(k):
        for col in range(ncol):
            total = 0j
            for m in range(k):
                total += a[r, m] * x[m, col]
            out[r, col] = total


@_jit
def _propagate(eigvec, coef, wave, out):
    """out (k, c) = Re(eigvec (k, k) @ (coef (k, c) * wave (k,)[:, None]))."""
    k, ncol = coef.shape
    for r in range(k):
        for col in range(ncol):
            total = 0.0
            for m in range(k):
                total += (eigvec[r, m] * (coef[m, col] * wave[m])).real
            out[r, col] = total


@_jit
def _saltate(gen_minus, gen_plus, normal, z):
    """Map the tangent z[:d, 1] by the saltation matrix I + (f+ - f-) n^T / (n . f-) at the
    augmented state z[:, 0], f-+ = the generators (k, k) of the regions left and entered at it."""
    d = normal.shape[0]
    jump = np.empty(d)
    rate = 0.0
    for a in range(d):
        f_minus, f_plus = 0.0, 0.0
        for m in range(z.shape[0]):
            f_minus += gen_minus[a, m] * z[m, 0]
            f_plus += gen_plus[a, m] * z[m, 0]
        jump[a] = f_plus - f_minus
        rate += normal[a] * f_minus
    along = 0.0
    for a in range(d):
        along += normal[a] * z[a, 1]
    for a in range(d):
        z[a, 1] += jump[a] * along / rate


@_jit
def _runaway(x, limits):
    """Whether a state (d,) is non-finite or past the runaway limits (position m, velocity m/s):
    ``vibro.engines.base.failure_mask``'s rule, for one state."""
    for a in range(x.shape[0]):  # noqa: SIM110 (numba compiles no generator)
        if not np.isfinite(x[a]) or abs(x[a]) > limits[a % 2]:
            return True
    return False


@_jit
def _powers(w, count):
    """(count + 1, k) powers w**p, p = 0..count, of complex w (k,), by doubling."""
    k = w.shape[0]
    out = np.empty((count + 1, k), dtype=np.complex128)
    out[0] = 1.0
    factor = w.copy()
    filled = 1
    while filled <= count:
        take = min(filled, count + 1 - filled)
        for p in range(take):
            for m in range(k):
                out[filled + p, m] = out[p, m] * factor[m]
        filled += take
        for m in range(k):
            factor[m] = factor[m] * factor[m]
    return out


@_jit
def _plan(lam, modes, offset, tau, step, reg, bits, skip_clear):
    """One step of a simulation over at most tau s from its current state.

    lam: (k,) eigenvalues, 1/s; modes: (J, k) mode weights of the surface functions; offset: (J,)
    m; step: (R,) the event-check step of each region, s. Returns the time to advance, s, the
    surface crossed at its end (-1: none), and the longest interval to try next, s.
    """
    n_surf, k = modes.shape
    parts = SUBDIVISIONS if skip_clear else 1
    h = tau / parts
    wave = _powers(np.exp(lam * h), parts)  # (K+1, k) exp(lam s) at the samples s_p = tau p / K
    # the surface functions (m) and their rates (m/s) at the samples, as far as they are needed
    g = np.empty((parts + 1, n_surf))
    slope = np.empty((parts + 1, n_surf))
    _sample(wave, modes, lam, offset, 0, g, slope)
    undecided = np.ones(n_surf, dtype=np.bool_)
    if skip_clear:
        part, located = _classify(wave, modes, lam, g, slope, offset, h, undecided)
        open_ = part < parts
        part = min(part, parts - 1)
    else:
        _sample(wave, modes, lam, offset, 1, g, slope)
        part, open_, located = 0, True, False
    fine = h <= step[reg] * (1 + 1e-9)
    search = open_ and not located and fine
    zoom = open_ and not located and not fine
    lo, hi = tau * (part / parts), tau * ((part + 1) / parts)
    advance = (lo if zoom else hi) if open_ else tau
    next_span = h if zoom else (tau if search else np.inf)

    # switch times per surface: a located crossing, or the plain event search
    best, surface = np.inf, -1
    for j in range(n_surf):
        g_start, g_end = g[part, j], g[part + 1, j]
        slope_lo, slope_hi = slope[part, j], slope[part + 1, j]
        bracket = (located and undecided[j]) or (search and g_end > 0)
        end = hi
        if search and not g_end > 0 and slope_lo > 0 and slope_hi < 0:
            # leaving only around the extremum: the root of -g', then g must be > 0 there
            guess = _secant(lo, hi, -slope_lo, -slope_hi)
            peak = _root(-modes[j] * lam, lam, 0.0, lo, hi, guess)
            g_end = _mode_sum(modes[j], lam, peak) - offset[j]
            end = peak
            bracket = g_end > 0
        if bracket:
            guess = _secant(lo, end, g_start, g_end)
            switch = _root(modes[j], lam, offset[j], lo, end, guess)
            if switch < best:
                best, surface = switch, j
    if surface >= 0:
        advance = best
        next_span = STEPS_AFTER_SWITCH * step[reg ^ bits[surface]]
    return advance, surface, next_span


@_jit
def _sample(wave, modes, lam, offset, p, g, slope):
    """Set g[p] and slope[p] (J,), the surface functions (m) and their rates (m/s) at sample p of
    wave (K+1, k), from their mode weights modes (J, k) and offsets (J,) m."""
    for j in range(modes.shape[0]):
        value, rate = 0.0, 0.0
        for m in range(modes.shape[1]):
            term = wave[p, m] * modes[j, m]
            value += term.real
            rate += (term * lam[m]).real
        g[p, j] = value - offset[j]
        slope[p, j] = rate


@_jit
def _classify(wave, modes, lam, g, slope, offset, h, undecided):
    """The first sub-interval not proven clear (g <= 0 on it) for some surface (K if none), and
    whether each of its undecided surfaces (set in undecided (J,)) then holds exactly one
    crossing (located).

    wave: (K+1, k) exp(lam s) at the K+1 sample times; modes: (J, k) the surface functions'
    mode weights; g, slope: (K+1, J) the surface functions (m) and their rates (m/s) at the
    samples, set here from sample 1 on, as far as the sub-intervals are tried; offset: (J,) m;
    h: sub-interval length, s. Bounds: |g''| and |g'''| over a sub-interval by the modes'
    magnitudes at its start (grown by exp(Re lam h) where a mode grows); then g <= the smallest
    of the chord and the two one-sided Taylor bounds, and g' >= its own chord and Taylor bounds.
    """
    parts = wave.shape[0] - 1
    n_surf, k = modes.shape
    # |exp(lam s)| at the samples (K+1, k), as powers of |exp(lam h)| (one hypot per mode, not per sample)
    reach = np.empty((parts + 1, k))
    for m in range(k):
        ratio, power = abs(wave[1, m]), 1.0
        for p in range(parts + 1):
            reach[p, m] = power
            power *= ratio
    size = np.abs(modes)  # (J, k)
    rate = np.abs(lam)
    growth = np.exp(np.maximum(lam.real, 0.0) * h)
    g_err = np.empty((2, n_surf))
    slope_err = np.empty((2, n_surf))
    curvature = np.empty(n_surf)
    jerk = np.empty(n_surf)
    bend_h = h * h
    for p in range(parts):
        _sample(wave, modes, lam, offset, p + 1, g, slope)
        clear_all = True
        for j in range(n_surf):
            for side in range(2):
                e_g, e_s = 0.0, 0.0
                for m in range(k):
                    weight = reach[p + side, m] * size[j, m]
                    e_g += weight
                    e_s += weight * rate[m]
                g_err[side, j] = ROUNDING * (e_g + abs(offset[j]))
                slope_err[side, j] = ROUNDING * e_s
            c2, c3 = 0.0, 0.0
            for m in range(k):
                weight = reach[p, m] * size[j, m] * rate[m] ** 2 * growth[m]
                c2 += weight
                c3 += weight * rate[m]
            curvature[j], jerk[j] = c2, c3
            g_up0 = g[p, j] + g_err[0, j]
            if p == 0:
                g_up0 = min(g_up0, 0.0)  # each state starts inside its region
            g_up1 = g[p + 1, j] + g_err[1, j]
            bend = c2 * bend_h
            upper = min(
                max(g_up0, g_up1) + bend / 8,
                min(
                    g_up0 + max(0.0, (slope[p, j] + slope_err[0, j]) * h + bend / 2),
                    g_up1 + max(0.0, -(slope[p + 1, j] - slope_err[1, j]) * h + bend / 2),
                ),
            )
            undecided[j] = not upper <= 0
            clear_all = clear_all and not undecided[j]
        if not clear_all:
            located = True
            for j in range(n_surf):
                if undecided[j]:
                    down0 = slope[p, j] - slope_err[0, j]
                    down1 = slope[p + 1, j] - slope_err[1, j]
                    min_slope = max(
                        max(down0, down1) - curvature[j] * h,
                        min(down0, down1) - jerk[j] * bend_h / 8,
                    )
                    crossing = (g[p + 1, j] - g_err[1, j] > 0) and (min_slope > 0)
                    located = located and crossing
            return p, located
    undecided[:] = False
    return parts, False


@_jit
def _mode_sum(weights, lam, s):
    """Re sum_k weights_k exp(lam_k s)."""
    total = 0.0
    for m in range(weights.shape[0]):
        total += (weights[m] * np.exp(lam[m] * s)).real
    return total


@_jit
def _secant(a, b, fa, fb):
    """The secant root of f between a (f = fa <= 0) and b (f = fb > 0), inside [a, b]."""
    s = a + (b - a) * fa / (fa - fb)
    return s if (s >= a and s <= b) else 0.5 * (a + b)


@_jit
def _root(weights, lam, shift, a, b, guess):
    """The root of f(s) = Re sum_k weights_k exp(lam_k s) - shift on [a, b], f(a) <= 0 < f(b).

    weights, lam: (k,). Halley from guess, safeguarded by bisection; each Halley point is
    evaluated with probes on either side, so the bracket collapses as soon as Halley has
    converged. Returns a point within 4e-16 max(1, |s|) of the root on the positive side (the
    state there is already in the new region).
    """
    s = guess
    k = weights.shape[0]
    center = np.empty(k, dtype=np.complex128)  # the terms at the first probe
    fastest = np.abs(lam).max()
    for _ in range(100):
        tol = 4e-16 * max(1.0, abs(b))
        # never at a itself: with every point positive the bracket shrinks to a + tol / 2,
        # so a root at the very start still moves the state across (rounding may put f(a) > 0);
        # the wider probes catch a root blurred by rounding (a shallow crossing), where Halley stalls
        new_a, new_b = a, b
        value0, slope, bend = 0.0, 0.0, 0.0
        first = min(max(s, a + 0.5 * tol), b)
        for q in range(PROBES.shape[0]):
            point = min(max(s + tol * PROBES[q], a + 0.5 * tol), b)
            value = -shift
            # a probe this close to the first is its terms times exp(lam (point - first)), whose
            # series to third order is exact to 4e-18 relative; the others, the exponentials
            near = fastest * abs(point - first) < 1e-4
            for m in range(k):
                if q == 0:
                    term = weights[m] * np.exp(lam[m] * point)
                    center[m] = term
                    rate = term * lam[m]
                    slope += rate.real
                    bend += (rate * lam[m]).real
                elif near:
                    x = lam[m] * (point - first)
                    term = center[m] * (1.0 + x * (1.0 + x * (0.5 + x / 6.0)))
                else:
                    term = weights[m] * np.exp(lam[m] * point)
                value += term.real
            if q == 0:
                value0 = value
            if value > 0:
                new_b = min(new_b, point)
            else:
                new_a = max(new_a, point)
        a, b = new_a, new_b
        if not b - a > 4e-16 * max(1.0, abs(b)):
            break
        step = value0 / slope
        halley = s - step / (1.0 - 0.5 * step * bend / slope)
        s = halley if (a < halley and halley < b) else 0.5 * (a + b)
    return b
