"""Bifurcation points of any engine's map, located near known ones (the exact engine's).

The orbits are fixed points of P^k shot at fixed omegas (``vibro.orbits.shooting.shoot``); an engine
without a tangent flow (MuJoCo) gets its multipliers by central differences. The test functions
are the continuation's (``vibro.orbits.continuation.problem.TESTS``):

- period doubling, prod(mu + 1), changes sign in omega: located by the secant method, Illinois
  once bracketed;
- fold, prod(mu - 1): past the fold the orbit does not exist, so the test function vanishes
  like sqrt(|omega - omega_fold|) on the side where it does; its square is linear in omega, and
  its least-squares line through orbits 0.005-0.04 rad/s from the known fold extrapolates it
  to 0 (for the exact map, 7.7e-4 rad/s before the fold at 6.9696: an engine's fold is best
  measured against the exact one extrapolated alike). Closer, MuJoCo's orbits are not reached
  by Newton, or their test function is lost in the differences' error: its Euler map is
  piecewise affine, and its Jacobian jumps wherever a contact gains or loses a step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vibro.engines.base import Engine
from vibro.errors import VibroError
from vibro.orbits.continuation.problem import TESTS
from vibro.orbits.shooting import FD_STEP, shoot

OMEGA_TOL = 1e-6  # rad/s: a period doubling's bracket, a fold's distance to its estimate
OMEGA_START = 1e-4  # rad/s, the secant's second point from the start (a period doubling)
MAX_SHIFT = 0.05  # rad/s, longest secant step of omega before the sign change is bracketed
# rad/s from a known fold, on its orbits' side: where test^2 is sampled. Closer, MuJoCo's test
# function (~0.03 at 0.005) is lost in the differences' error (~3e-3 at omega = 6.97, dt = 2.5e-5)
FOLD_DISTANCES = (0.04, 0.02, 0.01, 0.005)
FOLD_REACH = 0.01  # rad/s: the closest orbit is this near to the line's root, or the window moves there
WINDOW = 0.5  # rad/s: no sign change this far from the start is an error
MAX_EVALUATIONS = 40
# |P^k(x) - x| of the orbits without a tangent flow, in units of the state scale (1.5e-6 m for the
# paper's oscillator).
# MuJoCo's Euler map is piecewise affine: a kink wherever a contact gains or loses a step, every
# ~4e-5 of the scale along x2 at omega = 6.92, dt = 2.5e-5, with local slopes 1.1 and 2.4 either side
# of one (the exact map's: 1.2). Newton with the differences' Jacobian, averaged over ~50 pieces,
# then does not converge below ~1e-4 there: its residual wanders between 1e-5 and 2.5e-4. The
# test functions come from that averaged Jacobian, which moves by ~1e-3 over 5e-5 of the scale.
ORBIT_TOL = 5e-5
ORBIT_ITER = 8


@dataclass(frozen=True)
class Located:
    """A bifurcation of one engine's map.

    kind: "period-doubling" or "fold"; period: k, of the orbit that bifurcates.
    omega: rad/s, where the test function changes sign (a period doubling) or where its square
      extrapolates to 0 (a fold).
    bracket: (2,) rad/s: the two orbits that bracket the sign change, or the fold and the root of
      the line through the two orbits closest to it (the extrapolation's spread).
    slope: d test / d omega, the least-squares line through every orbit evaluated (a period
      doubling) or of test^2 (a fold), (rad/s)^-1.
    state: (d,) the section point of the orbit closest to it, m and m/s; multipliers: (d,) there,
      largest |mu| first; test: the test function there.
    samples: (m, 2) every orbit evaluated, in order: omega rad/s, the test function.
    """

    kind: str
    period: int
    omega: float
    bracket: np.ndarray
    slope: float
    state: np.ndarray
    multipliers: np.ndarray
    test: float
    samples: np.ndarray

    def omega_error(self, test_error: float) -> float:
        """rad/s moved by an error ``test_error`` of the test function at ``state``."""
        if self.kind == "period-doubling":
            return abs(test_error / self.slope)
        return abs(((self.test + test_error) ** 2 - self.test**2) / self.slope)


@dataclass
class _Orbit:
    """One evaluated orbit: omega rad/s, the section point (d,), multipliers (d,), the test function."""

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
    side: int = 0,
    step: float = FD_STEP,
    tol: float = OMEGA_TOL,
    window: float = WINDOW,
    slope: float | None = None,
) -> Located:
    """The bifurcation of ``engine``'s map nearest to a known one, from an orbit near it.

    engine: its settings (``with_omega`` gives each frequency); kind: "period-doubling" or "fold";
    omega: rad/s, state: (d,) a guess of the orbit's section point there (the known point's);
    side: a fold's orbits exist at omega above it (+1) or below it (-1); step: the
    central-difference step without a tangent flow (``fd_monodromy``), in units of the state
    scale; tol: rad/s, a period doubling's bracket; slope: an estimate of d test / d omega at a
    period doubling (the secant's second point), None for a fixed offset.
    Raises VibroError when the orbit cannot be shot or nothing is found within ``window`` rad/s.
    """
    if kind not in ("period-doubling", "fold"):
        raise VibroError(f"kind: expected period-doubling or fold, got {kind!r}")
    if kind == "fold" and side not in (-1, 1):
        raise VibroError(f"side: a fold needs the side its orbits exist on, +1 or -1, got {side!r}")
    test = TESTS[kind]

    # an engine with a tangent flow has a smooth map: Newton to its own tolerance
    exact = "tangent" in engine.lyapunov_methods
    newton = {} if exact else {"tol": ORBIT_TOL, "max_iter": ORBIT_ITER}

    def evaluate(w: float, guess: np.ndarray) -> _Orbit:
        single = engine.with_omega(np.array([w]))
        orbit = shoot(single, guess, period=period, fd_step=step, **newton)
        return _Orbit(w, orbit.state[0], orbit.multipliers[0], test(orbit.multipliers[0]))

    state = np.asarray(state, dtype=float)
    if kind == "fold":
        return _fold(evaluate, omega, state, side, period, window)
    first = evaluate(omega, state)
    second = OMEGA_START if slope is None else float(np.clip(-first.test / slope, -MAX_SHIFT, MAX_SHIFT))
    return _secant(evaluate, first, omega + second, period, tol, window)


def _secant(
    evaluate: Callable[[float, np.ndarray], _Orbit],
    first: _Orbit,
    omega1: float,
    period: int,
    tol: float,
    window: float,
) -> Located:
    """Secant steps from first and omega1 until the test changes sign, then Illinois to tol."""
    points = [first]
    a, b = first, evaluate(omega1, _predict(points, omega1))
    points.append(b)
    fa, fb = a.test, b.test
    while not (fa * fb < 0 and abs(a.omega - b.omega) < tol):
        if len(points) == MAX_EVALUATIONS or abs(b.omega - first.omega) > window or fb == fa:
            raise VibroError(
                f"locate: no period-doubling within {window:g} rad/s of omega={first.omega:.9g} rad/s "
                f"after {len(points)} orbits (test {fa:.2e}, {fb:.2e})"
            )
        w = b.omega - fb * (b.omega - a.omega) / (fb - fa)
        if fa * fb < 0:
            if not min(a.omega, b.omega) < w < max(a.omega, b.omega):
                w = 0.5 * (a.omega + b.omega)
        else:
            w = b.omega + float(np.clip(w - b.omega, -MAX_SHIFT, MAX_SHIFT))
        c = evaluate(w, _predict(points, w))
        points.append(c)
        if fa * fb < 0 and c.test * fb > 0:
            fa *= 0.5  # Illinois: b's side is kept, a's value is halved
        else:
            a, fa = b, fb
        b, fb = c, c.test
    best = min((a, b), key=lambda p: abs(p.test))
    slope = np.polyfit([p.omega for p in points], [p.test for p in points], 1)[0]
    return _located("period-doubling", period, best.omega, (a.omega, b.omega), slope, best, points)


def _fold(
    evaluate: Callable[[float, np.ndarray], _Orbit],
    omega: float,
    state: np.ndarray,
    side: int,
    period: int,
    window: float,
) -> Located:
    """test^2 against omega through the orbits FOLD_DISTANCES from a center on the fold's orbits'
    side ``side`` (those that can be shot): the root of its least-squares line. The center starts
    at the known fold and moves to the root until the closest orbit is within FOLD_REACH of it;
    where fewer than 3 orbits can be shot it moves away from the fold by the largest distance."""
    points: list[_Orbit] = []
    center = omega
    while abs(center - omega) <= window:
        near = []
        for distance in FOLD_DISTANCES:
            w = center + side * distance
            try:
                near.append(evaluate(w, _predict(points + near, w) if points + near else state))
            except VibroError:  # past the fold, or Newton cannot reach the orbit
                continue
        points += near
        if len(near) < 3:
            center += side * FOLD_DISTANCES[0]
            continue
        w = np.array([p.omega for p in near])
        square = np.array([p.test**2 for p in near])
        slope, intercept = np.polyfit(w, square, 1)
        estimate = -intercept / slope
        if abs(near[-1].omega - estimate) <= FOLD_REACH:
            closest = w[-1] - square[-1] * (w[-1] - w[-2]) / (square[-1] - square[-2])
            return _located("fold", period, estimate, (estimate, closest), slope, near[-1], points)
        center = estimate
    raise VibroError(
        f"locate: no fold within {window:g} rad/s of omega={omega:.9g} rad/s ({len(points)} orbits)"
    )


def _located(kind, period, omega, bracket, slope, at: _Orbit, points: list[_Orbit]) -> Located:
    return Located(
        kind=kind,
        period=period,
        omega=float(omega),
        bracket=np.array(bracket, dtype=float),
        slope=float(slope),
        state=at.state,
        multipliers=at.mu,
        test=float(at.test),
        samples=np.array([(p.omega, p.test) for p in points]),
    )


def _predict(points: list[_Orbit], omega: float) -> np.ndarray:
    """(d,) the section point at omega, linear through the two evaluated orbits nearest to it."""
    if len(points) == 1:
        return points[0].state
    p, q = sorted(points, key=lambda o: abs(o.omega - omega))[:2]
    if q.omega == p.omega:
        return p.state
    return p.state + (omega - p.omega) / (q.omega - p.omega) * (q.state - p.state)
