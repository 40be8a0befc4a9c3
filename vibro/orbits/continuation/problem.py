"""A continuation's problem (``Family``: the orbits' system, parameter and its scale), its
options (the constants), its results (``Branch``, ``Bifurcation``, ``Continuation``), and the
map a corrector solves (``Problem``) with the multipliers' test functions (``TESTS``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from vibro.engines.reference import ReferenceEngine
from vibro.errors import VibroError
from vibro.orbits.shooting import NEWTON_TOL, Gaps, monodromy, orbit_gaps, sorted_eigenvalues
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
            return ReferenceEngine(self.system, [value])
        return ReferenceEngine(self._system(self.params.replace(**{self.param: value})), [self.omega])

    def value_of(self, params: Parameters, omega: float) -> float:
        return omega if self.param == "omega" else params[self.param]

    @cached_property
    def system(self) -> ImpactOscillator:
        """The system at ``params`` (along omega, the one system of every engine)."""
        return self._system(self.params)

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
class Point:
    """A corrected point: x (d,), p, y (d + 1,) scaled, jac (d, d + 1) of the scaled residual, m (d, d)
    monodromy, mu (d,), gaps (``Gaps`` of the one orbit) or None."""

    x: np.ndarray
    p: float
    y: np.ndarray
    jac: np.ndarray
    m: np.ndarray
    mu: np.ndarray
    gaps: Gaps | None = None


class Problem:
    """F(x, p) = P^k(x) - x of one family and period, in scaled variables."""

    def __init__(self, family: Family, k: int, value: float) -> None:
        self.family, self.k = family, k
        self.xs = state_scale(family.engine(value).system)
        self.ps = family.scale
        self.scales = np.append(self.xs, self.ps)
        self.d = len(self.xs)  # the state dimension; y = (x / xs, p / ps) has d + 1 components
        self.fixed = np.eye(self.d + 1)[self.d]  # the parameter's direction in y

    def evaluate(self, y: np.ndarray) -> tuple[np.ndarray, Point]:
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
        point = Point(x=x, p=p, y=y.copy(), jac=jac, m=m[0], mu=sorted_eigenvalues(m[0]))
        return (end[0] - x) / self.xs, point

    def correct(
        self, y_pred: np.ndarray, normal: np.ndarray, *, max_iter: int = CORRECTOR_ITER
    ) -> tuple[Point, int] | None:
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

    def tangent(self, point: Point, previous: np.ndarray) -> np.ndarray:
        """(d + 1,) unit tangent at point, oriented along ``previous``."""
        t = np.linalg.solve(np.vstack([point.jac, previous]), self.fixed)
        return t / np.linalg.norm(t)

    def with_gaps(self, point: Point) -> Point:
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
