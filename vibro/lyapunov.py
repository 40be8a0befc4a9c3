"""Largest Lyapunov exponent (LLE) of the forced, non-smooth flow.

Convention: the flow is non-autonomous (time is not part of the state); the
exponent is per unit time, 1/s, measured in the Euclidean norm of
(x1, x1', x2, x2') in SI units. A stable periodic orbit gives a negative LLE,
a damped linear oscillator -zeta * omega_n, chaos a positive one.

Two methods:
- ``benettin``: two nearby trajectories of any engine, the separation reset to
  d0 every quarter period (ChaosTools' ``lyapunov(ds, T; Ttr, d0)``);
- ``tangent``: the variational flow with saltation matrices at the switches,
  for engines that offer ``advance_tangent`` (the reference).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vibro.engines.base import Engine, period

DEFAULT_D0 = 1e-9


@dataclass(frozen=True)
class Lyapunov:
    """LLE estimates of n runs.

    lle: (n,) 1/s, NaN where the run failed.
    running: (n, m) the running estimate after each of the m renormalisations.
    method: "benettin" or "tangent".
    """

    lle: np.ndarray
    running: np.ndarray
    method: str
    failed: np.ndarray
    reason: np.ndarray


def benettin(
    engine: Engine,
    state: np.ndarray,
    q0: np.ndarray,
    periods: int,
    *,
    d0: float = DEFAULT_D0,
) -> Lyapunov:
    """LLE by two trajectories started d0 apart at t = q0 T/4, over ``periods`` periods.

    state: (n, 4) states on the attractor (after the transient).
    The twin runs in the same engine batch: omega is doubled, not the Python loop.
    """
    n = len(engine.omega)
    pair = engine.twins()
    direction = np.ones(4) / 2.0
    base = np.asarray(state, dtype=float).reshape(n, 4)
    states = np.concatenate([base, base + d0 * direction])
    q = np.concatenate([q0, q0]).astype(np.int64)
    logs = np.zeros((n, 4 * periods))
    failed = np.zeros(n, dtype=bool)
    reason = np.full(n, "", dtype=object)
    for j in range(4 * periods):
        seg = pair.advance(states, q, 1)
        end = seg.last
        sep = end[n:] - end[:n]
        dist = np.linalg.norm(sep, axis=1)
        bad = seg.failed[:n] | seg.failed[n:] | ~(dist > 0)
        newly = bad & ~failed
        reason[newly] = np.where(seg.failed[:n], seg.reason[:n], seg.reason[n:])[newly]
        reason[newly & (reason == "")] = "Lyapunov: twin trajectories coincided"
        failed |= bad
        with np.errstate(divide="ignore", invalid="ignore"):
            logs[:, j] = np.log(dist / d0)
            twin = end[:n] + sep * (d0 / dist)[:, None]
        states = np.concatenate([end[:n], np.where(bad[:, None], end[:n], twin)])
        q = q + 1
    return _estimate(engine.omega, logs, "benettin", failed, reason)


def tangent(engine, state: np.ndarray, q0: np.ndarray, periods: int) -> Lyapunov:
    """LLE from the variational flow of an engine with ``advance_tangent`` (n, 4)."""
    n = len(engine.omega)
    state = np.asarray(state, dtype=float).reshape(n, 4)
    delta = np.tile(np.ones(4) / 2.0, (n, 1))
    q = np.asarray(q0, dtype=np.int64)
    logs = np.zeros((n, 4 * periods))
    failed = np.zeros(n, dtype=bool)
    reason = np.full(n, "", dtype=object)
    for j in range(4 * periods):
        seg, delta = engine.advance_tangent(state, q, 1, delta)
        norm = np.linalg.norm(delta, axis=1)
        newly = seg.failed & ~failed
        reason[newly] = seg.reason[newly]
        failed |= seg.failed
        with np.errstate(divide="ignore", invalid="ignore"):
            logs[:, j] = np.log(norm)
            delta = delta / norm[:, None]
        state, q = seg.last, q + 1
    return _estimate(engine.omega, logs, "tangent", failed, reason)


def _estimate(omega, logs, method, failed, reason) -> Lyapunov:
    quarter = period(omega) / 4.0
    elapsed = quarter[:, None] * np.arange(1, logs.shape[1] + 1)
    running = np.cumsum(logs, axis=1) / elapsed
    running[failed] = np.nan
    return Lyapunov(
        lle=running[:, -1].copy(),
        running=running,
        method=method,
        failed=failed,
        reason=reason.astype(str),
    )
