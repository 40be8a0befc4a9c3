"""Stroboscopic Poincaré sections and periodicity detection.

The section is taken at the excitation maximum, t_k = (pi/2 + 2 pi k) / omega,
i.e. quarter period q = 1 + 4k (see ``vibro.engines.base``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from vibro.engines.base import Engine, Segment, period
from vibro.systems.scales import state_scale

MAX_PERIOD = 32  # longest period a label names
# period labels: points that repeat to this fraction of the state scale (1e-6 m for the paper's
# oscillator) are one periodic orbit
PERIOD_RTOL = 3.4e-5


def first_section(omega: np.ndarray, transient: float) -> np.ndarray:
    """(n,) quarter-period index q = 1 + 4k of the first section at or after ``transient`` s."""
    omega = np.asarray(omega, dtype=float)
    k = np.ceil(transient / period(omega) - 0.25 - 1e-12)
    return (1 + 4 * np.maximum(k, 0)).astype(np.int64)


@dataclass(frozen=True)
class Section:
    """Stroboscopic section points of n runs.

    omega: (n,) rad/s.
    q0: (n,) quarter-period index of the first kept point.
    points: (n, P, d) states (q1, q1', ..., qN, qN') at the P kept section times.
    t: (n, P) section times, s.
    trajectory: the kept part sampled ``samples_per_period`` times per period, or None.
    failed, reason: (n,) as in ``Segment``.
    """

    omega: np.ndarray
    q0: np.ndarray
    points: np.ndarray
    t: np.ndarray
    trajectory: Segment | None
    failed: np.ndarray
    reason: np.ndarray


def stroboscopic(
    engine: Engine,
    state0: np.ndarray,
    *,
    transient: float,
    periods: int,
    samples_per_period: int = 1,
    transient_engine: Engine | None = None,
) -> Section:
    """Run from t = 0 past ``transient`` s to a section, then keep ``periods`` periods.

    Args:
      engine: any engine; its omega gives the n runs.
      state0: (n, d) states at t = 0.
      transient: seconds to discard (rounded up to the next section time).
      periods: section points to keep.
      samples_per_period: samples of the kept trajectory per period (1: points only).
      transient_engine: the engine (same frequencies) of the transient, if not ``engine``.
    """
    omega = engine.omega
    n = len(omega)
    q0 = first_section(omega, transient)
    settle = (transient_engine or engine).advance(
        np.broadcast_to(state0, (n, engine.system.dim)), np.zeros(n, dtype=np.int64), q0
    )
    kept = engine.advance(settle.last, q0, 4 * periods, samples=periods * samples_per_period)
    points = kept.state[:, samples_per_period - 1 :: samples_per_period]
    t = kept.t[:, samples_per_period - 1 :: samples_per_period]
    failed = settle.failed | kept.failed
    reason = np.where(settle.failed, settle.reason, kept.reason)
    return Section(
        omega=omega,
        q0=q0,
        points=points,
        t=t,
        trajectory=kept if samples_per_period > 1 else None,
        failed=failed,
        reason=reason,
    )


def detect_period(
    points: np.ndarray,
    *,
    tol: float | np.ndarray,
    max_period: int = MAX_PERIOD,
    repeats: int | None = None,
) -> np.ndarray:
    """Smallest period k <= max_period of consecutive section points, else 0: the one periodicity test.

    points: (..., P, d) consecutive section points, the latest last.
    tol: m and m/s, a number or per component (..., d): |p[j + k] - p[j]| < tol.
    repeats: k qualifies when the last (repeats + 1) k points repeat with period k; None: all
      P points, with each of the k points seen twice at least (k <= P / 2).
    Returns (...) periods; 0 means none (chaotic, quasi-periodic, not converged, or NaN points).
    """
    p = np.asarray(points, dtype=float)
    lead, count, d = p.shape[:-2], p.shape[-2], p.shape[-1]
    tol = np.broadcast_to(np.asarray(tol, dtype=float), lead + (d,))
    found = _smallest_periods(
        np.ascontiguousarray(p.reshape(-1, count, d)),
        np.ascontiguousarray(tol.reshape(-1, d)),
        max_period,
        -1 if repeats is None else repeats,
    )
    return found.reshape(lead)


@njit(cache=True)
def _smallest_periods(points, tol, max_period, repeats):
    """(m,) ``detect_period`` of m runs' points (m, P, d) with tol (m, d); repeats -1 for None."""
    m, count, d = points.shape
    found = np.zeros(m, dtype=np.int64)
    for i in range(m):
        for k in range(1, max_period + 1):
            span = count - k if repeats < 0 else repeats * k
            if span < k or span + k > count:
                continue
            same = True
            for j in range(count - span - k, count - k):
                for c in range(d):
                    if not abs(points[i, j + k, c] - points[i, j, c]) < tol[i, c]:  # NaN: not the same
                        same = False
                        break
                if not same:
                    break
            if same:
                found[i] = k
                break
    return found


def label_tolerance(engine: Engine) -> np.ndarray:
    """(n, d) tolerance of period labels, m and m/s: ``PERIOD_RTOL`` of the state scale, or the
    engine's own section error where that is larger, so that no stepping error is called a period."""
    return np.maximum(PERIOD_RTOL * state_scale(engine.system), engine.section_tolerance)


def distance_to_limit(
    points: np.ndarray, k: np.ndarray, rate: np.ndarray, T: np.ndarray, error: np.ndarray
) -> np.ndarray:
    """(m, d) estimated distance of each run's latest k section points to the period-k orbit they
    converge to, m and m/s; inf where there is no bound.

    points: (m, H, d) each run's latest section points, the latest last; k: (m,) its period;
    rate: (m,) the contraction rate, 1/s (>= 0 or NaN: no bound); T: (m,) the forcing period, s;
    error: (m, d) the engine's own error of a section point (a change within twice that is no
    evidence of an approach: distance 0, whatever the rate). Under a linear contraction by
    |mu| <= exp(rate j T) per j periods, a point that moved by c over j periods is within
    |mu| c / |1 - mu| <= c / (1 - |mu|) of its limit, whether it approaches monotonically,
    alternating (mu < 0) or spiralling (mu complex). The bound is the smallest over the multiples
    j of k with 2j <= H (a period-k limit has period j too) of the largest change over j periods
    of the latest j points, less twice the error, divided by 1 - exp(rate j T). The multiples
    matter: a period-1 orbit with a multiplier of -0.9 is approached alternating, and its change
    over 2 periods bounds its distance 17 times more tightly than its change over 1.
    """
    points = np.ascontiguousarray(points, dtype=float)
    m = points.shape[0]
    return _distances(
        points,
        np.broadcast_to(np.asarray(k, dtype=np.int64), (m,)).copy(),
        np.broadcast_to(np.asarray(rate, dtype=float), (m,)).copy(),
        np.broadcast_to(np.asarray(T, dtype=float), (m,)).copy(),
        np.ascontiguousarray(np.broadcast_to(error, points.shape[::2]), dtype=float),
    )


@njit(cache=True)
def _distances(points, k, rate, T, error):
    """(m, d) ``distance_to_limit`` of points (m, H, d), k, rate, T (m,) and error (m, d)."""
    m, size, d = points.shape
    out = np.full((m, d), np.inf)
    for i in range(m):
        if k[i] <= 0 or 2 * k[i] > size:
            continue
        for j in range(k[i], size // 2 + 1, k[i]):
            contraction = -np.expm1(rate[i] * j * T[i]) if rate[i] < 0 else 0.0
            for c in range(d):
                change = 0.0
                for t in range(size - j, size):
                    step = abs(points[i, t, c] - points[i, t - j, c])
                    if np.isnan(step):
                        change = np.nan
                        break
                    change = max(change, step)
                if np.isnan(change):
                    continue  # no bound from these points
                excess = change - 2 * error[i, c]
                bound = (excess / contraction if contraction != 0 else np.inf) if excess > 0 else 0.0
                if bound < out[i, c]:  # NaN (no period T): no bound
                    out[i, c] = bound
    return out
