"""Largest Lyapunov exponent (LLE) of the forced, non-smooth flow.

Convention: the flow is non-autonomous (time is not part of the state); the
exponent is per unit time, 1/s, measured in the Euclidean norm of
(q1, q1', ..., qN, qN') in SI units. A stable periodic orbit gives a negative LLE,
a damped linear oscillator -zeta * omega_n, chaos a positive one.

Two methods, behind one ``Perturbations`` interface that the sweeps use too:
- ``benettin``: a twin trajectory of any engine, started d0 away and run in the
  same batch (``Engine.twins``), its separation reset to d0 once per forcing period
  (ChaosTools' ``lyapunov(ds, T; Ttr, d0)``);
- ``tangent``: the variational flow with saltation matrices at the switches, for
  engines that list it in ``lyapunov_methods`` (the reference).

Both renormalise at the end of every forcing period, and every LLE is the mean of
the per-period log growths after the first ``ALIGN_PERIODS`` (``average``), so an
LLE does not depend on the entry point that computed it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from vibro.engines.base import Engine, Segment, period
from vibro.errors import VibroError
from vibro.systems.scales import state_scale

DEFAULT_D0 = 1e-9  # Benettin's separation, in units of the state scale (``state_scale``)
ALIGN_PERIODS = 2  # periods left out of every average: the perturbation turns to the leading direction
# the chaos threshold on the LLE is the system's own: ``vibro.systems.scales.lle_tolerance``


@dataclass(frozen=True)
class Lyapunov:
    """LLE estimates of n runs.

    lle: (n,) 1/s, NaN where the run failed.
    logs: (n, m) log growth of the perturbation over each of the m periods.
    running: (n, m) the estimate after each period (``average`` of the periods so far).
    method: "benettin" or "tangent".
    failed, reason: (n,) as in ``Segment``.
    """

    lle: np.ndarray
    logs: np.ndarray
    running: np.ndarray
    method: str
    failed: np.ndarray
    reason: np.ndarray


class Perturbations(Protocol):
    """Perturbations of n runs of an engine, carried along with them and measured per call."""

    method: str

    def start(self, rows: np.ndarray, state: np.ndarray) -> None:
        """Start the perturbations of rows (a mask or indices) at the runs' states (n, d)."""
        ...

    def advance(
        self, state: np.ndarray, q0: np.ndarray, nq: np.ndarray, active: np.ndarray
    ) -> tuple[Segment, np.ndarray]:
        """Advance the active runs (n, d) as ``Engine.advance``, and their started perturbations.

        Returns the runs' one-sample segment and (n,) the log growth of each started
        perturbation over the call (NaN elsewhere), renormalised for the next call. A run
        whose perturbation cannot be followed is failed in the segment.
        """
        ...


def perturbations(engine: Engine, method: str | None = None, *, d0: float = DEFAULT_D0) -> Perturbations:
    """The perturbations of ``method`` (default: the engine's first ``lyapunov_methods``)."""
    method = method or engine.lyapunov_methods[0]
    if method not in engine.lyapunov_methods:
        raise VibroError(
            f"lyapunov-method: {method!r} is not available with the {engine.name} engine; "
            f"accepted: {', '.join(engine.lyapunov_methods)}"
        )
    if not (np.isfinite(d0) and d0 > 0):
        raise VibroError(f"d0: must be a finite number > 0, got {d0}")
    return _Benettin(engine, d0) if method == "benettin" else _Tangent(engine)


def direction(dim: int) -> np.ndarray:
    """(dim,) unit vector of the initial perturbation, along every component; nothing is random."""
    return np.ones(dim) / np.sqrt(dim)


class _Benettin:
    """Twin trajectories d0 away, stepped with their runs in one batch of 2n; separations are
    measured in units of the state scale, so that the estimate is the same in any units."""

    method = "benettin"

    def __init__(self, engine: Engine, d0: float) -> None:
        self.n = len(engine.omega)
        self.pair = engine.twins()
        self.d0 = d0
        self.scale = state_scale(engine.system)
        self.direction = direction(engine.system.dim)
        self.twin = np.zeros((self.n, engine.system.dim))
        self.on = np.zeros(self.n, dtype=bool)

    def start(self, rows: np.ndarray, state: np.ndarray) -> None:
        self.twin[rows] = state[rows] + self.d0 * self.scale * self.direction
        self.on[rows] = True

    def advance(self, state, q0, nq, active):
        n = self.n
        track = active & self.on
        q0, nq = np.broadcast_to(q0, (n,)), np.broadcast_to(nq, (n,))
        seg = self.pair.advance(
            np.concatenate([state, np.where(track[:, None], self.twin, state)]),
            np.concatenate([q0, q0]),
            np.concatenate([nq, nq]),
            active=np.concatenate([active, track]),
        )
        end, twin = seg.last[:n], seg.last[n:]
        sep = twin - end
        dist = np.linalg.norm(sep / self.scale, axis=1)
        failed = seg.failed[:n] | (track & seg.failed[n:])
        reason = np.where(seg.failed[:n], seg.reason[:n], seg.reason[n:])
        coincided = track & ~failed & ~(dist > 0)
        reason = np.where(coincided, "Lyapunov: twin trajectories coincided", reason)
        failed |= coincided
        growth = np.full(n, np.nan)
        ok = track & ~failed
        growth[ok] = np.log(dist[ok] / self.d0)
        self.twin[ok] = end[ok] + sep[ok] * (self.d0 / dist[ok])[:, None]
        base = Segment(t=seg.t[:n], state=seg.state[:n], force=seg.force[:n], failed=failed, reason=reason)
        return base, growth


class _Tangent:
    """Tangent vectors carried by the engine's variational flow (``TangentEngine``), measured in
    units of the state scale like Benettin's separations."""

    method = "tangent"

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        n = len(engine.omega)
        self.scale = state_scale(engine.system)
        self.direction = direction(engine.system.dim) * self.scale
        self.vector = np.tile(self.direction, (n, 1))
        self.on = np.zeros(n, dtype=bool)

    def start(self, rows: np.ndarray, state: np.ndarray) -> None:
        self.vector[rows] = self.direction
        self.on[rows] = True

    def advance(self, state, q0, nq, active):
        seg, vector = self.engine.advance_tangent(state, q0, nq, self.vector, active=active)
        norm = np.linalg.norm(vector / self.scale, axis=1)
        ok = active & self.on & ~seg.failed & (norm > 0)
        growth = np.full(len(norm), np.nan)
        growth[ok] = np.log(norm[ok])
        self.vector[ok] = vector[ok] / norm[ok, None]
        return seg, growth


def average(logs: np.ndarray, count: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """(n,) LLE, 1/s: the mean log growth per period of logs (n, m), of the first count (n,)
    periods, leaving out the first ``ALIGN_PERIODS`` (fewer if count is small)."""
    count = np.asarray(count)
    skip = np.minimum(ALIGN_PERIODS, np.maximum(count - 1, 0))
    cols = np.arange(logs.shape[1])
    used = (cols >= skip[:, None]) & (cols < count[:, None])
    with np.errstate(invalid="ignore", divide="ignore"):
        total = np.where(used, logs, 0.0).sum(axis=1)
        return total / ((count - skip) * period(omega))


def lyapunov(
    engine: Engine,
    state: np.ndarray,
    q0: np.ndarray,
    periods: int,
    *,
    method: str | None = None,
    d0: float = DEFAULT_D0,
) -> Lyapunov:
    """LLE of n runs from states (n, d) at t = q0 T/4 (on the attractor), over ``periods`` periods."""
    n = len(engine.omega)
    state = np.asarray(state, dtype=float).reshape(n, engine.system.dim).copy()
    q = np.broadcast_to(np.asarray(q0, dtype=np.int64), (n,)).copy()
    tracker = perturbations(engine, method, d0=d0)
    tracker.start(np.ones(n, dtype=bool), state)
    logs = np.full((n, periods), np.nan)
    failed = np.zeros(n, dtype=bool)
    reason = np.full(n, "", dtype=object)
    for j in range(periods):
        seg, logs[:, j] = tracker.advance(state, q, np.full(n, 4), ~failed)
        newly = seg.failed & ~failed
        reason[newly] = seg.reason[newly]
        failed |= seg.failed
        state, q = np.where(failed[:, None], state, seg.last), q + 4
    running = np.stack([average(logs, np.full(n, m), engine.omega) for m in range(1, periods + 1)], axis=1)
    running[failed] = np.nan
    return Lyapunov(
        lle=running[:, -1].copy(),
        logs=logs,
        running=running,
        method=tracker.method,
        failed=failed,
        reason=reason.astype(str),
    )


def benettin(engine: Engine, state: np.ndarray, q0: np.ndarray, periods: int, *, d0: float = DEFAULT_D0):
    """``lyapunov`` by twin trajectories."""
    return lyapunov(engine, state, q0, periods, method="benettin", d0=d0)


def tangent(engine: Engine, state: np.ndarray, q0: np.ndarray, periods: int) -> Lyapunov:
    """``lyapunov`` by the tangent flow with saltation matrices."""
    return lyapunov(engine, state, q0, periods, method="tangent")
