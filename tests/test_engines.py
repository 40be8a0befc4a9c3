"""Physics checks of both engines: analytic cases, one impact, MuJoCo against the reference."""

import dataclasses

import numpy as np
import pytest
from conftest import steady_state, vibro_impact, vibro_impact_params

from vibro.dynamics.poincare import detect_period, stroboscopic
from vibro.engines.mujoco.engine import MujocoEngine
from vibro.engines.mujoco.options import ModelOptions
from vibro.engines.reference import ReferenceEngine
from vibro.errors import VibroError
from vibro.studies import contact as cv

NO_IMPACT = dict(B=1.0)  # the wall is far beyond the ~0.03 m amplitude
DT_1E4 = ModelOptions(timestep=1e-4)  # the step these accuracy bounds were measured at


@pytest.mark.parametrize("omega", [0.7, 3.0, 6.0])
def test_reference_matches_analytic_steady_state(omega):
    # the solution is exact; after 150 s the slowest transient (time constant ~2.5 s)
    # has decayed by e^-60, so only rounding is left
    p = vibro_impact_params(**NO_IMPACT)
    sec = stroboscopic(ReferenceEngine(vibro_impact(p), [omega]), np.zeros(4), transient=150, periods=3)
    expected = steady_state(p, omega, sec.t[0])
    np.testing.assert_allclose(sec.points[0], expected, atol=1e-11)


def test_mujoco_matches_analytic_steady_state():
    # semi-implicit Euler is first order: the error is O(w_n dt) ~ 1e-3 of each
    # component's amplitude at dt = 1e-4 (measured 1.5e-4 for x2')
    p = vibro_impact_params(**NO_IMPACT)
    sec = stroboscopic(
        MujocoEngine(vibro_impact(p), [3.0], options=DT_1E4), np.zeros(4), transient=150, periods=2
    )
    expected = steady_state(p, 3.0, sec.t[0])
    amplitude = np.abs(steady_state(p, 3.0, np.linspace(0, 2 * np.pi / 3.0, 400))).max(axis=0)
    assert np.all(np.abs(sec.points[0] - expected) < 1e-3 * amplitude)


def single_impact(engine_cls, **kw):
    """m2 nearly free (c2 tiny, no forcing) hits the wall at 1 m/s; dense samples."""
    p = vibro_impact_params(c2=1e-9, a2=0.0, B=0.03)
    T = 0.04  # one 'period' of a dummy excitation frequency, s; the impact lasts ~4.5 ms
    engine = engine_cls(vibro_impact(p), [2 * np.pi / T], **kw)
    state = np.array([[0.0, 0.0, p["B"] - 0.005, 1.0]])  # 5 ms before contact
    seg = engine.advance(state, np.zeros(1, dtype=int), 4, samples=4000)  # every 1e-5 s
    return p, seg


@pytest.mark.parametrize(
    "engine_cls, kw, tol",
    [
        (ReferenceEngine, {}, 1e-10),  # exact: rounding x eigenvector conditioning (~1e4)
        # Euler at dt = 1e-5 (phase 7e-3 rad per step in contact): restitution 1 +- 1e-3
        (MujocoEngine, {"options": ModelOptions(timestep=1e-5), "samples_per_period": 4000}, 1e-3),
        (
            MujocoEngine,
            {"options": ModelOptions(timestep=1e-5, obstacle="limit"), "samples_per_period": 4000},
            1e-3,
        ),
        (
            MujocoEngine,
            {"options": ModelOptions(timestep=1e-5, obstacle="spring"), "samples_per_period": 4000},
            1e-3,
        ),
    ],
)
def test_single_impact_restitution_and_contact_time(engine_cls, kw, tol):
    p, seg = single_impact(engine_cls, **kw)
    x2, v2, t = seg.state[0, :, 2], seg.state[0, :, 3], seg.t[0]
    assert not seg.failed[0]
    assert v2[-1] < 0
    assert abs(-v2[-1] / 1.0 - 1.0) < tol  # restitution: elastic spring, no damping
    in_contact = x2 > p["B"]
    duration = np.ptp(t[in_contact]) + (t[1] - t[0])
    c3 = vibro_impact(p).stops[0].stiffness
    expected = np.pi * np.sqrt(p["m2"] / c3)  # half period of m2 on c3: 4.514 ms
    assert abs(duration - expected) < 2 * (t[1] - t[0])  # resolved to the sample spacing
    energy_in, energy_out = 0.5 * p["m2"] * 1.0**2, 0.5 * p["m2"] * v2[-1] ** 2
    assert abs(energy_out / energy_in - 1) < 2 * tol


@pytest.mark.parametrize("obstacle", ["contact", "limit"])
def test_mujoco_contact_force_is_the_penalty_spring(obstacle):
    p, seg = single_impact(
        MujocoEngine, options=ModelOptions(timestep=1e-5, obstacle=obstacle), samples_per_period=4000
    )
    # force[j] was computed at the start of the step ending at sample j, i.e. at state j-1
    x2_before = seg.state[0, :-1, 2]
    force = seg.force[0, 1:]
    penalty = vibro_impact(p).stops[0].stiffness * np.clip(x2_before - p["B"], 0, None)
    touching = penalty > 0.01 * penalty.max()
    assert touching.sum() > 300
    # impedance d = 1e-4 leaves a fraction d of the force that cancels the free acceleration
    np.testing.assert_allclose(force[touching], penalty[touching], rtol=1e-3)
    assert np.all(np.abs(force[~touching]) <= 0.011 * penalty.max())


@pytest.fixture(scope="module")
def period_one():
    p = vibro_impact_params()
    sections = {}
    for name, engine in [
        ("reference", ReferenceEngine(vibro_impact(p), [1.3])),
        ("mujoco", MujocoEngine(vibro_impact(p), [1.3], options=DT_1E4)),
    ]:
        sections[name] = stroboscopic(engine, np.zeros(4), transient=150, periods=10)
    return sections


def test_period_one_orbit_mujoco_against_reference(period_one):
    ref, mj = period_one["reference"], period_one["mujoco"]
    assert detect_period(ref.points[0], tol=1e-10) == 1
    assert detect_period(mj.points[0], tol=1e-10) == 1
    # the orbit touches the wall, so the section point is non-trivial
    assert ref.points[0, 0, 2] > 0.0299
    # issue contract 1e-4 m; Euler at dt = 1e-4 measured ~5e-8 m on this orbit
    np.testing.assert_allclose(mj.points[0], ref.points[0], atol=1e-5)


def test_period_one_orbit_is_a_fixed_point_of_the_section_map(period_one):
    ref = period_one["reference"]
    engine = ReferenceEngine(vibro_impact(), [1.3])
    p = ref.points[:, -1]
    image = engine.advance(p, ref.q0 + 4 * 9, 4).last
    np.testing.assert_allclose(image, p, atol=1e-12)


def test_reference_section_points_are_converged():
    # refining the event-check spacing 5x changes nothing beyond 1e-8 m, periodic or not:
    # the solution between checks is exact and each switch is located to rounding
    p = vibro_impact_params()
    runs = [
        stroboscopic(
            ReferenceEngine(vibro_impact(p), [1.3, 2.4], resolution=r), np.zeros(4), transient=60, periods=4
        )
        for r in (0.1, 0.02)
    ]
    np.testing.assert_allclose(runs[0].points[0], runs[1].points[0], atol=1e-8)
    # a chaotic orbit over a short horizon (60 s) still agrees: no event is missed
    np.testing.assert_allclose(runs[0].points[1], runs[1].points[1], atol=1e-6)


def test_rk4_and_implicitfast_run():
    p = vibro_impact_params()
    for integrator in ("RK4", "implicitfast"):
        e = MujocoEngine(vibro_impact(p), [1.3], options=ModelOptions(integrator=integrator, timestep=2e-4))
        seg = e.advance(np.zeros((1, 4)), np.zeros(1, dtype=int), 8)
        assert not seg.failed[0]


def test_divergence_is_reported_not_returned():
    # dt = 0.05 s is far beyond the explicit stability limit of the stiff contact
    p = vibro_impact_params()
    e = MujocoEngine(vibro_impact(p), [6.0], options=ModelOptions(timestep=0.05))
    seg = e.advance(np.array([[0.0, 0.0, 0.0, 5.0]]), np.zeros(1, dtype=int), 400)
    assert seg.failed[0]
    assert seg.reason[0]
    assert np.isnan(seg.state).all()


def test_discrete_integrator_resolves_what_euler_cannot_and_damps_what_it_can():
    # MuJoCo's "discrete" integrator folds each constraint row's spring into the step: a contact
    # stiffer than the step resolves (timeconst x dampratio = 6e-6 s < dt = 4e-4 s) stays finite,
    # where Euler diverges; the cost is damping that grows with dt / timeconst (MuJoCo's
    # documentation), measured here as the restitution of one impact at 1 m/s
    def impact(name: str, integrator: str, dt: float):
        variant = cv.solver_variant(name, dt)
        model = dataclasses.replace(variant.model, integrator=integrator)
        return cv.single_impact(dataclasses.replace(variant, model=model))[0]

    with pytest.raises(VibroError, match="diverged"):
        impact("std-0.002-0.003", "Euler", 4e-4)
    assert 0 < impact("std-0.002-0.003", "discrete", 4e-4).restitution[0] < 1
    # resolved (timeconst x dampratio = 1.5e-3 s, 60 steps of 2.5e-5 s): Euler keeps the
    # restitution exp(-pi 0.003) ~ 0.99 at every dt; discrete loses 0.025 at 2.5e-5 s, 0.3 at 4e-4 s
    euler = [impact("std-0.5-0.003", "Euler", dt).restitution[0] for dt in (2.5e-5, 4e-4)]
    discrete = [impact("std-0.5-0.003", "discrete", dt).restitution[0] for dt in (2.5e-5, 4e-4)]
    np.testing.assert_allclose(euler, 0.99, atol=0.003)
    assert 0.95 < discrete[0] < euler[0] and discrete[1] < discrete[0] - 0.2
