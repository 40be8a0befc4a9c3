"""The bifurcations between two consecutive points of a branch (``events_between``): smooth ones
shown on one smooth piece, grazings, and non-smooth folds bracketed by orbit existence."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from vibro.orbits.continuation.problem import (
    LOCATE_ITER,
    LOCATE_TOL,
    MU_ATOL,
    REFINE_TOL,
    TESTS,
    TIP_WIDENINGS,
    Bifurcation,
    Point,
    Problem,
)


def events_between(prob: Problem, a: Point, b: Point, ta: np.ndarray, tb: np.ndarray) -> list[Bifurcation]:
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

    def signed_gap(p: Point) -> float:
        gap = abs(prob.with_gaps(p).gaps.peak_gap[0])
        return gap if _impacts(p) == side else -gap

    lo, hi = _locate(prob, a, b, signed_gap)
    t_lo, t_hi = prob.tangent(lo, ta), prob.tangent(hi, tb)
    # where the branch turned back, lo and hi may lie on its two sides: no chord joins them
    middle = [] if turned else _smooth_events(prob, lo, hi, t_lo, t_hi)
    found = [*_smooth_events(prob, a, lo, ta, t_lo), *middle, *_smooth_events(prob, hi, b, t_hi, tb)]
    at = min((lo, hi), key=lambda p: abs(p.gaps.peak_gap[0]))
    bracket = abs(lo.p - hi.p)
    if turned and not any(f.kind == "fold" for f in found):
        # the branch turned back at the grazing, and its tip is not bracketed: the points either
        # side of the grazing may lie on its two sides, which do not meet between them
        bracket = np.nan
        found.append(Bifurcation("fold", at.p, prob.k, at.x, at.mu, np.nan))
    found.append(Bifurcation("grazing", at.p, prob.k, at.x, at.mu, bracket))
    return found


def _smooth_events(prob: Problem, a: Point, b: Point, ta: np.ndarray, tb: np.ndarray) -> list[Bifurcation]:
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

        def value(p: Point, test: Callable[[np.ndarray], float] = test) -> float:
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


def _tip(prob: Problem, a: Point, b: Point, ta: np.ndarray) -> tuple[Point, Point, float] | None:
    """The tip of a non-smooth fold between a and b (other numbers of impacts; the branch turned
    back), bracketed by the orbits' existence: each is followed by Newton at fixed parameter from
    its nearest orbit. From the segment's end nearer the tip (where both must exist) the
    parameter moves beyond by doubling steps until neither exists, then the bracket is bisected
    to ``LOCATE_TOL`` (or until only one of the two converges: the bracket found stands). Returns
    the two orbits at the last value where both exist (a's first) and the bracket's width, or None
    if it is not shown."""
    beyond = np.sign(ta[-1])  # the branch went this way before it turned back
    reach = np.linalg.norm(b.y - a.y)

    def orbits(value: float, near: tuple[Point, Point]) -> list[Point | None]:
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


def _impacts(point: Point) -> int:
    return int(point.gaps.impacts[0])


def _locate(
    prob: Problem, a: Point, b: Point, test: Callable[[Point], float], tol: float = LOCATE_TOL
) -> tuple[Point, Point]:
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


def _on_chord(prob: Problem, guess: np.ndarray, normal: np.ndarray, chord: np.ndarray) -> tuple | None:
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
