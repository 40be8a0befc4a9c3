"""Settling an orbit: section points, period label and LLE of n runs (``orbit_points``).

Each simulation advances one forcing period per engine call, so the driver can stop it early:

- transient: at most ``transient`` s; it ends early once the last 4k section
  points repeat with some period k <= 8 to ``tol`` (a fraction of the system's
  state scale, ``vibro.systems.scales.state_scale``);
- kept part: ``periods`` points; a run whose points repeat so and that has
  kept at least ``min_points`` points and ``min_time`` seconds (so that its LLE
  is averaged over both) stops there, its remaining points NaN;
- extension: a run still undecided after ``periods`` points (no period over them to
  the label tolerance, and an LLE so far <= the chaos threshold (``lle_tolerance``), so not
  chaotic) goes on, keeping its latest ``periods`` points, until they repeat to the
  label tolerance, its LLE passes the threshold after ``min_time`` s kept, or it has run
  ``extend`` x ``periods`` periods. Near a bifurcation an orbit converges at a rate -> 0:
  without this, a slowly converging period-2 orbit is labelled quasi-periodic (measured: the
  exact engine at omega = 2.82, 4.10 rad/s). Needs the LLE and the early stop. An LLE over
  less than ``min_time`` s does not make a run chaotic: at omega = 6 rad/s (20 s transient),
  21 of 441 basin runs had an LLE of +0.024 - +0.028 1/s over 10 kept periods; kept on, all
  21 settle on the period-1 orbit by 96 s, their LLE -0.13 - -0.15 1/s;
- settle (the basins): a periodic run stops, early or in the extension, only once its
  estimated distance to its limit (``vibro.dynamics.poincare.distance_to_limit``, contracting at its LLE
  so far plus the chaos threshold) is within the label tolerance, which ``vibro.attractors.identify``
  asks of an attractor's runs. Points that repeat to a tolerance per return bound their
  distance only through the contraction: at omega = 2.76 rad/s (multiplier -0.896), 301 of 441
  basin runs stopped as period-2 at 1e-6 m, alternating about the period-1 point, with no
  bound on how far off; settling kept them 3 % longer (168 -> 173 s simulated per run).

The period label is the smallest k whose points repeat to the label tolerance
(``vibro.dynamics.poincare.label_tolerance``: never below the engine's own error), over the
latest ``periods`` points, or, for a run that stopped early, over the points that
stopped it (so a period found by the early stop is never lost); then the shortest
period its latest 4k points show, if shorter. A period-1 orbit with a multiplier
near -1 converges alternating: over a window its points repeat with period 2 well
before they do with period 1 (measured at omega = 2.10, 2.12 rad/s: mu ~ -0.92). The LLE is the
engine's default method (``vibro.dynamics.lyapunov``) averaged over all kept periods. A run's result
depends only on its own configuration: not on the other runs of its batch, the batch size or
the thread count.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vibro.dynamics.lyapunov import DEFAULT_D0, average, perturbations
from vibro.dynamics.poincare import detect_period, distance_to_limit, first_section, label_tolerance
from vibro.engines.base import Engine, period
from vibro.errors import VibroError
from vibro.systems.scales import default_min_time, lle_tolerance, state_scale

EARLY_STOP_PERIOD = 8  # longest period that stops a run early
EARLY_STOP_REPEATS = 3  # ... once its last 4k points repeat with period k
# ... to this fraction of the state scale (1e-9 m for the paper's oscillator)
EARLY_STOP_RTOL = 3.4e-8
EXTEND = 8  # undecided runs go on to this many times ``periods`` at most


@dataclass
class Orbits:
    """Output of ``orbit_points``, all (n, ...): points (n, periods, d) the latest kept points in
    order, NaN-padded; count, the points in it; period (the label's period, 0: none), lle (1/s),
    failed, reason, sim_time (s of the run), stopped (early, as periodic), q (quarter-period index
    of the last point), kept (periods kept in all, extension included)."""

    points: np.ndarray
    count: np.ndarray
    period: np.ndarray
    lle: np.ndarray
    failed: np.ndarray
    reason: np.ndarray
    sim_time: np.ndarray
    stopped: np.ndarray
    q: np.ndarray
    kept: np.ndarray


def orbit_points(
    engine: Engine,
    state0: np.ndarray,
    *,
    transient: float,
    periods: int,
    lyapunov: bool,
    early_stop: bool = True,
    tol: float = EARLY_STOP_RTOL,
    min_points: int = 8,
    min_time: float | None = None,
    extend: int = EXTEND,
    settle: bool = False,
    d0: float = DEFAULT_D0,
    method: str | None = None,
    on_finish: Callable[[int], object] | None = None,
    q0: int | np.ndarray = 0,
) -> Orbits:
    """Section points, period label and LLE of n runs, one forcing period per engine call.

    Each run's calls depend on nothing but its own trajectory, so its result is the same
    alone or in any batch.

    Args:
      engine: any engine with n frequencies.
      state0: (d,) or (n, d) states at t = 0.
      transient, periods, early_stop, tol, min_points, min_time, extend, settle: see the module
        docstring.
      lyapunov, method, d0: the LLE over the kept part (``vibro.dynamics.lyapunov``; method None: the
        engine's default).
      on_finish: called with the number of runs that finished after each call.
      q0: (n,) or one, where state0 is: 0 at t = 0, or 1 at the first section (phase pi / 2).
    """
    omega = engine.omega
    n = len(omega)
    T = period(omega)
    tracker = perturbations(engine, method, d0=d0) if lyapunov else None
    stop_tol = tol * state_scale(engine.system)
    lle_tol = lle_tolerance(engine.system)
    min_time = default_min_time(engine.system) if min_time is None else min_time
    dim = engine.system.dim
    state = np.array(np.broadcast_to(state0, (n, dim)), dtype=float)
    q = np.array(np.broadcast_to(q0, (n,)), dtype=np.int64)
    if not np.isin(q, (0, 1)).all():
        raise VibroError(f"q0: a run starts at t = 0 (q0 = 0) or at its first section (1), got {q0}")
    q_keep = first_section(omega, transient)
    limit = periods * (extend if early_stop and lyapunov else 1)  # the most periods a run keeps
    label_tol = label_tolerance(engine)
    points = np.full((n, periods, dim), np.nan)  # a ring: kept point j in slot j % periods
    logs = np.full((n, limit), np.nan)
    count = np.zeros(n, dtype=np.int64)
    history = np.full((n, 4 * EARLY_STOP_PERIOD, dim), np.nan)  # the latest section points
    stop_period = np.zeros(n, dtype=np.int64)
    failed = np.zeros(n, dtype=bool)
    reason = np.full(n, "", dtype=object)
    finished = np.zeros(n, dtype=bool)
    rows = np.arange(n)

    while not finished.all():
        live = ~finished
        keeping = live & (q >= q_keep)
        nq = np.where(q == 0, 1, 4)  # the first call lands every run on its first section, q = 1
        if tracker is None:
            seg, growth = engine.advance(state, q, nq, active=live), np.full(n, np.nan)
        else:
            seg, growth = tracker.advance(state, q, nq, live)
        bad = live & seg.failed
        reason[bad] = seg.reason[bad]
        failed |= bad
        q = np.where(live, q + nq, q)
        state = np.where(live[:, None], seg.last, state)

        rec = rows[keeping & ~bad]
        points[rec, count[rec] % periods] = state[rec]
        logs[rec, count[rec]] = growth[rec]
        count[rec] += 1
        history[live] = np.roll(history[live], -1, axis=1)
        history[live, -1] = state[live]

        ok = live & ~bad
        entering = ok & (q == q_keep)
        if early_stop:  # a transient that has settled ends at once
            settled = ok & (q < q_keep)
            settled[settled] = _stop_period(history[settled], stop_tol) > 0
            q_keep[settled] = q[settled]
            entering |= settled
        if tracker is not None:
            tracker.start(entering, state)

        done_now = live & (bad | (count >= limit))
        extended = rows[ok & ~done_now & (count >= periods)]
        if extended.size:  # decided: periodic to the label tolerance (and settled), or chaotic
            window = _in_order(points[extended], count[extended])
            lle_now = average(logs[extended], count[extended], omega[extended])
            k = detect_period(window, tol=label_tol[extended])
            if settle:
                k[~_settled(engine, window, k, lle_now + lle_tol, label_tol[extended], extended)] = 0
            decided = (k > 0) | ((lle_now > lle_tol) & (count[extended] * T[extended] >= min_time))
            done_now[extended[decided]] = True
        if early_stop:
            candidates = rows[ok & ~done_now & (count >= min_points) & (count * T >= min_time)]
            k = _stop_period(history[candidates], stop_tol)
            if settle:
                rate = average(logs[candidates], count[candidates], omega[candidates]) + lle_tol
                k[~_settled(engine, history[candidates], k, rate, label_tol[candidates], candidates)] = 0
            stop_period[candidates] = k
            done_now[candidates] |= k > 0
        finished |= done_now
        if on_finish is not None and done_now.any():
            on_finish(int(done_now.sum()))

    lle = average(logs, count, omega) if lyapunov else np.full(n, np.nan)
    bad_lle = lyapunov & ~failed & ~np.isfinite(lle)
    reason[bad_lle] = "Lyapunov: no finite growth over the kept part"
    failed |= bad_lle
    kept = count.copy()
    points = _in_order(points, kept)
    count = np.minimum(kept, periods)
    points[failed] = np.nan
    stopped = stop_period > 0
    found = np.zeros(n, dtype=np.int64)
    for i in rows[~failed]:
        if stopped[i]:  # the orbit that stopped the run, or a shorter one within the engine's error
            found[i] = detect_period(
                history[i], tol=label_tol[i], max_period=stop_period[i], repeats=EARLY_STOP_REPEATS
            )
        else:  # over all kept points, then the shortest period its latest points already show
            k = detect_period(points[i, : count[i]], tol=label_tol[i])
            latest = detect_period(
                points[i, : count[i]], tol=label_tol[i], max_period=k, repeats=EARLY_STOP_REPEATS
            )
            found[i] = latest or k
    sim_time = q * T / 4
    return Orbits(points, count, found, lle, failed, reason.astype(str), sim_time, stopped, q.copy(), kept)


def _in_order(ring: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """(m, P, d) the points of rings (m, P, d) that have kept (m,) points, oldest first."""
    size = ring.shape[1]
    start = np.where(kept > size, kept % size, 0)
    return np.take_along_axis(ring, ((start[:, None] + np.arange(size)) % size)[:, :, None], axis=1)


def _settled(
    engine: Engine, points: np.ndarray, k: np.ndarray, rate: np.ndarray, tol: np.ndarray, runs: np.ndarray
) -> np.ndarray:
    """(m,) whether the period-k points (m, H, d) of runs ``runs`` (m,), contracting at rate (m,)
    1/s, are within tol (m, d) of their limit (``vibro.dynamics.poincare.distance_to_limit``)."""
    T, error = period(engine.omega[runs]), engine.section_tolerance[runs]
    return (distance_to_limit(points, k, rate, T, error) <= tol).all(axis=-1)


def _stop_period(history: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """(m,) period <= EARLY_STOP_PERIOD to which the latest points (m, H, 4) have converged, or 0."""
    return detect_period(history, tol=tol, max_period=EARLY_STOP_PERIOD, repeats=EARLY_STOP_REPEATS)
