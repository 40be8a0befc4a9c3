"""The whole continuation (``continue_orbits``): the branches from the starting orbits, switched
onto the period-2k branch at every period doubling, each point reported once."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from vibro._plan import check_continuation
from vibro.errors import VibroError
from vibro.orbits.continuation.follow import follow
from vibro.orbits.continuation.problem import (
    MATCH_RTOL,
    SWITCH_STEPS,
    Bifurcation,
    Branch,
    Continuation,
    Family,
    Problem,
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
    if not isinstance(family, Family):
        raise VibroError(f"family: expected a Family, got {type(family).__name__}")
    lo, hi = check_continuation(
        period=period,
        max_period=max_period,
        max_step=max_step,
        bounds=bounds,
        max_points=max_points,
        positive=family.param == "omega",
    )
    try:
        state = np.asarray(state, dtype=float)
    except (TypeError, ValueError):
        state = np.zeros(0)
    dim = 2 * len(family.description.masses)
    if state.shape != (dim,) or not np.isfinite(state).all():
        raise VibroError(f"state: expected {dim} finite numbers, got {state.tolist()}")
    if not (lo < hi and lo <= value <= hi):
        raise VibroError(f"range: {family.param} = {value:g} is not inside [{lo:g}, {hi:g}]")
    options = dict(bounds=bounds, max_step=max_step, max_points=max_points)
    back = follow(family, state, value, period=period, direction=-1.0, **options)
    ahead = follow(family, state, value, period=period, direction=1.0, **options)
    branches = [join(back, ahead)]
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
            new = switch(family, bif, **options)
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


def switch(family: Family, bif: Bifurcation, **options) -> Branch | None:
    """The period-2k branch born at a period doubling, or None if none is found.

    At the doubling, two branches of fixed points of P^2k cross: the period-k one and the
    period-2k one, which leaves along the -1 eigenvector v. The new branch is followed from the
    point along v, made orthogonal to the period-k branch's tangent, in one direction (the other
    gives the same orbits, one period later), until it returns to period k or leaves the range.
    """
    k = bif.period
    match = MATCH_RTOL * family.scale
    single = Problem(family, k, bif.value)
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


def join(back: Branch, ahead: Branch) -> Branch:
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
