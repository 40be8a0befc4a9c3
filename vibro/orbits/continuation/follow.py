"""Following one branch by pseudo-arclength continuation (``follow``): the step control, the
crossing of a grazing, and the period-2k branch's return to period k."""

from __future__ import annotations

import itertools

import numpy as np

from vibro.errors import VibroError
from vibro.orbits.continuation.events import events_between
from vibro.orbits.continuation.problem import (
    GRAZING_FRACTION,
    MAX_TURN,
    MERGED_RTOL,
    PARAMETER_JUMPS,
    Bifurcation,
    Branch,
    Family,
    Point,
    Problem,
)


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
    prob = Problem(family, period, value)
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
            found.extend(events_between(prob, a, b, ta, tb))
    return _branch(prob, points, tuple(found), end, returns)


def _doubling_between(family: Family, k: int, a: Point, b: Point, t: np.ndarray) -> Bifurcation | None:
    """The period doubling of the period-k branch where the period-2k orbit's halves swap between
    a and b, or None: the period-k branch is followed from the mean of a's halves in the
    direction of the tangent t, and its doubling located. The doubling lies on the branch
    between a and b, so about within the chord's length of a.p (1.5 chords are searched; the
    point returned to may lie that far outside the continuation's bounds)."""
    middle = 0.5 * (a.x + a.gaps.returns[0, k - 1])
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


def _retraces(new: Point, point: Point, behind: Point | None) -> bool:
    """Whether the step point -> new lands back where the branch came from (nearer to the point
    behind than half the last step): past a grazing, the tangent of the impacting side can point
    back along the branch."""
    if behind is None:
        return False
    return bool(np.linalg.norm(new.y - behind.y) < 0.5 * np.linalg.norm(point.y - behind.y))


def _cross_grazing(
    prob: Problem, point: Point, behind: Point | None, max_step: float
) -> tuple[Point, int] | None:
    """The branch's next point across a grazing, where the arclength corrector fails (the map's
    Jacobian grows like 1 / sqrt(penetration), and the branch may turn back there: a non-smooth
    fold). Newton at fixed parameters PARAMETER_JUMPS either side of the point; the first orbit
    whose number of impacts differs is the branch on the other side, if it is within max_step
    and nearer to the point than half the distance to the orbit's other section points (it is
    not the same orbit in another phase), and does not go back along the branch (nor back
    across the grazing just crossed)."""
    others = (point.gaps.returns[0, :-1] - point.x) / prob.xs
    reach = min(max_step, 0.5 * np.linalg.norm(others, axis=1).min(initial=np.inf))
    for jump, side in itertools.product(PARAMETER_JUMPS, (1, -1)):
        result = prob.correct(point.y + side * jump * prob.fixed, prob.fixed)
        if result is None:
            continue
        new = prob.with_gaps(result[0])
        before, impacts = point.gaps.impacts[0], new.gaps.impacts[0]
        # back across the grazing just crossed (behind -> point), to the impacts behind had
        back = behind is not None and behind.gaps.impacts[0] == impacts != before
        near = np.linalg.norm(new.y - point.y) < reach and not _retraces(new, point, behind)
        if impacts != before and not back and near:
            return result
    return None


def _half_step(point: Point, prob: Problem) -> np.ndarray:
    """(d,) P^(k/2)(x) - x of a period-k point, in units of the state scale: 0 where the orbit
    has period k / 2, and its sign flips as the branch passes through such an orbit."""
    return (prob.with_gaps(point).gaps.returns[0, prob.k // 2 - 1] - point.x) / prob.xs


def _grazing_limit(points: list[Point], prob: Problem, max_step: float) -> float:
    """Longest next step: GRAZING_FRACTION of the predicted arclength to grazing."""
    if len(points) < 2:
        return max_step
    d = [abs(p.gaps.peak_gap[0]) / prob.xs[0] for p in points[-2:]]
    ds = np.linalg.norm(points[-1].y - points[-2].y)
    rate = abs(d[1] - d[0]) / ds if ds > 0 else 0.0
    return max_step if rate == 0 else GRAZING_FRACTION * d[1] / rate


def _branch(
    prob: Problem,
    points: list[Point],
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
        points=np.array([p.gaps.returns[0] for p in points]),
        multipliers=mu,
        stable=np.abs(mu).max(axis=1) < 1,
        min_gap=np.array([p.gaps.min_gap[0] for p in points]),
        peak_gap=np.array([p.gaps.peak_gap[0] for p in points]),
        impacts=np.array([p.gaps.impacts[0] for p in points]),
        bifurcations=found,
        end=end,
        returns=returns,
    )
