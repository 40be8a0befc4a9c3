"""The compiled periodicity test and limit distance against their plain NumPy definitions, on
open-ended inputs (NaN points, any period, tolerance and contraction rate)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vibro.dynamics.poincare import detect_period, distance_to_limit


def plain_detect_period(points, *, tol, max_period, repeats):
    """``detect_period`` as array operations over every k (the definition the loop compiles)."""
    p = np.asarray(points, dtype=float)
    tol = np.broadcast_to(np.asarray(tol, dtype=float), p.shape[:-2] + p.shape[-1:])[..., None, :]
    found = np.zeros(p.shape[:-2], dtype=np.int64)
    count = p.shape[-2]
    for k in range(max_period, 0, -1):
        span = count - k if repeats is None else repeats * k
        if span < k or span + k > count:
            continue
        recent = p[..., count - span - k :, :]
        with np.errstate(invalid="ignore"):
            same = (np.abs(recent[..., k:, :] - recent[..., :-k, :]) < tol).all(axis=(-2, -1))
        found[same] = k
    return found


def plain_distance_to_limit(points, k, rate, T, error):
    """``distance_to_limit`` as array operations over every period k and multiple j."""
    m, size, d = points.shape
    out = np.full((m, d), np.inf)
    for kk in np.unique(k[(k > 0) & (2 * k <= size)]):
        sel = k == kk
        for j in range(kk, size // 2 + 1, kk):
            change = np.abs(points[sel, size - j :] - points[sel, size - 2 * j : size - j]).max(axis=1)
            excess = change - 2 * error[sel]
            contraction = np.where(rate[sel] < 0, -np.expm1(rate[sel] * j * T[sel]), 0.0)[:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                bound = np.where(excess > 0, excess / contraction, 0.0)
            out[sel] = np.fmin(out[sel], np.where(np.isnan(change), np.inf, bound))
    return out


@st.composite
def section_points(draw, max_runs=4, max_points=24):
    """(m, P, 4) points that repeat with some period, with noise of some size and NaN holes."""
    m = draw(st.integers(1, max_runs))
    count = draw(st.integers(1, max_points))
    period = draw(st.integers(1, 9))
    seed = draw(st.integers(0, 2**32 - 1))
    noise = draw(st.sampled_from([0.0, 1e-9, 1e-4, 1.0]))
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(m, period, 4))
    points = np.tile(base, (1, count // period + 1, 1))[:, :count] + noise * rng.normal(size=(m, count, 4))
    if draw(st.booleans()):
        points[rng.random((m, count, 4)) < 0.05] = np.nan
    return points


@settings(max_examples=300, deadline=None)
@given(
    section_points(),
    st.sampled_from([1e-8, 1e-5, 1e-2]),
    st.integers(1, 32),
    st.one_of(st.none(), st.integers(1, 4)),
    st.booleans(),
)
def test_detect_period_is_its_definition(points, tol, max_period, repeats, per_component):
    tol = np.linspace(0.5, 2.0, 4) * tol if per_component else tol
    expected = plain_detect_period(points, tol=tol, max_period=max_period, repeats=repeats)
    np.testing.assert_array_equal(
        detect_period(points, tol=tol, max_period=max_period, repeats=repeats), expected
    )


@settings(max_examples=300, deadline=None)
@given(section_points(), st.data())
def test_distance_to_limit_is_its_definition(points, data):
    m = points.shape[0]
    k = np.array(data.draw(st.lists(st.integers(-1, 8), min_size=m, max_size=m)))
    rate = np.array(
        data.draw(st.lists(st.sampled_from([-2.0, -0.01, 0.0, 0.3, np.nan]), min_size=m, max_size=m))
    )
    T = np.array(data.draw(st.lists(st.sampled_from([0.3, 1.0, 4.0]), min_size=m, max_size=m)))
    error = np.full((m, 4), data.draw(st.sampled_from([0.0, 1e-9, 1e-3])))
    np.testing.assert_array_equal(
        distance_to_limit(points, k, rate, T, error), plain_distance_to_limit(points, k, rate, T, error)
    )
