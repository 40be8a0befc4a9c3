"""Periodic orbits by shooting: fixed points of the k-period stroboscopic map, P^k(x) = x.

P advances a state by one forcing period from a section, q = 1 + 4j quarter periods
(``vibro.engines.base``, ``vibro.dynamics.poincare``); the flow is T-periodic, so P^k is the same map
from every section and the shooting starts at q = 1. Newton's method solves
F(x) = P^k(x) - x with the Jacobian M - I, M = DP^k the monodromy matrix, carried by an
engine's tangent flow (``TangentEngine``: the exact engine, saltation matrices included) as
4 copies of each state with tangents e_1..e_4. An engine without a tangent flow (MuJoCo) gets M
by central differences (``fd_monodromy``): 2d copies x +- h_j e_j and x itself, stepped alike in
one batch, which needs uniform steps (``Engine.uniform_steps``). The Floquet multipliers are M's
eigenvalues; the orbit is stable when all |mu| < 1. A stroboscopic section needs no phase condition.

The orbit's distance to the obstacle (``orbit_gaps``) is the gap at every local minimum of it,
i.e. every peak towards a stop, in contact (gap < 0) or not. The exact engine locates them as it
locates switches, as the crossings of each stop's rate d' = 0 (markers, ``ReferenceEngine``), and
counts the contacts as the entries into a stop: exact however short a contact is (the "literal"
obstacle force's bounce lasts ~1e-5 s). A stepped engine's gaps are read from samples on its
steps: the gap's cubic Hermite interpolant (gap and rate at both ends of each sample interval) at
every local minimum, its contacts where the samples or the interpolant enter a stop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vibro.engines.base import Engine, TangentEngine, period
from vibro.engines.reference import ReferenceEngine
from vibro.errors import VibroError
from vibro.systems.scales import fastest_rate, state_scale

# residual |P^k(x) - x| of a converged orbit, in units of the state scale
NEWTON_TOL = 1e-12
MAX_NEWTON = 25
# an orbit whose peak nearest to the obstacle is within this fraction of the state scale of it
# grazes (1e-7 m for the paper's oscillator): its map is not smooth there
GRAZING_RTOL = 3.4e-6
# longest spacing h of a stepped engine's samples the gaps are read from, as the phase
# fastest_rate * h, rad: the Hermite interpolant's error at a peak is ~ (rate h)^4 / 384 of the
# motion's amplitude at that rate, 1.5e-6 of it at the fastest (a contact's penetration); the
# paper's oscillator: h = 0.22 ms, 20 samples per 4.5 ms contact
GAP_SAMPLE_PHASE = 0.155
# central-difference step of ``fd_monodromy``, in units of the state scale (5.9e-5 m, 1.8e-3 m/s for
# the paper's oscillator), from the measured error against the step (docs/contact-vs-penalty.md, section 8)
FD_STEP = 2e-3


@dataclass(frozen=True)
class Gaps:
    """The distance to the stops of n orbits over k periods (``orbit_gaps``).

    min_gap: (n,) m, the least gap; peak_gap: (n,) m, the signed gap of the peak nearest to a stop;
    impacts: (n,) contacts per orbit; returns: (n, k, d) the section points P^j(state), j = 1..k.
    """

    min_gap: np.ndarray
    peak_gap: np.ndarray
    impacts: np.ndarray
    returns: np.ndarray

    @classmethod
    def concatenate(cls, parts: list[Gaps]) -> Gaps:
        """The gaps of several batches of orbits, in order."""
        return cls(
            *(
                np.concatenate([getattr(g, f) for g in parts])
                for f in ("min_gap", "peak_gap", "impacts", "returns")
            )
        )


@dataclass(frozen=True)
class Orbit:
    """Period-k orbits of the stroboscopic map at n frequencies.

    omega: (n,) rad/s.
    period: k, forcing periods per orbit.
    state: (n, d) the section point at q = 1 (q1, q1', ..., qN, qN'), m and m/s.
    multipliers: (n, d) complex Floquet multipliers, the eigenvalues of the monodromy
      matrix DP^k, largest |mu| first.
    monodromy: (n, d, d) DP^k at ``state``.
    min_gap: (n,) smallest distance to the obstacle over the orbit, m (< 0: in contact).
    peak_gap: (n,) the gap at the orbit's peak nearest to the obstacle (signed), m: 0 at grazing.
    impacts: (n,) contacts per orbit (entries into a stop).
    residual: (n,) |P^k(x) - x| in units of the state scale.
    iterations: (n,) Newton iterations taken.
    """

    omega: np.ndarray
    period: int
    state: np.ndarray
    multipliers: np.ndarray
    monodromy: np.ndarray
    min_gap: np.ndarray
    peak_gap: np.ndarray
    impacts: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        """(n,) True where every multiplier is inside the unit circle."""
        return np.abs(self.multipliers).max(axis=1) < 1.0

    @property
    def floquet_exponent(self) -> np.ndarray:
        """(n,) leading Floquet exponent log|mu_1| / (k T), 1/s: the orbit's LLE."""
        return np.log(np.abs(self.multipliers[:, 0])) / (self.period * period(self.omega))


def monodromy(
    engine: Engine, state: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """P^k and its Jacobian at n states (n, d), one per frequency of ``engine``.

    Returns P^k(state) (n, d), the monodromy matrices DP^k (n, d, d), and failed, reason (n,).
    """
    _require_tangent(engine)
    n, d = len(engine.omega), engine.system.dim
    copies: TangentEngine = engine.with_omega(np.repeat(engine.omega, d))  # type: ignore[assignment]
    seg, tangent = copies.advance_tangent(
        np.repeat(np.asarray(state, dtype=float), d, axis=0),
        np.ones(d * n, dtype=np.int64),
        4 * k,
        np.tile(np.eye(d), (n, 1)),
    )
    # copy d i + j carries e_j: column j of M
    matrix = tangent.reshape(n, d, d).transpose(0, 2, 1)
    failed = seg.failed.reshape(n, d).any(axis=1)
    return seg.last[::d], matrix, failed, seg.reason[::d]


def fd_monodromy(
    engine: Engine, state: np.ndarray, k: int, *, step: float = FD_STEP
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """P^k and its Jacobian by central differences at n states (n, d), one per frequency of
    ``engine``, for any engine with uniform steps.

    Column j of DP^k is (P^k(x + h_j e_j) - P^k(x - h_j e_j)) / (2 h_j), h_j = step * the state
    scale's component j; the 2d copies and x itself are 2d + 1 simulations per frequency in one
    ``advance``. Returns as ``monodromy``: P^k(state) (n, d), DP^k (n, d, d), failed, reason (n,).
    """
    if not engine.uniform_steps:
        raise VibroError(
            f"engine: finite differences need uniform steps; this {engine.name} engine refines them "
            "around impacts (coarse_dt), build it without"
        )
    n, d = len(engine.omega), engine.system.dim
    h = step * state_scale(engine.system)
    offsets = np.concatenate([np.zeros((1, d)), np.diag(h), -np.diag(h)])  # (2d + 1, d)
    copies = engine.with_omega(np.repeat(engine.omega, 2 * d + 1))
    start = (np.asarray(state, dtype=float)[:, None] + offsets).reshape(-1, d)
    seg = copies.advance(start, np.ones(len(start), dtype=np.int64), 4 * k)
    end = seg.last.reshape(n, 2 * d + 1, d)
    # row j of the difference is column j of M
    matrix = ((end[:, 1 : d + 1] - end[:, d + 1 :]) / (2 * h[:, None])).transpose(0, 2, 1)
    failed = seg.failed.reshape(n, 2 * d + 1)
    reason = seg.reason.reshape(n, 2 * d + 1)[np.arange(n), failed.argmax(axis=1)]
    return end[:, 0], matrix, failed.any(axis=1), reason


def jacobian(
    engine: Engine, state: np.ndarray, k: int, *, fd_step: float = FD_STEP
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``monodromy`` where the engine has a tangent flow, else ``fd_monodromy`` with step fd_step."""
    if "tangent" in engine.lyapunov_methods:
        return monodromy(engine, state, k)
    return fd_monodromy(engine, state, k, step=fd_step)


def orbit_gaps(engine: Engine, state: np.ndarray, k: int) -> Gaps:
    """The gaps of the orbits through states (n, d) over k periods (``System.impact_gap``)."""
    state = np.asarray(state, dtype=float)
    if isinstance(engine, ReferenceEngine):
        return _located_gaps(engine, state, k)
    # a stepped engine samples on its steps: one frequency at a time, at the fewest samples that
    # divide its quarter period's steps
    h = GAP_SAMPLE_PHASE / fastest_rate(engine.system)
    parts = []
    for i, omega in enumerate(engine.omega):
        steps = round(period(omega) / (4 * engine.dt[i]))
        least = int(np.ceil(period(omega) / (4 * h)))
        samples = next((s for s in range(least, steps) if steps % s == 0), steps)
        parts.append(_gaps(engine.with_omega(engine.omega[i : i + 1]), state[i : i + 1], k, samples))
    return Gaps.concatenate(parts)


def _located_gaps(engine: ReferenceEngine, state: np.ndarray, k: int) -> Gaps:
    """``orbit_gaps`` from the exact engine's crossings: the contacts are the entries into a stop,
    the peaks the crossings of the nearest stop's rate d' = 0 from approaching to receding."""
    n, count = len(state), len(engine.system.surfaces)
    contact = np.array(engine.system.stop_surfaces, dtype=int)  # (S,)
    normals, offsets = engine.normals[contact], engine.offsets[contact]  # (S, d) over the positions
    # each stop's d' = 0: a surface of the system's (an asymmetric damper on its link), a marker
    # added for another stop (on its link, the other side), or a new marker; d' = orient * its function
    planes = {i: v for i, v in enumerate(engine.normals[:count]) if engine.offsets[i] == 0}
    surface, orient, markers = np.zeros(len(contact), dtype=int), np.ones(len(contact)), []
    for j, rate in enumerate(np.roll(normals, 1, axis=1)):  # a normal moved onto the velocities
        found = next(((i, o) for i, v in planes.items() for o in (1, -1) if (v == o * rate).all()), None)
        if found is None:
            found = (count + len(markers), 1)
            planes[found[0]] = rate
            markers.append(rate)
        surface[j], orient[j] = found
    seg, cross = engine.with_markers(np.reshape(markers, (-1, state.shape[-1]))).advance_crossings(
        state, np.ones(n, dtype=np.int64), 4 * k, samples=k
    )
    impacts = np.bincount(cross.row[cross.beyond & np.isin(cross.surface, contact)], minlength=n)
    sections = np.concatenate([state[:, None], seg.state], axis=1)
    min_gap, peak_gap = engine.system.impact_gap(sections).min(axis=1), np.full(n, np.inf)
    if contact.size:
        gaps = offsets - cross.state @ normals.T  # (e, S)
        nearest = np.argmin(gaps, axis=1)
        # the nearest stop's d' falls through 0
        peak = (cross.surface == surface[nearest]) & (cross.beyond == (orient[nearest] < 0))
        rows, value = cross.row[peak], gaps[peak, nearest[peak]]
        np.minimum.at(min_gap, rows, value)
        order = np.lexsort((np.abs(value), rows))
        first_rows, first = np.unique(rows[order], return_index=True)
        peak_gap[first_rows] = value[order][first]
    return Gaps(min_gap, peak_gap, impacts, seg.state)


def _gaps(engine: Engine, state: np.ndarray, k: int, per_quarter: int) -> Gaps:
    """``orbit_gaps`` from per_quarter samples of each quarter period."""
    n, quarters = len(engine.omega), 4 * k
    # the quarter periods' starts, then every quarter sampled at once: one simulation each
    starts = engine.advance(state, np.ones(n, dtype=np.int64), quarters, samples=quarters).state
    starts = np.concatenate([state[:, None], starts[:, :-1]], axis=1)  # (n, 4k, d)
    d = state.shape[-1]
    parts = engine.with_omega(np.repeat(engine.omega, quarters))
    q0 = np.tile(1 + np.arange(quarters), n)
    seg = parts.advance(starts.reshape(-1, d), q0, 1, samples=per_quarter)
    states = np.concatenate([state[:, None], seg.state.reshape(n, quarters * per_quarter, d)], axis=1)
    per_period = 4 * per_quarter
    gap = engine.system.impact_gap(states)  # (n, s + 1)
    moved = states.copy()
    moved[..., 0::2] += states[..., 1::2]
    h = period(engine.omega)[:, None] / per_period
    step = (engine.system.impact_gap(moved) - gap) * h  # the gap is affine: rate * h
    # Hermite cubic on each interval: p(s) = a s^3 + b s^2 + c s + d, s in [0, 1]
    g0, g1, r0, r1 = gap[:, :-1], gap[:, 1:], step[:, :-1], step[:, 1:]
    a, b = 2 * g0 - 2 * g1 + r0 + r1, -3 * g0 + 3 * g1 - 2 * r0 - r1
    peak = (r0 < 0) & (r1 >= 0)  # the gap turns from falling to rising: a peak of x2
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = np.sqrt(np.maximum(b**2 - 3 * a * r0, 0.0))
        # the root of p' = 3a s^2 + 2b s + c with p'' > 0, in the stable form
        s = np.where(np.abs(a) > 1e-300, (-b + disc) / (3 * a), -r0 / (2 * b))
        s = np.where(b > 0, -r0 / (b + disc), s)
    s = np.clip(np.nan_to_num(s, nan=0.5), 0.0, 1.0)
    value = ((a * s + b) * s + r0) * s + g0
    peaks = np.where(peak, np.minimum(value, np.minimum(g0, g1)), np.inf)
    nearest = np.argmin(np.abs(peaks), axis=1)
    peak_gap = peaks[np.arange(n), nearest]
    min_gap = np.minimum(gap.min(axis=1), peaks.min(axis=1))
    # contacts: a sample interval entering a stop, or one the interpolant dips into a stop within
    entries = (g0 >= 0) & (g1 < 0) | peak & (g0 >= 0) & (g1 >= 0) & (value < 0)
    impacts = entries.sum(axis=1)
    return Gaps(min_gap, peak_gap, impacts, states[:, per_period::per_period])


def shoot(
    engine: Engine,
    state0: np.ndarray,
    *,
    period: int = 1,
    tol: float = NEWTON_TOL,
    max_iter: int = MAX_NEWTON,
    grazing_rtol: float = GRAZING_RTOL,
    fd_step: float = FD_STEP,
) -> Orbit:
    """Period-k orbits by Newton's method on P^k(x) - x, at each of the engine's n frequencies.

    Args:
      engine: n frequencies; the monodromy matrix comes from its tangent flow (a
        ``TangentEngine``: the reference), else by central differences (``fd_monodromy``).
      state0: (d,) or (n, d) initial guesses of the section point at q = 1, m and m/s.
      period: k, forcing periods per orbit.
      tol: convergence, |P^k(x) - x| in units of the state scale (``state_scale``).
      max_iter: Newton iterations before giving up.
      grazing_rtol: an orbit with a peak this close to the obstacle (in units of the state
        scale) is an error; 0 accepts every orbit.
      fd_step: the central-difference step without a tangent flow, in units of the state scale.
    Raises VibroError naming the frequency when Newton diverges or the orbit grazes.
    """
    if not (isinstance(period, int | np.integer) and period >= 1):
        raise VibroError(f"period: must be an integer >= 1, got {period!r}")
    n = len(engine.omega)
    scale = state_scale(engine.system)
    d = engine.system.dim
    x = np.array(np.broadcast_to(state0, (n, d)), dtype=float)
    residual = np.full(n, np.inf)
    iterations = np.zeros(n, dtype=np.int64)
    matrix = np.zeros((n, d, d))
    todo = np.ones(n, dtype=bool)
    for it in range(max_iter + 1):
        end, m, failed, reason = jacobian(engine, x, period, fd_step=fd_step)
        if failed.any():
            i = int(np.argmax(failed))
            raise VibroError(f"shooting: omega={engine.omega[i]:g} rad/s: the run failed ({reason[i]})")
        f = end - x
        res = np.abs(f / scale).max(axis=1)
        matrix[todo], residual[todo], iterations[todo] = m[todo], res[todo], it
        todo &= ~(res < tol)
        if not todo.any() or it == max_iter:
            break
        dx = np.linalg.solve(m[todo] - np.eye(d), -f[todo][:, :, None])[:, :, 0]
        x[todo] += dx
    if todo.any():
        i = int(np.argmax(todo))
        raise VibroError(
            f"shooting: Newton diverged at omega={engine.omega[i]:g} rad/s (period {period}): "
            f"residual {residual[i]:.1e} of the state scale after {max_iter} iterations"
        )
    gaps = orbit_gaps(engine, x, period)
    min_gap, peak_gap, impacts = gaps.min_gap, gaps.peak_gap, gaps.impacts
    grazing = np.abs(peak_gap) < grazing_rtol * scale[0]
    if grazing.any():
        i = int(np.argmax(grazing))
        raise VibroError(
            f"shooting: the orbit at omega={engine.omega[i]:g} rad/s grazes the obstacle "
            f"(peak gap {peak_gap[i]:.1e} m): its map is not smooth there"
        )
    return Orbit(
        omega=engine.omega.copy(),
        period=int(period),
        state=x,
        multipliers=sorted_eigenvalues(matrix),
        monodromy=matrix,
        min_gap=min_gap,
        peak_gap=peak_gap,
        impacts=impacts,
        residual=residual,
        iterations=iterations,
    )


def sorted_eigenvalues(matrix: np.ndarray) -> np.ndarray:
    """(..., d) eigenvalues of matrices (..., d, d), largest modulus first."""
    mu = np.linalg.eigvals(matrix)
    order = np.argsort(-np.abs(mu), axis=-1, kind="stable")
    return np.take_along_axis(mu, order, axis=-1)


def _require_tangent(engine: Engine) -> None:
    if "tangent" not in engine.lyapunov_methods:
        raise VibroError(
            f"engine: shooting needs the tangent map (Jacobians); the {engine.name} engine has none, "
            "use the reference engine"
        )
