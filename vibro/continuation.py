"""Branches of periodic orbits followed in omega or in any parameter, and their bifurcations.

Pseudo-arclength continuation of the fixed points of P^k (``vibro.shooting``) in
y = (x / state scale, p / parameter scale): a predictor along the branch's tangent, then Newton
on [P^k(x) - x; t . (y - y_pred)] = 0, so the branch passes folds. dP^k/dp is a central
difference. The step grows when the corrector converges fast and halves when it fails; near
grazing it is at most ``GRAZING_FRACTION`` of the predicted arclength to it (the map's
Jacobian grows like 1 / sqrt(distance) there).

Bifurcations are detected between consecutive points by sign changes of test functions of the
multipliers, and located by safeguarded regula falsi (Illinois) on the chord between them:

- fold: prod(mu - 1) (a multiplier through +1 where the parameter turns back; else a branch point);
- period doubling: prod(mu + 1) (through -1); the period-2k branch is then followed from the
  point, started along the -1 eigenvector;
- Neimark-Sacker: prod_{i<j} (mu_i mu_j - 1), where the pair is complex (a real pair with
  mu_i mu_j = 1 is a neutral saddle, not a bifurcation);
- grazing: the number of impacts changes; located on the signed gap of the peak nearest to the
  obstacle.
"""

from __future__ import annotations

import csv
import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vibro.engines.reference import ReferenceEngine
from vibro.errors import VibroError
from vibro.shooting import NEWTON_TOL, monodromy, orbit_gaps, sorted_eigenvalues
from vibro.systems import ImpactOscillator, Parameters, SystemDescription, load_system
from vibro.systems.scales import state_scale

FD_STEP = 1e-6  # central-difference step of dP/dp, in units of the parameter scale
CORRECTOR_ITER = 8  # Newton iterations of a corrector before the step is halved
GRAZING_FRACTION = 0.5  # longest step near grazing, as a fraction of the predicted distance to it
MAX_TURN = 0.2  # rad, largest angle between consecutive tangents
LOCATE_TOL = 1e-9  # bifurcation points to this fraction of the parameter scale
LOCATE_ITER = 60
# a period-2k orbit whose halves coincide to this fraction of the state scale has returned to
# the period-k branch (a period-halving point, found on that branch)
COLLAPSE_RTOL = 1e-6
# branch switching at a period doubling: parameter shifts (parameter scale) and displacements
# along the -1 eigenvector (state scale) tried as starts of the period-2k orbit
SWITCH_SHIFTS = (1e-3, 1e-2)
SWITCH_AMPLITUDES = (1e-4, 1e-3, 1e-2, 0.1)
SWITCH_ITER = 40  # Newton iterations of a switch: P^2k - I is nearly singular near the point
KINDS = ("fold", "branch-point", "period-doubling", "neimark-sacker", "grazing")


@dataclass(frozen=True, kw_only=True)
class Family:
    """The reference engine along one parameter: omega, or one of the system's parameters at
    the fixed frequency ``omega`` (rad/s). params: None for the system file's defaults."""

    param: str = "omega"
    description: SystemDescription = field(default_factory=lambda: load_system("vibro-impact"))
    params: Parameters | None = None
    omega: float = 1.0
    obstacle_force: str = "offset"

    def __post_init__(self) -> None:
        if self.params is None:
            object.__setattr__(self, "params", self.description.parameters)
        names = ("omega", *self.params.names)
        if self.param not in names:
            raise VibroError(f"param: unknown parameter {self.param!r}; accepted: {', '.join(names)}")
        if not (np.isfinite(self.omega) and self.omega > 0):
            raise VibroError(f"omega: must be a finite number > 0 rad/s, got {self.omega}")

    @property
    def scale(self) -> float:
        """The parameter's unit of arclength: 1 rad/s for omega, else its starting value."""
        return 1.0 if self.param == "omega" else abs(self.params[self.param]) or 1.0

    def engine(self, value: float) -> ReferenceEngine:
        """One simulation at parameter ``value``."""
        if self.param == "omega":
            return ReferenceEngine(self._system(self.params), [value])
        return ReferenceEngine(self._system(self.params.replace(**{self.param: value})), [self.omega])

    def value_of(self, params: Parameters, omega: float) -> float:
        return omega if self.param == "omega" else params[self.param]

    def _system(self, params: Parameters) -> ImpactOscillator:
        return ImpactOscillator(self.description, params, self.obstacle_force)


@dataclass(frozen=True)
class Bifurcation:
    """A located bifurcation point: kind (one of KINDS), parameter value, period k of the branch,
    its section point (d,) and multipliers (d,) there."""

    kind: str
    value: float
    period: int
    state: np.ndarray
    multipliers: np.ndarray


@dataclass(frozen=True)
class Branch:
    """One branch of period-k orbits, m points in order of arclength.

    param: the continuation parameter; values (m,) its values (rad/s for omega, SI units).
    state: (m, d) section points at q = 1; points: (m, k, d) the orbit's k section points
      P^j(state), j = 1..k (the last is state); multipliers (m, d), largest |mu| first; stable (m,).
    min_gap, peak_gap: (m,) m (``vibro.shooting.Orbit``); impacts: (m,) per orbit.
    bifurcations: located on this branch; end: why the continuation stopped.
    """

    param: str
    period: int
    values: np.ndarray
    state: np.ndarray
    points: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    min_gap: np.ndarray
    peak_gap: np.ndarray
    impacts: np.ndarray
    bifurcations: tuple[Bifurcation, ...]
    end: str


@dataclass(frozen=True)
class Continuation:
    """All branches of one continuation (the first from the start point, then those switched
    onto at period doublings), and the wall time, s."""

    param: str
    branches: tuple[Branch, ...]
    wall_time: float

    @property
    def bifurcations(self) -> list[tuple[int, Bifurcation]]:
        """(branch index, point) of every bifurcation, by parameter value."""
        found = [(i, b) for i, br in enumerate(self.branches) for b in br.bifurcations]
        return sorted(found, key=lambda ib: ib[1].value)


@dataclass
class _Point:
    """A corrected point: x (d,), p, y (d + 1,) scaled, jac (d, d + 1) of the scaled residual, m (d, d)
    monodromy, mu (d,), gaps (min, peak, impacts, returns) or None."""

    x: np.ndarray
    p: float
    y: np.ndarray
    jac: np.ndarray
    m: np.ndarray
    mu: np.ndarray
    gaps: tuple | None = None


class _Problem:
    """F(x, p) = P^k(x) - x of one family and period, in scaled variables."""

    def __init__(self, family: Family, k: int, value: float) -> None:
        self.family, self.k = family, k
        self.xs = state_scale(family.engine(value).system)
        self.ps = family.scale
        self.scales = np.append(self.xs, self.ps)
        self.d = len(self.xs)  # the state dimension; y = (x / xs, p / ps) has d + 1 components
        self.fixed = np.eye(self.d + 1)[self.d]  # the parameter's direction in y

    def evaluate(self, y: np.ndarray) -> tuple[np.ndarray, _Point]:
        """Scaled residual (d,) and the point at y (d + 1,)."""
        d = self.d
        x, p = y[:d] * self.xs, float(y[d] * self.ps)
        if not (np.isfinite(y).all() and (p > 0)):
            raise VibroError(f"continuation: left the admissible range ({self.family.param} = {p:g})")
        engine = self.family.engine(p)
        end, m, failed, reason = monodromy(engine, x[None], self.k)
        h = FD_STEP * self.ps
        shifted = [self.family.engine(p + s * h) for s in (1, -1)]
        ends = [e.advance(x[None], np.ones(1, dtype=np.int64), 4 * self.k) for e in shifted]
        if failed[0] or any(s.failed[0] for s in ends):
            raise VibroError(f"continuation: the run failed at {self.family.param} = {p:g} ({reason[0]})")
        dfdp = (ends[0].last[0] - ends[1].last[0]) / (2 * h)
        jac = np.empty((d, d + 1))
        jac[:, :d] = (m - np.eye(d)) * self.xs[None, :] / self.xs[:, None]
        jac[:, d] = dfdp * self.ps / self.xs
        point = _Point(x=x, p=p, y=y.copy(), jac=jac, m=m[0], mu=sorted_eigenvalues(m[0]))
        return (end[0] - x) / self.xs, point

    def correct(
        self, y_pred: np.ndarray, normal: np.ndarray, *, max_iter: int = CORRECTOR_ITER
    ) -> tuple[_Point, int] | None:
        """Newton on [F; normal . (y - y_pred)] = 0 from y_pred; None if it does not converge."""
        y = y_pred.copy()
        previous = np.inf
        for it in range(max_iter):
            try:
                f, point = self.evaluate(y)
            except VibroError:
                return None
            res = np.abs(f).max()
            if res < NEWTON_TOL:
                return point, it
            if not res < 10 * previous and max_iter == CORRECTOR_ITER:
                return None
            previous = res
            lhs = np.vstack([point.jac, normal])
            rhs = -np.append(f, normal @ (y - y_pred))
            try:
                y = y + np.linalg.solve(lhs, rhs)
            except np.linalg.LinAlgError:
                return None
        return None

    def tangent(self, point: _Point, previous: np.ndarray) -> np.ndarray:
        """(d + 1,) unit tangent at point, oriented along ``previous``."""
        t = np.linalg.solve(np.vstack([point.jac, previous]), self.fixed)
        return t / np.linalg.norm(t)

    def with_gaps(self, point: _Point) -> _Point:
        if point.gaps is None:
            point.gaps = orbit_gaps(self.family.engine(point.p), point.x[None], self.k)
        return point


# -- test functions -------------------------------------------------------------------------
def _fold(mu: np.ndarray) -> float:
    return float(np.prod(mu - 1).real)


def _flip(mu: np.ndarray) -> float:
    return float(np.prod(mu + 1).real)


def _torus(mu: np.ndarray) -> float:
    i, j = np.triu_indices(len(mu), 1)
    return float(np.prod(mu[i] * mu[j] - 1).real)


TESTS: dict[str, Callable[[np.ndarray], float]] = {
    "fold": _fold,
    "period-doubling": _flip,
    "neimark-sacker": _torus,
}


def follow(
    family: Family,
    state: np.ndarray,
    value: float,
    *,
    period: int = 1,
    bounds: tuple[float, float],
    direction: np.ndarray | float = 1.0,
    step: float = 0.01,
    min_step: float = 1e-5,
    max_step: float = 0.05,
    max_points: int = 2000,
    collapse: bool = False,
) -> Branch:
    """Follow the branch of period-k orbits through (state (d,), value) inside bounds.

    direction: +1 / -1 along the parameter, or a (d + 1,) scaled tangent to start along (a branch
    switch); step, min_step, max_step: arclength in scaled units (the state scale, the parameter
    scale); collapse: stop where the orbit returns to period k / 2 (a period-2k branch).
    """
    prob = _Problem(family, period, value)
    y0 = np.append(np.asarray(state, dtype=float) / prob.xs, value / prob.ps)
    if np.ndim(direction) == 0:
        seed = prob.correct(y0, prob.fixed)
        if seed is None:
            raise VibroError(
                f"continuation: no period-{period} orbit converges from the start at "
                f"{family.param} = {value:g}"
            )
        point = seed[0]
        t = prob.tangent(point, prob.fixed * float(direction))
    else:
        t = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        seed = prob.correct(y0 + step * t, t)
        if seed is None:
            raise VibroError(f"continuation: no branch to switch onto at {family.param} = {value:g}")
        point = seed[0]
        t = prob.tangent(point, t)
    points, tangents = [prob.with_gaps(point)], [t]
    ds, end = step, "max-points"
    far = collapse and _spread(point, period // 2, prob.xs) > 10 * COLLAPSE_RTOL
    while len(points) < max_points:
        ds = min(ds, _grazing_limit(points, prob, max_step), max_step)
        ds = max(ds, min_step)
        point, t = points[-1], tangents[-1]
        result = prob.correct(point.y + ds * t, t)
        new_t = None if result is None else prob.tangent(result[0], t)
        # a sharp turn is a jump to another branch, unless the step is already the shortest (grazing)
        if result is None or (new_t @ t < np.cos(MAX_TURN) and ds > min_step):
            if ds <= min_step:
                end = f"step below {min_step:g} at {family.param} = {point.p:.6g}"
                break
            ds *= 0.5
            continue
        new, iterations = result
        points.append(prob.with_gaps(new))
        tangents.append(new_t)
        if not bounds[0] <= new.p <= bounds[1]:
            end = "left the range"
            break
        if collapse:
            spread = _spread(new, period // 2, prob.xs)
            far |= spread > 10 * COLLAPSE_RTOL
            if far and spread < COLLAPSE_RTOL:
                end = f"returned to period {period // 2} at {family.param} = {new.p:.6g}"
                break
        ds = ds * 1.5 if iterations <= 2 else ds * 0.7 if iterations >= 5 else ds
    found = []
    for a, b, ta, tb in zip(points[:-1], points[1:], tangents[:-1], tangents[1:], strict=True):
        found.extend(_events(prob, a, b, ta, tb))
    return _branch(prob, points, tuple(found), end)


def _spread(point: _Point, k: int, xs: np.ndarray) -> float:
    """|P^k(x) - x| of a point's orbit, in units of the state scale (0: it has period k)."""
    return float(np.abs((point.gaps[3][0, k - 1] - point.x) / xs).max())


def _grazing_limit(points: list[_Point], prob: _Problem, max_step: float) -> float:
    """Longest next step: GRAZING_FRACTION of the predicted arclength to grazing."""
    if len(points) < 2:
        return max_step
    d = [abs(p.gaps[1][0]) / prob.xs[0] for p in points[-2:]]
    ds = np.linalg.norm(points[-1].y - points[-2].y)
    rate = abs(d[1] - d[0]) / ds if ds > 0 else 0.0
    return max_step if rate == 0 else GRAZING_FRACTION * d[1] / rate


def _events(prob: _Problem, a: _Point, b: _Point, ta: np.ndarray, tb: np.ndarray) -> list[Bifurcation]:
    out = []
    for kind, test in TESTS.items():
        if test(a.mu) * test(b.mu) < 0:
            at = _locate(prob, a, b, lambda p, test=test: test(p.mu))
            if kind == "fold" and ta[-1] * tb[-1] > 0:
                kind = "branch-point"
            if kind == "neimark-sacker":
                i, j = np.triu_indices(len(at.mu), 1)
                pair = np.argmin(np.abs(at.mu[i] * at.mu[j] - 1))
                if abs(at.mu[i[pair]].imag) < 1e-6:
                    continue  # a neutral saddle
            out.append(Bifurcation(kind, at.p, prob.k, at.x, at.mu))
    if a.gaps[2][0] != b.gaps[2][0]:
        side = a.gaps[2][0]

        def signed_gap(p: _Point) -> float:
            prob.with_gaps(p)
            gap = abs(p.gaps[1][0])
            return gap if p.gaps[2][0] == side else -gap

        at = _locate(prob, a, b, signed_gap)
        out.append(Bifurcation("grazing", at.p, prob.k, at.x, at.mu))
    return out


def _locate(prob: _Problem, a: _Point, b: _Point, test: Callable[[_Point], float]) -> _Point:
    """The point between a and b where test changes sign: Illinois on the chord's hyperplanes."""
    chord = b.y - a.y
    normal = chord / np.linalg.norm(chord)
    lo, hi, f_lo, f_hi = 0.0, 1.0, test(a), test(b)
    best = a
    for _ in range(LOCATE_ITER):
        if abs(hi - lo) * abs(chord[-1]) < LOCATE_TOL and (hi - lo) * np.linalg.norm(chord) < 1e-8:
            break
        theta = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not lo < theta < hi:
            theta = 0.5 * (lo + hi)
        result = prob.correct(a.y + theta * chord, normal)
        if result is None:  # fall back on the chord itself, then bisection
            theta = 0.5 * (lo + hi)
            result = prob.correct(a.y + theta * chord, normal)
            if result is None:
                break
        best = result[0]
        f = test(best)
        if f * f_lo > 0:
            lo, f_lo = theta, f
            f_hi *= 0.5
        else:
            hi, f_hi = theta, f
            f_lo *= 0.5
    return prob.with_gaps(best)


def _branch(prob: _Problem, points: list[_Point], found: tuple[Bifurcation, ...], end: str) -> Branch:
    mu = np.array([p.mu for p in points])
    return Branch(
        param=prob.family.param,
        period=prob.k,
        values=np.array([p.p for p in points]),
        state=np.array([p.x for p in points]),
        points=np.array([p.gaps[3][0] for p in points]),
        multipliers=mu,
        stable=np.abs(mu).max(axis=1) < 1,
        min_gap=np.array([p.gaps[0][0] for p in points]),
        peak_gap=np.array([p.gaps[1][0] for p in points]),
        impacts=np.array([p.gaps[2][0] for p in points]),
        bifurcations=found,
        end=end,
    )


def continue_orbits(
    family: Family,
    state: np.ndarray,
    value: float,
    *,
    period: int = 1,
    bounds: tuple[float, float],
    max_period: int = 4,
    max_step: float = 0.05,
    max_points: int = 2000,
    log: Callable[[str], object] | None = None,
) -> Continuation:
    """The branch through (state (d,), value) both ways to the bounds, and the period-2k branches
    (2k <= max_period) switched onto at its period doublings, recursively.

    log: called with a line per finished branch.
    """
    start = time.perf_counter()
    lo, hi = bounds
    if not (lo < hi and lo <= value <= hi):
        raise VibroError(f"range: {family.param} = {value:g} is not inside [{lo:g}, {hi:g}]")
    options = dict(bounds=bounds, max_step=max_step, max_points=max_points)
    back = follow(family, state, value, period=period, direction=-1.0, **options)
    ahead = follow(family, state, value, period=period, direction=1.0, **options)
    branches = [_join(back, ahead)]
    done: list[float] = []
    queue = [branches[0]]
    while queue:
        branch = queue.pop(0)
        if log is not None:
            log(f"period-{branch.period} branch: {len(branch.values)} points, {branch.end}")
        if 2 * branch.period > max_period:
            continue
        for bif in branch.bifurcations:
            if bif.kind != "period-doubling" or any(abs(bif.value - v) < 1e-6 * family.scale for v in done):
                continue
            done.append(bif.value)
            new = _switch(family, bif, **options)
            if new is None:
                continue
            if "returned" in new.end:  # the period doublings it joins are covered
                for end_value in (new.values[0], new.values[-1]):
                    done.extend(b.value for b in branch.bifurcations if abs(b.value - end_value) < 1e-3)
            branches.append(new)
            queue.append(new)
    return Continuation(family.param, tuple(branches), time.perf_counter() - start)


def _switch(family: Family, bif: Bifurcation, **options) -> Branch | None:
    """The period-2k branch born at a period doubling: shooting at P^2k, at parameters just either
    side of it, from the point displaced along the -1 eigenvector; then followed both ways."""
    k = bif.period
    prob = _Problem(family, 2 * k, bif.value)
    _, m, _, _ = monodromy(family.engine(bif.value), bif.state[None], k)
    mu, vectors = np.linalg.eig(m[0])
    v = vectors[:, np.argmin(np.abs(mu + 1))].real / prob.xs
    y_star = np.append(bif.state / prob.xs, bif.value / prob.ps)
    fixed = prob.fixed
    for shift, amplitude, side in itertools.product(SWITCH_SHIFTS, SWITCH_AMPLITUDES, (-1, 1)):
        guess = y_star + np.append(amplitude * v / np.linalg.norm(v), side * shift)
        result = prob.correct(guess, fixed, max_iter=SWITCH_ITER)
        if result is None:
            continue
        point = prob.with_gaps(result[0])
        if _spread(point, k, prob.xs) > 10 * COLLAPSE_RTOL:
            try:
                halves = [
                    follow(family, point.x, point.p, period=2 * k, direction=d, collapse=True, **options)
                    for d in (-1.0, 1.0)
                ]
            except VibroError:
                return None
            return _join(*halves)
    return None


def _join(back: Branch, ahead: Branch) -> Branch:
    """One branch from two halves that start at the same point (back reversed, then ahead)."""
    fields = ("values", "state", "points", "multipliers", "stable", "min_gap", "peak_gap", "impacts")
    joined = {f: np.concatenate([getattr(back, f)[::-1], getattr(ahead, f)[1:]]) for f in fields}
    return Branch(
        param=back.param,
        period=back.period,
        bifurcations=tuple(sorted(back.bifurcations + ahead.bifurcations, key=lambda b: b.value)),
        end=f"{back.end}; {ahead.end}",
        **joined,
    )


# -- files ----------------------------------------------------------------------------------
def save_continuation(result: Continuation, directory: Path | str) -> list[Path]:
    """Write ``branches.npz``, ``branches.csv`` (one row per point) and ``bifurcations.csv``."""
    directory = Path(directory)
    rows = [(i, j) for i, br in enumerate(result.branches) for j in range(len(br.values))]
    cat = {
        f: np.concatenate([getattr(br, f) for br in result.branches])
        for f in ("values", "state", "multipliers", "stable", "min_gap", "peak_gap", "impacts")
    }
    branch = np.array([i for i, _ in rows], dtype=np.int64)
    periods = np.array([result.branches[i].period for i, _ in rows], dtype=np.int64)
    bifs = result.bifurcations
    paths = [directory / "branches.npz", directory / "branches.csv", directory / "bifurcations.csv"]
    try:
        np.savez(
            paths[0],
            param=np.array(result.param),
            branch=branch,
            period=periods,
            **cat,
            bif_kind=np.array([b.kind for _, b in bifs], dtype="<U16"),
            bif_value=np.array([b.value for _, b in bifs]),
            bif_branch=np.array([i for i, _ in bifs], dtype=np.int64),
            bif_period=np.array([b.period for _, b in bifs], dtype=np.int64),
            bif_state=np.array([b.state for _, b in bifs]).reshape(len(bifs), cat["state"].shape[-1]),
            bif_multipliers=np.array([b.multipliers for _, b in bifs]).reshape(
                len(bifs), cat["state"].shape[-1]
            ),
            wall_time=np.array(result.wall_time),
        )
        with paths[1].open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(
                ["branch", "period", result.param, "x1", "x1'", "x2", "x2'"]
                + [f"abs_mu{i}" for i in range(1, 5)]
                + ["stable", "min_gap", "peak_gap", "impacts"]
            )
            for n in range(len(branch)):
                w.writerow(
                    [branch[n], periods[n], f"{cat['values'][n]:.10g}"]
                    + [f"{v:.12g}" for v in cat["state"][n]]
                    + [f"{abs(v):.6g}" for v in cat["multipliers"][n]]
                    + [int(cat["stable"][n]), f"{cat['min_gap'][n]:.6g}", f"{cat['peak_gap'][n]:.6g}"]
                    + [cat["impacts"][n]]
                )
        with paths[2].open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["kind", result.param, "period", "branch", "x2", "abs_mu1"])
            for i, b in bifs:
                w.writerow(
                    [b.kind, f"{b.value:.9g}", b.period, i, f"{b.state[2]:.9g}"]
                    + [f"{abs(b.multipliers[0]):.6g}"]
                )
    except OSError as exc:
        raise VibroError(f"out: cannot write in {str(directory)!r}: {exc.strerror}") from None
    return paths
