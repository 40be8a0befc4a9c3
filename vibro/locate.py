"""Bifurcation points of any engine's map, located near known ones (the exact engine's).

The orbits are fixed points of P^k (``vibro.shooting``); an engine without a tangent flow
(MuJoCo) gets its multipliers by central differences. The test functions are the
continuation's (``vibro.continuation.TESTS``):

- period doubling, prod(mu + 1): the orbit is shot at fixed omegas, and the sign change is
  located in omega by the secant method, Illinois once bracketed;
- fold, prod(mu - 1): past a fold the orbit does not exist, so omega cannot be the variable.
  The section point's component j with the largest share of the +1 eigenvector (in units of
  the state scale) is fixed instead, and (the other components, omega) are solved for; the
  branch is a graph over x_j through the fold, the test function changes sign in x_j, and
  omega there is the fold's (to second order in the error of x_j).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vibro.continuation import TESTS
from vibro.engines.base import Engine
from vibro.errors import VibroError
from vibro.shooting import FD_STEP, MAX_NEWTON, jacobian, shoot, sorted_eigenvalues
from vibro.systems.scales import state_scale

OMEGA_TOL = 1e-6  # rad/s: a period doubling's bracket, a fold's omega
OMEGA_START = 1e-4  # rad/s, the secant's second point from the start (a period doubling)
STATE_START = 1e-3  # the same for a fold, x_j in units of the state scale
MAX_SHIFT = 0.05  # rad/s, longest secant step of omega before the sign change is bracketed
MAX_STATE_SHIFT = 0.05  # the same for a fold, in units of the state scale
WINDOW = 0.5  # rad/s: no sign change this far from the start is an error
MAX_EVALUATIONS = 40
OMEGA_STEP = 1e-3  # rad/s, central-difference step of dP^k/domega (a fold's Newton only)
# |P^k(x) - x| of the orbits, in units of the state scale: MuJoCo's Euler map is piecewise affine,
# with a kink wherever a contact gains or loses a step (every ~3e-4 of the scale at dt = 1e-4), and
# below that Newton with the differences' averaged Jacobian converges by a factor ~0.3 only; an error
# of 1e-8 in x moves the test function by ~1e-8, far below the differences' own error (~1e-3)
ORBIT_TOL = 1e-8


@dataclass(frozen=True)
class Located:
    """A bifurcation of one engine's map.

    kind: "period-doubling" or "fold"; period: k, of the orbit that bifurcates.
    omega: rad/s, where the test function changes sign.
    bracket: (2,) omega at the two orbits that bracket the sign change, rad/s.
    slope: d test / d omega (period doubling) or d test / d x_j (fold, x_j in units of the state
      scale): the least-squares line through every orbit evaluated.
    curvature: d^2 omega / d x_j^2 across a fold, rad/s per squared state scale (0 for a period doubling).
    state: (d,) the section point there, m and m/s; multipliers: (d,) largest |mu| first.
    test: the test function there.
    samples: (m, 3) every orbit evaluated, in order: the variable (omega, or x_j in units of the
      state scale), omega rad/s, the test function.
    """

    kind: str
    period: int
    omega: float
    bracket: np.ndarray
    slope: float
    curvature: float
    state: np.ndarray
    multipliers: np.ndarray
    test: float
    samples: np.ndarray

    def omega_error(self, test_error: float) -> float:
        """rad/s moved by an error ``test_error`` of the test function: linear in it at a period
        doubling, quadratic at a fold (omega is extremal there)."""
        shift = abs(test_error / self.slope)
        return shift if self.kind == "period-doubling" else 0.5 * abs(self.curvature) * shift**2


@dataclass
class _Orbit:
    """One evaluated point: the variable u, omega, the section point (d,), multipliers (d,), test."""

    u: float
    omega: float
    state: np.ndarray
    mu: np.ndarray
    test: float


def locate(
    engine: Engine,
    kind: str,
    omega: float,
    state: np.ndarray,
    *,
    period: int = 1,
    step: float = FD_STEP,
    tol: float = OMEGA_TOL,
    window: float = WINDOW,
    slope: float | None = None,
) -> Located:
    """The bifurcation of ``engine``'s map nearest to a known one at (omega rad/s, state (d,)).

    engine: its settings (``with_omega`` gives each frequency); kind: "period-doubling" or "fold";
    step: the central-difference step without a tangent flow (``fd_monodromy``), in units of the
    state scale; tol: rad/s, the period doubling's bracket, the fold's omega; slope: an estimate of
    d test / d omega (a period doubling) for the secant's second point, None for a fixed offset.
    Raises VibroError when the orbit cannot be shot or the test function keeps its sign within
    ``window`` rad/s of omega.
    """
    if kind not in ("period-doubling", "fold"):
        raise VibroError(f"kind: expected period-doubling or fold, got {kind!r}")
    state = np.asarray(state, dtype=float)
    test = TESTS[kind]
    if kind == "period-doubling":

        def evaluate(u: float, guess: np.ndarray, _: float) -> _Orbit:
            single = engine.with_omega(np.array([u]))
            orbit = shoot(single, guess, period=period, tol=ORBIT_TOL, fd_step=step)
            return _Orbit(u, u, orbit.state[0], orbit.multipliers[0], test(orbit.multipliers[0]))

        first = evaluate(omega, state, omega)
        second = OMEGA_START if slope is None else float(np.clip(-first.test / slope, -MAX_SHIFT, MAX_SHIFT))
    else:
        xs = state_scale(engine.system)
        _, m, _, _ = jacobian(engine.with_omega(np.array([omega])), state[None], period, fd_step=step)
        mu, vectors = np.linalg.eig(m[0])
        j = int(np.argmax(np.abs(vectors[:, np.argmin(np.abs(mu - 1))]) / xs))

        def evaluate(u: float, guess: np.ndarray, w: float) -> _Orbit:
            x, w, mu = _fixed_component(engine, guess, w, j, u * xs[j], period, step)
            return _Orbit(u, w, x, mu, test(mu))

        first = evaluate(state[j] / xs[j], state, omega)
        second = STATE_START
    return _secant(evaluate, first, first.u + second, kind, period, tol, window)


def _secant(
    evaluate: Callable[[float, np.ndarray, float], _Orbit],
    first: _Orbit,
    u1: float,
    kind: str,
    period: int,
    tol: float,
    window: float,
) -> Located:
    """Secant steps from first and u1 until the test changes sign, then Illinois until converged."""
    points = [first]
    a, b = first, evaluate(u1, *_predict(points, u1))
    points.append(b)
    fa, fb = a.test, b.test
    longest = MAX_SHIFT if kind == "period-doubling" else MAX_STATE_SHIFT
    while not (fa * fb < 0 and _converged(kind, a, b, points, tol)):
        if len(points) == MAX_EVALUATIONS or abs(b.omega - first.omega) > window:
            raise VibroError(
                f"locate: no {kind} within {window:g} rad/s of omega={first.omega:.9g} rad/s "
                f"after {len(points)} orbits (test {fa:.2e}, {fb:.2e})"
            )
        if fb == fa:
            raise VibroError(f"locate: the {kind} test function is flat at omega={b.omega:.9g} rad/s")
        u = b.u - fb * (b.u - a.u) / (fb - fa)
        if fa * fb < 0:
            if not min(a.u, b.u) < u < max(a.u, b.u):
                u = 0.5 * (a.u + b.u)
        else:
            u = b.u + float(np.clip(u - b.u, -longest, longest))
        c = evaluate(u, *_predict(points, u))
        points.append(c)
        if fa * fb < 0 and c.test * fb > 0:
            fa *= 0.5  # Illinois: b's side is kept, a's value is halved
        else:
            a, fa = b, fb
        b, fb = c, c.test
    best = min((a, b), key=lambda p: abs(p.test))
    return Located(
        kind=kind,
        period=period,
        omega=float(best.omega),
        bracket=np.array([a.omega, b.omega]),
        slope=float(np.polyfit([p.u for p in points], [p.test for p in points], 1)[0]),
        curvature=0.0 if kind == "period-doubling" else _curvature(points, best.u),
        state=best.state,
        multipliers=best.mu,
        test=float(best.test),
        samples=np.array([(p.u, p.omega, p.test) for p in points]),
    )


def _converged(kind: str, a: _Orbit, b: _Orbit, points: list[_Orbit], tol: float) -> bool:
    """A period doubling: the bracket is within tol in omega. A fold: omega at the bracket's ends
    is within tol of the vertex of the parabola omega(u) through the points nearest to it."""
    if kind == "period-doubling":
        return abs(a.omega - b.omega) < tol
    if len(points) < 3:
        return False
    return 0.125 * abs(_curvature(points, 0.5 * (a.u + b.u))) * (a.u - b.u) ** 2 < tol


def _predict(points: list[_Orbit], u: float) -> tuple[np.ndarray, float]:
    """(state, omega) at u, linear through the two evaluated points nearest to it."""
    if len(points) == 1:
        return points[0].state, points[0].omega
    p, q = sorted(points, key=lambda o: abs(o.u - u))[:2]
    t = (u - p.u) / (q.u - p.u)
    return p.state + t * (q.state - p.state), p.omega + t * (q.omega - p.omega)


def _curvature(points: list[_Orbit], u: float) -> float:
    """d^2 omega / d u^2 of the parabola through the three evaluated points nearest to u."""
    (u0, w0), (u1, w1), (u2, w2) = sorted(
        (p.u, p.omega) for p in sorted(points, key=lambda p: abs(p.u - u))[:3]
    )
    return 2 * ((w2 - w1) / (u2 - u1) - (w1 - w0) / (u1 - u0)) / (u2 - u0)


def _fixed_component(
    engine: Engine, state: np.ndarray, omega: float, j: int, value: float, k: int, step: float
) -> tuple[np.ndarray, float, np.ndarray]:
    """The period-k orbit with x_j = value: Newton on P^k(x, omega) - x over (x without x_j, omega).

    Returns its section point (d,), omega rad/s and multipliers (d,).
    """
    scale = state_scale(engine.system)
    d = engine.system.dim
    free = np.arange(d) != j
    x = np.array(state, dtype=float)
    x[j] = value
    for _ in range(MAX_NEWTON):
        end, m, failed, reason = jacobian(engine.with_omega(np.array([omega])), x[None], k, fd_step=step)
        shifted = engine.with_omega(np.array([omega + OMEGA_STEP, omega - OMEGA_STEP]))
        ends = shifted.advance(np.repeat(x[None], 2, axis=0), np.ones(2, dtype=np.int64), 4 * k)
        if failed[0] or ends.failed.any():
            raise VibroError(f"locate: the run failed at omega={omega:g} rad/s ({reason[0]})")
        f = end[0] - x
        if np.abs(f / scale).max() < ORBIT_TOL:
            return x, omega, sorted_eigenvalues(m[0])
        jac = m[0] - np.eye(d)
        jac[:, j] = (ends.last[0] - ends.last[1]) / (2 * OMEGA_STEP)  # x_j is fixed: omega's column
        dz = np.linalg.solve(jac, -f)
        if not (np.isfinite(dz).all() and abs(dz[j]) < WINDOW):
            break
        x[free] += dz[free]
        omega += float(dz[j])
    raise VibroError(
        f"locate: no period-{k} orbit with x_{j + 1} = {value:.6g} near omega={omega:g} rad/s "
        "(Newton diverged)"
    )
