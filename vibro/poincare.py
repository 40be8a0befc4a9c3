"""Stroboscopic Poincaré sections and periodicity detection.

The section is taken at the excitation maximum, t_k = (pi/2 + 2 pi k) / omega,
i.e. quarter period q = 1 + 4k (see ``vibro.engines.base``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vibro.engines.base import Engine, Segment, period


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
    points: (n, P, 4) states (x1, x1', x2, x2') at the P kept section times.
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
) -> Section:
    """Run from t = 0 past ``transient`` s to a section, then keep ``periods`` periods.

    Args:
      engine: any engine; its omega gives the n runs.
      state0: (n, 4) states at t = 0.
      transient: seconds to discard (rounded up to the next section time).
      periods: section points to keep.
      samples_per_period: samples of the kept trajectory per period (1: points only).
    """
    omega = engine.omega
    n = len(omega)
    q0 = first_section(omega, transient)
    settle = engine.advance(np.broadcast_to(state0, (n, 4)), np.zeros(n, dtype=np.int64), q0)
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


def detect_period(points: np.ndarray, *, tol: float = 1e-6, max_period: int = 32) -> int:
    """Smallest k <= max_period with |p[j + k] - p[j]| < tol (m, m/s) for all j, else 0.

    points: (P, 4) consecutive section points. 0 means no period was found
    (chaotic, quasi-periodic or not yet converged). NaN points give 0.
    """
    points = np.asarray(points, dtype=float)
    if not np.isfinite(points).all():
        return 0
    for k in range(1, min(max_period, len(points) // 2) + 1):
        if np.max(np.abs(points[k:] - points[:-k])) < tol:
            return k
    return 0
