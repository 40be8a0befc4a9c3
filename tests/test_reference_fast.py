"""The reference engine's fast path against its plain event search (every step checked, resolution 0.02)."""

import numpy as np
import pytest
from conftest import quarter_car, quarter_car_params, steady_state, vibro_impact, vibro_impact_params

from vibro.engines import _exact
from vibro.engines.base import period
from vibro.engines.reference import ReferenceEngine

PLAIN = dict(skip_clear=False, resolution=0.02)
BUMP = dict(bump_stiffness=100 * 24123.21, clearance=0.005)  # the study's stop


def settle(system, omega, transient):
    """(n, 4) states and (n,) start q after about ``transient`` s from rest, fast path."""
    omega = np.asarray(omega, dtype=float)
    q = 1 + 4 * np.ceil(transient / period(omega)).astype(int)
    seg = ReferenceEngine(system, omega).advance(np.zeros((len(omega), 4)), np.zeros(len(omega), int), q)
    return seg.last, q


def deviations(system, omega, state, q0, periods, *, fast=None, plain=PLAIN):
    """Max |fast - plain| of the states and of the (renormalised) tangents, period by period.

    periods: (n,) forcing periods to run each simulation for, from its own q0.
    fast, plain: the two engines' options (None: the fast path's defaults).
    """
    omega = np.asarray(omega, dtype=float)
    n = len(omega)
    fast = ReferenceEngine(system, omega, **(fast or {}))
    plain = ReferenceEngine(system, omega, **plain)
    runs = [[np.array(state, dtype=float), np.tile(np.ones(4) / 2, (n, 1))] for _ in range(2)]
    q = np.array(q0)
    state_dev = tangent_dev = 0.0
    for k in range(max(periods)):
        active = k < np.asarray(periods)
        for run, engine in zip(runs, (fast, plain), strict=True):
            seg, run[1] = engine.advance_tangent(run[0], q, 4, run[1], active=active)
            assert not seg.failed.any()
            run[0] = seg.last
        scale = np.linalg.norm(runs[0][1], axis=1)[:, None]
        runs[0][1], runs[1][1] = runs[0][1] / scale, runs[1][1] / scale
        state_dev = max(state_dev, np.abs(runs[0][0] - runs[1][0]).max())
        tangent_dev = max(tangent_dev, np.abs(runs[0][1] - runs[1][1]).max())
        q = q + 4 * active
    return state_dev, tangent_dev, runs[0][0]


def test_impacting_periodic_and_grazing_orbits():
    # 1.3 comes within 8e-5 m of the wall without touching; 3.64 and 6.0 impact every period;
    # 4.0 is period 1 with a 5e-5 m deep impact (measured with NumPy 2.4.6: 1.8e-11 and 8.8e-10)
    omega = [1.3, 3.64, 6.0, 4.0]
    state, q = settle(vibro_impact(), omega, 100.0)
    state_dev, tangent_dev, _ = deviations(vibro_impact(), omega, state, q, [1, 3, 6, 3])
    assert state_dev < 1e-10  # m, m/s
    # unit tangents: the plain search itself at resolution 0.1 and 0.02 differs by 1.3e-9 here
    assert tangent_dev < 1e-8


def test_a_chaotic_orbit_within_the_plain_search_own_spread():
    # 4.64 is chaotic and amplifies rounding: any two correct event searches part by the rounding
    # times e^(LLE t). So the fast path is held to the plain search's own spread between two
    # resolutions, measured here (with NumPy 2.4.6: fast 2.5e-10 and 3.1e-8, plain 0.1 vs 0.02
    # 4.1e-10 and 5.0e-8 after 6 periods), not to a fixed number that a last-bit change moves.
    omega = [4.64]
    state, q = settle(vibro_impact(), omega, 100.0)
    state_dev, tangent_dev, _ = deviations(vibro_impact(), omega, state, q, [6])
    coarse = dict(PLAIN, resolution=0.1)
    spread, tangent_spread, _ = deviations(vibro_impact(), omega, state, q, [6], fast=coarse)
    assert 0 < spread < 1e-8 and 0 < tangent_spread < 1e-6  # it is rounding, amplified
    assert state_dev < 10 * spread
    assert tangent_dev < 10 * tangent_spread


def test_from_rest_through_the_transient():
    omega = [0.8, 2.4, 7.0]
    state_dev, tangent_dev, _ = deviations(vibro_impact(), omega, np.zeros((3, 4)), [0, 0, 0], [1, 2, 4])
    assert state_dev < 1e-10
    assert tangent_dev < 1e-8


def test_literal_obstacle_force():
    # the force jumps by c3 B at the wall: short, stiff contacts and a non-trivial saltation
    omega = [2.25, 4.5, 4.64]
    literal = vibro_impact(obstacle_force="literal")
    state_dev, tangent_dev, end = deviations(literal, omega, np.zeros((3, 4)), [0, 0, 0], [2, 4, 4])
    assert state_dev < 1e-10
    assert tangent_dev < 1e-8
    no_wall = vibro_impact(vibro_impact_params(B=1.0))
    _, _, free = deviations(no_wall, omega, np.zeros((3, 4)), [0, 0, 0], [2, 4, 4])
    assert (np.abs(end - free).max(axis=1) > 1e-4).all()  # every run did hit the wall


def test_a_marker_locates_the_extrema_and_leaves_the_solution():
    """A marker x2' = 0 is crossed at every extremum of x2, the vector field the same on both sides.
    The literal force's period-2 orbit at 5.0 rad/s bounces three times in its two periods, each
    bounce 1e-5 - 4e-5 s long with its deepest point, the marker's crossing, inside."""
    literal = vibro_impact(obstacle_force="literal")
    state, q = settle(literal, [5.0], 100.0)
    engine = ReferenceEngine(literal, [5.0])
    plain = engine.advance(state, q, 8, samples=8)
    seg, cross = engine.with_markers(np.array([[0.0, 0.0, 0.0, 1.0]])).advance_crossings(
        state, q, 8, samples=8
    )
    # the marker's crossings split the steps elsewhere; the literal force's acceleration jumps by
    # c3 B / m2 = 1.45e4 m/s^2 at the wall, so an event time's last bits (~1e-15 s) move x2' by
    # ~1.5e-11 m/s per bounce (measured: 2.8e-12 m/s over these 3 bounces)
    np.testing.assert_allclose(seg.state, plain.state, rtol=0, atol=1e-10)
    assert (cross.row == 0).all() and (np.diff(cross.t) > 0).all()
    stop, marker = cross.surface == 0, cross.surface == 1
    assert np.abs(cross.state[stop, 2] - 0.03).max() < 1e-15 and np.abs(cross.state[marker, 3]).max() < 1e-11
    entries = np.flatnonzero(stop & cross.beyond)
    assert len(entries) == 3
    # entry, the deepest point (x2' turns negative), exit
    for i in entries:
        assert cross.surface[i + 1] == 1 and not cross.beyond[i + 1] and cross.state[i + 1, 2] > 0.03
        assert cross.surface[i + 2] == 0 and not cross.beyond[i + 2]
        assert 1e-5 < cross.t[i + 2] - cross.t[i] < 4e-5


def test_a_one_nanometre_graze_is_not_missed():
    # the impact-free steady state at 1.3 rad/s, with the wall moved to 1e-9 m below its peak
    free = vibro_impact_params(B=1.0)
    omega = 1.3
    amplitude = np.abs(steady_state(free, omega, np.linspace(0, 2 * np.pi / omega, 20001))[:, 2]).max()
    start = steady_state(free, omega, np.zeros(1))
    grazed = vibro_impact(free.replace(B=amplitude - 1e-9))
    state_dev, tangent_dev, end = deviations(grazed, [omega], start, [0], [1])
    assert state_dev < 1e-10
    # the tangent through a graze is ill-conditioned (the crossing time goes as 1 / sqrt(depth)):
    # the plain search itself at resolution 0.1 and 0.02 differs by 1.2e-6 here
    assert tangent_dev < 1e-5
    _, _, untouched = deviations(vibro_impact(free), [omega], start, [0], [1])
    assert np.abs(end - untouched).max() > 1e-9  # the graze changed the orbit


def test_quarter_car_damper_and_bump_stop():
    # two surfaces: the damper's switch at zero suspension rate and the bump stop
    car = quarter_car(quarter_car_params(**BUMP))
    omega = [12.566, 25.0]  # 10 and 20 m/s on the 5 m road: the stop engages every period
    state, q = settle(car, omega, 4.0)
    state_dev, tangent_dev, _ = deviations(car, omega, state, q, [2, 4])
    assert state_dev < 1e-10
    assert tangent_dev < 1e-8


def test_dense_samples_agree():
    omega = [3.64, 6.0]
    state, q = settle(vibro_impact(), omega, 30.0)
    fast = ReferenceEngine(vibro_impact(), omega).advance(state, q, 4, samples=200)
    plain = ReferenceEngine(vibro_impact(), omega, **PLAIN).advance(state, q, 4, samples=200)
    assert fast.force.max() > 0  # samples inside contacts
    # inside a contact the stiff mode's eigenvectors cost ~1e-10 m/s of rounding, growing with the
    # time since the step began: the plain search itself at resolution 0.1 and 0.02 differs by
    # 1.04e-10 m/s here, and the fast one, whose samples are read off steps that run on to the
    # next switch, by 2.1e-10 m/s. So it is held to 3 times the plain search's own spread
    coarse = ReferenceEngine(vibro_impact(), omega, **dict(PLAIN, resolution=0.1)).advance(
        state, q, 4, samples=200
    )
    spread = np.abs(coarse.state - plain.state).max(axis=(0, 1))  # (4,)
    assert (spread < 1e-9).all()
    np.testing.assert_array_less(np.abs(fast.state - plain.state).max(axis=(0, 1)), 3 * spread + 1e-12)


def test_inactive_simulations_keep_state_and_tangent():
    engine = ReferenceEngine(vibro_impact(), [1.3, 4.64])
    state = np.array([[0.001, 0.0, 0.02, 0.1], [0.0, 0.1, 0.029, 0.2]])
    tangent = np.array([[1.0, 2.0, 3.0, 4.0], [0.5, 0.5, 0.5, 0.5]])
    active = np.array([False, True])
    seg, out = engine.advance_tangent(state, np.array([0, 0]), 4, tangent, active=active)
    np.testing.assert_array_equal(seg.last[0], state[0])
    np.testing.assert_array_equal(out[0], tangent[0])
    both, out_both = engine.advance_tangent(state, np.array([0, 0]), 4, tangent)
    np.testing.assert_array_equal(seg.last[1], both.last[1])
    np.testing.assert_array_equal(out[1], out_both[1])


def test_exact_engine_has_no_step_and_prefers_the_tangent_method():
    engine = ReferenceEngine(vibro_impact(), [1.0, 2.0])
    assert np.isnan(engine.dt).all() and engine.dt.shape == (2,)
    assert ReferenceEngine.lyapunov_methods[0] == "tangent"
    assert set(ReferenceEngine.lyapunov_methods) == {"tangent", "benettin"}


@pytest.mark.parametrize("skip_clear", [True, False])
def test_with_omega_keeps_the_settings(skip_clear):
    engine = ReferenceEngine(vibro_impact(), [1.0], resolution=0.05, skip_clear=skip_clear)
    twin = engine.twins()
    assert (twin.resolution, twin.skip_clear) == (0.05, skip_clear)
    assert twin.omega.tolist() == [1.0, 1.0]


def test_a_switch_at_the_very_start_still_moves_on():
    # rounding can put a state that just switched on the far side of the surface again;
    # the root search then returns a point past the start, as the plain search did
    weights, lam = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], dtype=complex), np.full(7, -1.0 + 0j)
    assert 0 < _exact._root(weights, lam, 0.5, 0.0, 1.0, 0.0) <= 4e-16
    # this batch (the literal force's short, stiff contacts) stalled there at zero progress once
    engine = ReferenceEngine(vibro_impact(obstacle_force="literal"), [4.64, 1.3])
    seg = engine.advance(np.zeros((2, 4)), np.zeros(2, dtype=int), np.array([297, 85]))
    assert not seg.failed.any()


def test_a_simulation_is_the_same_alone_and_in_any_batch_order():
    # each simulation is integrated alone (the compiled loop): its states, tangent and crossings
    # must not depend on the others in its batch, nor on their order, to the bit
    omega = np.array([1.3, 3.0, 4.64, 6.0])  # grazing-free, impacting, chaotic, impacting
    system = vibro_impact()
    tangent = np.tile([1.0, 0.0, 0.0, 0.0], (4, 1))

    def run(order):
        engine = ReferenceEngine(system, omega[order], markers=np.array([[0.0, 0.0, 0.0, 1.0]]))
        seg, cross = engine.advance_crossings(np.zeros((len(order), 4)), np.zeros(len(order), int), 200)
        _, out = ReferenceEngine(system, omega[order]).advance_tangent(seg.last, 200, 40, tangent[order])
        return seg.state, out, cross

    batch = run(np.arange(4))
    for order in (np.array([3, 2, 1, 0]), *[np.array([i]) for i in range(4)]):
        state, out, cross = run(order)
        np.testing.assert_array_equal(state, batch[0][order])
        np.testing.assert_array_equal(out, batch[1][order])
        for pos, i in enumerate(order):
            mine, theirs = cross.row == pos, batch[2].row == i
            np.testing.assert_array_equal(cross.t[mine], batch[2].t[theirs])
            np.testing.assert_array_equal(cross.state[mine], batch[2].state[theirs])
            np.testing.assert_array_equal(cross.surface[mine], batch[2].surface[theirs])
