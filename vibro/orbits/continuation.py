"""Branches of periodic orbits followed in omega or in any parameter, and their bifurcations.

Pseudo-arclength continuation of the fixed points of P^k (``vibro.orbits.shooting``) in
y = (x / state scale, p / parameter scale): a predictor along the branch's tangent, then Newton
on [P^k(x) - x; t . (y - y_pred)] = 0, so the branch passes folds. dP^k/dp is a central
difference (one-sided at the end of the parameter's admissible range, which the system file's
own checks set; omega > 0). The step grows when the corrector converges fast and halves when it
fails; near grazing it is at most ``GRAZING_FRACTION`` of the predicted arclength to it (the
map's Jacobian grows like 1 / sqrt(distance) there). Where the corrector fails at the shortest
step, the branch crosses the grazing by Newton at fixed parameters just either side: the branch
on the other side has another number of impacts, and may turn back (a non-smooth fold).

Bifurcations are detected between consecutive points by sign changes of test functions of the
multipliers. A fold, doubling or Neimark-Sacker point is reported only where it is shown: the
sign change lies on one smooth piece of the branch (one number of impacts; across a grazing the
multipliers jump, and the segment is split at the grazing), it is located there by safeguarded
regula falsi (Illinois) on the chord's hyperplanes without leaving the piece, and the multipliers
at the located point are those of the bifurcation (``MU_ATOL``):

- fold: prod(mu - 1) (a real multiplier at +1 where the parameter turns back; else a branch point);
- period doubling: prod(mu + 1) (a real one at -1). There the period-2k branch crosses the
  period-k one as fixed points of P^2k (a pitchfork): it is followed from the point along the -1
  eigenvector until its two halves swap or meet, where it returns to period k at another
  doubling, located on the period-k branch;
- Neimark-Sacker: prod_{i<j} (mu_i mu_j - 1) (a complex pair on the unit circle; a real pair with
  mu_i mu_j = 1 is a neutral saddle, not a bifurcation);
- grazing: the number of impacts changes; located on the signed gap of the peak nearest to the
  obstacle;
- a non-smooth fold (the branch turns back at a grazing): a fold and a grazing at its tip, which
  is bracketed by the existence of the orbits of the two sides (``_tip``).

Each point's bracket is the width of a parameter interval shown to hold it (``Bifurcation``).
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vibro._version import made_by
from vibro.engines.reference import ReferenceEngine
from vibro.errors import VibroError
from vibro.orbits.shooting import NEWTON_TOL, monodromy, orbit_gaps, sorted_eigenvalues
from vibro.systems.description import Parameters, SystemDescription
from vibro.systems.oscillator import ImpactOscillator
from vibro.systems.registry import load_system
from vibro.systems.scales import state_scale

FD_STEP = 1e-6  # central-difference step of dP/dp, in units of the parameter scale
CORRECTOR_ITER = 8  # Newton iterations of a corrector before the step is halved
GRAZING_FRACTION = 0.5  # longest step near grazing, as a fraction of the predicted distance to it
# parameter shifts (parameter scale) tried across a grazing where the arclength step fails
PARAMETER_JUMPS = (1e-6, 1e-5, 1e-4, 1e-3)
MAX_TURN = 0.2  # rad, largest angle between consecutive tangents
LOCATE_TOL = 1e-9  # bifurcation points to this fraction of the parameter scale
LOCATE_ITER = 60
REFINE_TOL = 1e-12  # a crossing whose multiplier is not yet shown at LOCATE_TOL, to this fraction
MATCH_RTOL = 1e-6  # two bifurcation points this close (parameter scale) are the same point
# a located fold, doubling, Neimark-Sacker point: its multiplier this close to +1, -1, |mu| = 1
# (measured: 3e-6 at folds, 3e-8 at doublings, 5e-5 to 1e-3 at the doublings next to a grazing)
MU_ATOL = 1e-2
TIP_WIDENINGS = 12  # a non-smooth fold's tip is looked for up to 2^12 segment spans beyond it
# branch switching at a period doubling: first steps along the -1 eigenvector (state scale)
SWITCH_STEPS = (1e-4, 1e-3, 1e-2)
MERGED_RTOL = 1e-8  # a period-2k orbit whose halves are this close (state scale) has period k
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
        """The parameter's unit of arclength: 1 rad/s for omega, else its value; for a value of 0,
        the largest of the system's parameters in the same unit (a force amplitude: the other
        forces), else 1 (SI)."""
        if self.param == "omega":
            return 1.0
        unit = self.description.unit(self.param)
        alike = [abs(v) for name, v in self.params.values if unit and self.description.unit(name) == unit]
        return abs(self.params[self.param]) or max(alike, default=0.0) or 1.0

    def inadmissible(self, value: float) -> str | None:
        """Why the system is not valid at parameter ``value`` (omega must be > 0; any other
        parameter, as the system file's own checks say), or None if it is."""
        if self.param == "omega":
            return None if value > 0 else f"omega: must be > 0 rad/s, got {value:g}"
        try:
            self.description.evaluate(self.params.replace(**{self.param: value}))
        except VibroError as exc:
            return str(exc)
        return None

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
    """A bifurcation point: kind (one of KINDS), parameter value, period k of the branch, its
    section point (d,) and multipliers (d,) there. bracket: the width of a parameter interval
    shown to hold both value and the point (``LOCATE_TOL`` of the parameter scale once located;
    wider where the corrector gave up on the way), NaN where the point is not located."""

    kind: str
    value: float
    period: int
    state: np.ndarray
    multipliers: np.ndarray
    bracket: float = 0.0

    @property
    def bracket_text(self) -> str:
        """The bracket's width for tables: two digits, or "not located"."""
        return "not located" if np.isnan(self.bracket) else f"{self.bracket:.2g}"


@dataclass(frozen=True)
class Branch:
    """One branch of period-k orbits, m points in order of arclength.

    param: the continuation parameter; values (m,) its values (rad/s for omega, SI units).
    state: (m, d) section points at q = 1; points: (m, k, d) the orbit's k section points
      P^j(state), j = 1..k (the last is state); multipliers (m, d), largest |mu| first; stable (m,).
    min_gap, peak_gap: (m,) m (``vibro.orbits.shooting.Orbit``); impacts: (m,) per orbit.
    bifurcations: located on this branch; end: why the continuation stopped.
    origin: for a period-2k branch, the period doubling of a period-k branch it was born at;
    returns: the period doubling where it returned to period k, if it did (its last point).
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
    origin: Bifurcation | None = None
    returns: Bifurcation | None = None


@dataclass(frozen=True)
class Continuation:
    """All branches of one continuation (the first from the start point, then those switched
    onto at period doublings), and the wall time, s. labels: (d,) the state's names; plotted:
    the index of the coordinate the figures draw."""

    param: str
    branches: tuple[Branch, ...]
    wall_time: float
    labels: tuple[str, ...]
    plotted: int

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
        why = self.family.inadmissible(p) if np.isfinite(y).all() else "not a finite point"
        if why is not None:
            raise VibroError(f"continuation: left the admissible range ({why})")
        engine = self.family.engine(p)
        end, m, failed, reason = monodromy(engine, x[None], self.k)
        # dP/dp by central differences, one-sided at the end of the admissible range
        h = FD_STEP * self.ps
        shifts = [s for s in (h, -h) if self.family.inadmissible(p + s) is None]
        runs = [
            self.family.engine(p + s).advance(x[None], np.ones(1, dtype=np.int64), 4 * self.k) for s in shifts
        ]
        if failed[0] or not runs or any(r.failed[0] for r in runs):
            raise VibroError(f"continuation: the run failed at {self.family.param} = {p:g} ({reason[0]})")
        ends = [r.last[0] for r in runs]
        if len(runs) == 1:
            shifts, ends = [*shifts, 0.0], [*ends, end[0]]
        dfdp = (ends[0] - ends[1]) / (shifts[0] - shifts[1])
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
    halving: bool = False,
) -> Branch:
    """Follow the branch of period-k orbits through (state (d,), value) inside bounds.

    direction: +1 / -1 along the parameter, or a (d + 1,) scaled tangent to start along (a branch
    switch); step, min_step, max_step: arclength in scaled units (the state scale, the parameter
    scale); halving: the branch is period-2k' with k' = period / 2 (switched onto at a period
    doubling): it ends where its two halves meet again, at a period doubling of the period-k'
    branch, located to ``LOCATE_TOL``.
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
    if halving:  # the branch starts at the doubling it is born at
        points.insert(0, prob.with_gaps(prob.evaluate(y0)[1]))
        tangents.insert(0, t)
    ds, end, returns = step, "max-points", None
    while len(points) < max_points:
        ds = min(ds, _grazing_limit(points, prob, max_step), max_step)
        ds = max(ds, min_step)
        point, t = points[-1], tangents[-1]
        behind = points[-2] if len(points) > 1 else None
        beyond = family.inadmissible(point.p + ds * t[-1] * prob.ps)
        if beyond is not None:  # approach the end of the admissible range to the shortest step
            if ds > min_step:
                ds *= 0.5
                continue
            end = f"left the admissible range at {family.param} = {point.p:.6g} ({beyond})"
            break
        result = prob.correct(point.y + ds * t, t)
        if result is not None and _retraces(result[0], point, behind):
            result = None
        new_t = None if result is None else prob.tangent(result[0], t)
        # a sharp turn is a jump to another branch, unless the step is already the shortest (grazing)
        if result is None or (new_t @ t < np.cos(MAX_TURN) and ds > min_step):
            if ds > min_step:
                ds *= 0.5
                continue
            result = _cross_grazing(prob, point, behind, max_step)
            if result is None:
                end = f"step below {min_step:g} at {family.param} = {point.p:.6g}"
                break
            new_t = prob.tangent(result[0], result[0].y - point.y)
        new, iterations = result
        prob.with_gaps(new)
        step_length = np.linalg.norm(new.y - point.y)
        if halving and _halves_meet(_half_step(new, prob), _half_step(point, prob), step_length):
            # the halves swapped, or met: the orbit passed through period k / 2, or turned onto
            # that branch (a fixed point of P^k too), between the two points
            returns = _doubling_between(family, period // 2, point, new, t)
            if returns is None:
                end = f"passed through period {period // 2} near {family.param} = {new.p:.6g}"
            else:
                y = np.append(returns.state / prob.xs, returns.value / prob.ps)
                points.append(prob.with_gaps(prob.evaluate(y)[1]))
                tangents.append(t)
                end = f"returned to period {period // 2} at {family.param} = {returns.value:.9g}"
            break
        points.append(new)
        tangents.append(new_t)
        if not bounds[0] <= new.p <= bounds[1]:
            end = "left the range"
            break
        ds = ds * 1.5 if iterations <= 2 else ds * 0.7 if iterations >= 5 else ds
    found = []
    # a doubling is a pitchfork of P^2k: the parameter turns there, but it is not a fold, and the
    # chord to it crosses the period-k branch, so no event is located on the segments ending there
    pitchforks = {0, len(points) - 2 if returns is not None else -1} if halving else set()
    for i, (a, b, ta, tb) in enumerate(
        zip(points[:-1], points[1:], tangents[:-1], tangents[1:], strict=True)
    ):
        if i not in pitchforks:
            found.extend(_events(prob, a, b, ta, tb))
    return _branch(prob, points, tuple(found), end, returns)


def _doubling_between(family: Family, k: int, a: _Point, b: _Point, t: np.ndarray) -> Bifurcation | None:
    """The period doubling of the period-k branch where the period-2k orbit's halves swap between
    a and b, or None: the period-k branch is followed from the mean of a's halves in the
    direction of the tangent t, and its doubling located. The doubling lies on the branch
    between a and b, so about within the chord's length of a.p (1.5 chords are searched; the
    point returned to may lie that far outside the continuation's bounds)."""
    middle = 0.5 * (a.x + a.gaps[3][0, k - 1])
    chord = float(np.linalg.norm(b.y - a.y))
    width = 1.5 * chord * family.scale  # the chord, and the arclength's excess over it
    bounds = (a.p - width, a.p + width)
    try:
        branch = follow(
            family,
            middle,
            a.p,
            period=k,
            bounds=bounds,
            direction=np.sign(t[-1]) or 1.0,
            step=chord / 4,
            max_step=chord,
        )
    except VibroError:
        return None
    doublings = [
        bif for bif in branch.bifurcations if bif.kind == "period-doubling" and abs(bif.value - a.p) <= width
    ]
    return min(doublings, key=lambda bif: abs(bif.value - a.p)) if doublings else None


def _halves_meet(half: np.ndarray, previous: np.ndarray, step: float) -> bool:
    """Whether a period-2k branch passed through period k between two points whose halves differ
    by half and previous (state scale), a step apart: the difference flipped while small (of the
    step's size: near a doubling it shrinks like the distance to it), or vanished."""
    small = min(np.linalg.norm(half), np.linalg.norm(previous)) <= step
    return bool((half @ previous < 0 and small) or np.abs(half).max() < MERGED_RTOL)


def _retraces(new: _Point, point: _Point, behind: _Point | None) -> bool:
    """Whether the step point -> new lands back where the branch came from (nearer to the point
    behind than half the last step): past a grazing, the tangent of the impacting side can point
    back along the branch."""
    if behind is None:
        return False
    return bool(np.linalg.norm(new.y - behind.y) < 0.5 * np.linalg.norm(point.y - behind.y))


def _cross_grazing(
    prob: _Problem, point: _Point, behind: _Point | None, max_step: float
) -> tuple[_Point, int] | None:
    """The branch's next point across a grazing, where the arclength corrector fails (the map's
    Jacobian grows like 1 / sqrt(penetration), and the branch may turn back there: a non-smooth
    fold). Newton at fixed parameters PARAMETER_JUMPS either side of the point; the first orbit
    whose number of impacts differs is the branch on the other side, if it is within max_step
    and nearer to the point than half the distance to the orbit's other section points (it is
    not the same orbit in another phase), and does not go back along the branch (nor back
    across the grazing just crossed)."""
    others = (point.gaps[3][0, :-1] - point.x) / prob.xs
    reach = min(max_step, 0.5 * np.linalg.norm(others, axis=1).min(initial=np.inf))
    for jump, side in itertools.product(PARAMETER_JUMPS, (1, -1)):
        result = prob.correct(point.y + side * jump * prob.fixed, prob.fixed)
        if result is None:
            continue
        new = prob.with_gaps(result[0])
        before, impacts = point.gaps[2][0], new.gaps[2][0]
        # back across the grazing just crossed (behind -> point), to the impacts behind had
        back = behind is not None and behind.gaps[2][0] == impacts != before
        near = np.linalg.norm(new.y - point.y) < reach and not _retraces(new, point, behind)
        if impacts != before and not back and near:
            return result
    return None


def _half_step(point: _Point, prob: _Problem) -> np.ndarray:
    """(d,) P^(k/2)(x) - x of a period-k point, in units of the state scale: 0 where the orbit
    has period k / 2, and its sign flips as the branch passes through such an orbit."""
    return (prob.with_gaps(point).gaps[3][0, prob.k // 2 - 1] - point.x) / prob.xs


def _grazing_limit(points: list[_Point], prob: _Problem, max_step: float) -> float:
    """Longest next step: GRAZING_FRACTION of the predicted arclength to grazing."""
    if len(points) < 2:
        return max_step
    d = [abs(p.gaps[1][0]) / prob.xs[0] for p in points[-2:]]
    ds = np.linalg.norm(points[-1].y - points[-2].y)
    rate = abs(d[1] - d[0]) / ds if ds > 0 else 0.0
    return max_step if rate == 0 else GRAZING_FRACTION * d[1] / rate


def _events(prob: _Problem, a: _Point, b: _Point, ta: np.ndarray, tb: np.ndarray) -> list[Bifurcation]:
    """The bifurcations between two consecutive points, in order along the branch. Across a grazing
    the multipliers jump, and a test function's sign change there is no bifurcation: folds,
    doublings and Neimark-Sacker points are located on the smooth pieces either side of it
    (``_smooth_events``). Where the branch turns back at the grazing (a non-smooth fold), the fold
    and the grazing are its tip, bracketed by the existence of the orbits (``_tip``)."""
    if _impacts(a) == _impacts(b):
        return _smooth_events(prob, a, b, ta, tb)
    turned = ta[-1] * tb[-1] < 0
    tip = _tip(prob, a, b, ta) if turned else None
    if tip is not None:
        near_a, near_b, width = tip
        at = [Bifurcation(kind, near_a.p, prob.k, near_a.x, near_a.mu, width) for kind in ("fold", "grazing")]
        before = _smooth_events(prob, a, near_a, ta, prob.tangent(near_a, ta))
        return [*before, *at, *_smooth_events(prob, near_b, b, prob.tangent(near_b, tb), tb)]
    side = _impacts(a)

    def signed_gap(p: _Point) -> float:
        gap = abs(prob.with_gaps(p).gaps[1][0])
        return gap if _impacts(p) == side else -gap

    lo, hi = _locate(prob, a, b, signed_gap)
    t_lo, t_hi = prob.tangent(lo, ta), prob.tangent(hi, tb)
    # where the branch turned back, lo and hi may lie on its two sides: no chord joins them
    middle = [] if turned else _smooth_events(prob, lo, hi, t_lo, t_hi)
    found = [*_smooth_events(prob, a, lo, ta, t_lo), *middle, *_smooth_events(prob, hi, b, t_hi, tb)]
    at = min((lo, hi), key=lambda p: abs(p.gaps[1][0]))
    bracket = abs(lo.p - hi.p)
    if turned and not any(f.kind == "fold" for f in found):
        # the branch turned back at the grazing, and its tip is not bracketed: the points either
        # side of the grazing may lie on its two sides, which do not meet between them
        bracket = np.nan
        found.append(Bifurcation("fold", at.p, prob.k, at.x, at.mu, np.nan))
    found.append(Bifurcation("grazing", at.p, prob.k, at.x, at.mu, bracket))
    return found


def _smooth_events(prob: _Problem, a: _Point, b: _Point, ta: np.ndarray, tb: np.ndarray) -> list[Bifurcation]:
    """The folds (branch points), doublings and Neimark-Sacker points between two points of a
    branch: where a test function changes sign on one smooth piece of it (the two points left
    either side of the sign change have the same number of impacts; else it jumps at a grazing),
    shown by the multipliers there (``_shown``). The bracket is the parameter interval between
    those two points; at a fold, widened by how far the parameter can pass them (|dp/ds| times
    the arclength)."""
    out = []
    for kind, test in TESTS.items():
        if not test(a.mu) * test(b.mu) < 0:
            continue

        def value(p: _Point, test: Callable[[np.ndarray], float] = test) -> float:
            return test(p.mu)

        ends = _locate(prob, a, b, value)
        smooth = _impacts(ends[0]) == _impacts(ends[1])  # else a jump of the multipliers at a grazing
        if smooth and not _shown(kind, min(ends, key=lambda p: abs(value(p))).mu):
            ends = _locate(prob, *ends, value, tol=REFINE_TOL)  # a steep crossing next to a grazing
        at = min(ends, key=lambda p: abs(value(p)))
        if _impacts(ends[0]) != _impacts(ends[1]) or not _shown(kind, at.mu):
            continue
        if kind == "fold" and ta[-1] * tb[-1] > 0:
            kind = "branch-point"
        width = abs(ends[0].p - ends[1].p)
        if kind == "fold":  # and no finer than the points' own accuracy in the parameter there
            slope = max(abs(prob.tangent(p, ta)[-1]) for p in ends)
            width = max(width + slope * np.linalg.norm(ends[1].y - ends[0].y) * prob.ps, LOCATE_TOL * prob.ps)
        out.append(Bifurcation(kind, at.p, prob.k, at.x, at.mu, width))
    return out


def _shown(kind: str, mu: np.ndarray) -> bool:
    """Whether multipliers mu (d,) are those of a bifurcation of this kind: a real one within
    ``MU_ATOL`` of +1 (fold, branch point) or -1 (period doubling), a complex pair within
    ``MU_ATOL`` of the unit circle (Neimark-Sacker: a real pair with mu_i mu_j = 1 is a neutral
    saddle)."""
    real = mu.imag == 0
    if kind == "neimark-sacker":
        return bool(np.any(~real & (np.abs(np.abs(mu) - 1) < MU_ATOL)))
    target = -1.0 if kind == "period-doubling" else 1.0
    return bool(np.any(real & (np.abs(mu - target) < MU_ATOL)))


def _tip(prob: _Problem, a: _Point, b: _Point, ta: np.ndarray) -> tuple[_Point, _Point, float] | None:
    """The tip of a non-smooth fold between a and b (other numbers of impacts; the branch turned
    back), bracketed by the orbits' existence: each is followed by Newton at fixed parameter from
    its nearest orbit. From the segment's end nearer the tip (where both must exist) the
    parameter moves beyond by doubling steps until neither exists, then the bracket is bisected
    to ``LOCATE_TOL`` (or until only one of the two converges: the bracket found stands). Returns
    the two orbits at the last value where both exist (a's first) and the bracket's width, or None
    if it is not shown."""
    beyond = np.sign(ta[-1])  # the branch went this way before it turned back
    reach = np.linalg.norm(b.y - a.y)

    def orbits(value: float, near: tuple[_Point, _Point]) -> list[_Point | None]:
        found = []
        for orbit in near:
            result = prob.correct(np.append(orbit.y[:-1], value / prob.ps), prob.fixed)
            new = None if result is None else prob.with_gaps(result[0])
            same = new is not None and _impacts(new) == _impacts(orbit)
            found.append(new if same and np.linalg.norm(new.y - orbit.y) <= reach else None)
        return found

    both = beyond * max(beyond * a.p, beyond * b.p)
    near = orbits(both, (a, b))
    if not all(near):
        return None
    step, neither = abs(a.p - b.p) or LOCATE_TOL * prob.ps, None
    for _ in range(TIP_WIDENINGS):
        found = orbits(both + beyond * step, near)
        if not any(found):
            neither = both + beyond * step
            break
        if not all(found):
            return None
        both, near, step = both + beyond * step, found, 2 * step
    if neither is None:
        return None
    while abs(neither - both) > LOCATE_TOL * prob.ps:
        middle = 0.5 * (both + neither)
        found = orbits(middle, near)
        if all(found):
            both, near = middle, found
        elif not any(found):
            neither = middle
        else:
            break
    return near[0], near[1], abs(neither - both)


def _impacts(point: _Point) -> int:
    return int(point.gaps[2][0])


def _locate(
    prob: _Problem, a: _Point, b: _Point, test: Callable[[_Point], float], tol: float = LOCATE_TOL
) -> tuple[_Point, _Point]:
    """The last points either side of test's sign change between a and b (a's side first), by
    Illinois on the chord's hyperplanes to tol of the parameter scale (and 10 tol of arclength),
    with their gaps."""
    chord = b.y - a.y
    normal = chord / np.linalg.norm(chord)
    lo, hi, f_lo, f_hi = 0.0, 1.0, test(a), test(b)
    ends = [a, b]
    for _ in range(LOCATE_ITER):
        if abs(hi - lo) * abs(chord[-1]) < tol and (hi - lo) * np.linalg.norm(chord) < 10 * tol:
            break
        theta = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not lo < theta < hi:
            theta = 0.5 * (lo + hi)
        result = _on_chord(prob, a.y + theta * chord, normal, chord)
        if result is None:  # fall back on bisection
            theta = 0.5 * (lo + hi)
            result = _on_chord(prob, a.y + theta * chord, normal, chord)
            if result is None:
                break
        point = prob.with_gaps(result[0])
        f = test(point)
        if f * f_lo > 0:
            lo, f_lo, ends[0] = theta, f, point
            f_hi *= 0.5
        else:
            hi, f_hi, ends[1] = theta, f, point
            f_lo *= 0.5
    return ends[0], ends[1]


def _on_chord(prob: _Problem, guess: np.ndarray, normal: np.ndarray, chord: np.ndarray) -> tuple | None:
    """The corrected point on the hyperplane through guess, if it moved from guess by less than
    the chord's length, and in the parameter by less than the chord's span in it (or a tenth of
    its length, at a fold); else Newton found another branch on that hyperplane."""
    result = prob.correct(guess, normal)
    if result is None:
        return None
    shift = result[0].y - guess
    length = np.linalg.norm(chord)
    if np.linalg.norm(shift) > length or abs(shift[-1]) > max(abs(chord[-1]), 0.1 * length):
        return None
    return result


def _branch(
    prob: _Problem,
    points: list[_Point],
    found: tuple[Bifurcation, ...],
    end: str,
    returns: Bifurcation | None,
) -> Branch:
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
        returns=returns,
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
    (2k <= max_period) switched onto at its period doublings, recursively. A period-2k branch that
    returns to period k at another doubling is not switched onto again from there; one that
    returns to a doubling whose branch stopped early (at a non-smooth point) replaces it.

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
    tried: list[tuple[int, float]] = []  # (period, value) of the doublings switched at, or returned to
    queue = [branches[0]]

    def same(a: float, b: float) -> bool:
        return abs(a - b) < MATCH_RTOL * family.scale

    while queue:
        branch = queue.pop(0)
        if log is not None:
            log(f"period-{branch.period} branch: {len(branch.values)} points, {branch.end}")
        if 2 * branch.period > max_period:
            continue
        for bif in branch.bifurcations:
            if bif.kind != "period-doubling" or any(k == bif.period and same(bif.value, v) for k, v in tried):
                continue
            tried.append((bif.period, bif.value))
            new = _switch(family, bif, **options)
            if new is None:
                if log is not None:
                    log(f"no period-{2 * branch.period} branch found at {family.param} = {bif.value:.9g}")
                continue
            if new.returns is not None:
                tried.append((new.returns.period, new.returns.value))
                # the same branch from its other end, stopped early (not yet switched from)
                early = [
                    b
                    for b in queue
                    if b.origin is not None
                    and same(b.origin.value, new.returns.value)
                    and b.returns is None
                    and b.end.startswith("step below")
                ]
                queue = [b for b in queue if all(b is not e for e in early)]
                branches = [b for b in branches if all(b is not e for e in early)]
            branches.append(new)
            queue.append(new)
    system = family.engine(value).system
    return Continuation(
        family.param, tuple(branches), time.perf_counter() - start, system.state_labels, system.plotted
    )


def _switch(family: Family, bif: Bifurcation, **options) -> Branch | None:
    """The period-2k branch born at a period doubling, or None if none is found.

    At the doubling, two branches of fixed points of P^2k cross: the period-k one and the
    period-2k one, which leaves along the -1 eigenvector v. The new branch is followed from the
    point along v, made orthogonal to the period-k branch's tangent, in one direction (the other
    gives the same orbits, one period later), until it returns to period k or leaves the range.
    """
    k = bif.period
    match = MATCH_RTOL * family.scale
    single = _Problem(family, k, bif.value)
    y_star = np.append(bif.state / single.xs, bif.value / single.ps)
    _, at = single.evaluate(y_star)
    along = single.tangent(at, single.fixed)
    mu, vectors = np.linalg.eig(at.m)
    flip = np.argmin(np.abs(mu + 1))  # real and within MU_ATOL of -1 (``_shown``)
    v = vectors[:, flip].real / single.xs  # in scaled coordinates
    v *= np.sign(v[np.argmax(np.abs(v))])  # eig's sign is arbitrary: the phase stored is not
    e = np.append(v, 0.0)
    e -= (e @ along) * along
    best = None
    for first in SWITCH_STEPS:
        try:
            branch = follow(
                family, bif.state, bif.value, period=2 * k, direction=e, step=first, halving=True, **options
            )
        except VibroError:
            continue
        returned_home = branch.returns is not None and abs(branch.returns.value - bif.value) < match
        if (
            returned_home
            or np.abs((branch.points[1, k - 1] - branch.state[1]) / single.xs).max() < 0.1 * first
        ):
            continue  # back on the period-k branch
        if not branch.end.startswith("step below"):
            return dataclasses.replace(branch, origin=bif)
        if best is None or abs(branch.values - bif.value).max() > abs(best.values - bif.value).max():
            best = branch  # stopped at a non-smooth point: another first step may pass it
    return None if best is None else dataclasses.replace(best, origin=bif)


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
    """Write ``branches.npz`` and ``branches.csv`` (one row per point; the npz also has one entry
    per branch: period, origin, return, end) and ``bifurcations.csv``."""
    directory = Path(directory)
    branches = result.branches
    rows = [(i, j) for i, br in enumerate(branches) for j in range(len(br.values))]
    cat = {
        f: np.concatenate([getattr(br, f) for br in branches])
        for f in ("values", "state", "multipliers", "stable", "min_gap", "peak_gap", "impacts")
    }
    d = len(result.labels)
    branch = np.array([i for i, _ in rows], dtype=np.int64)
    periods = np.array([branches[i].period for i, _ in rows], dtype=np.int64)
    bifs = result.bifurcations
    shown = result.labels[result.plotted]

    def at(bif: Bifurcation | None) -> float:
        return np.nan if bif is None else bif.value

    paths = [directory / "branches.npz", directory / "branches.csv", directory / "bifurcations.csv"]
    try:
        np.savez(
            paths[0],
            param=np.array(result.param),
            labels=np.array(result.labels),
            plotted=np.array(result.plotted),
            branch=branch,
            period=periods,
            **cat,
            branch_period=np.array([br.period for br in branches], dtype=np.int64),
            branch_origin=np.array([at(br.origin) for br in branches]),
            branch_returns=np.array([at(br.returns) for br in branches]),
            branch_end=np.array([br.end for br in branches]),
            bif_kind=np.array([b.kind for _, b in bifs], dtype="<U16"),
            bif_value=np.array([b.value for _, b in bifs]),
            bif_branch=np.array([i for i, _ in bifs], dtype=np.int64),
            bif_period=np.array([b.period for _, b in bifs], dtype=np.int64),
            bif_state=np.array([b.state for _, b in bifs]).reshape(len(bifs), d),
            bif_multipliers=np.array([b.multipliers for _, b in bifs]).reshape(len(bifs), d),
            bif_bracket=np.array([b.bracket for _, b in bifs]),
            wall_time=np.array(result.wall_time),
            meta=json.dumps({"made_by": made_by(), "param": result.param}),
        )
        with paths[1].open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(
                ["branch", "period", result.param, *result.labels]
                + [f"abs_mu{i}" for i in range(1, d + 1)]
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
            w.writerow(["kind", result.param, "period", "branch", shown, "abs_mu1", "bracket"])
            for i, b in bifs:
                w.writerow(
                    [b.kind, f"{b.value:.9g}", b.period, i, f"{b.state[result.plotted]:.9g}"]
                    + [f"{abs(b.multipliers[0]):.6g}", b.bracket_text]
                )
    except OSError as exc:
        raise VibroError(f"out: cannot write in {str(directory)!r}: {exc.strerror}") from None
    return paths
