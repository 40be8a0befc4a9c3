"""The quarter car: damper signs, the linear case, the road input, MuJoCo against the reference."""

import json

import mujoco
import numpy as np
import pytest
from conftest import quarter_car, quarter_car_params

from vibro.cli.main import main
from vibro.dynamics import lyapunov
from vibro.dynamics.poincare import detect_period, stroboscopic
from vibro.dynamics.simulate import load_run, simulate
from vibro.engines.mujoco.engine import MujocoEngine
from vibro.engines.mujoco.mjcf import build_model, build_spec, forcing_actuators
from vibro.engines.mujoco.options import ModelOptions, compile_spec
from vibro.engines.reference import ReferenceEngine
from vibro.errors import VibroError
from vibro.systems.description import Parameters
from vibro.systems.oscillator import omega_to_speed, speed_to_omega

BUMP = dict(bump_stiffness=100 * 24123.21, clearance=0.005)  # the study's stop, engaged near 10 m/s


def damper_force(p: Parameters, state: np.ndarray) -> np.ndarray:
    """Damper force on m2 (N) for states (..., 4): -b (z2' - z1'), b by the sign of (z2 - z1)'."""
    rate = state[..., 3] - state[..., 1]
    return -np.where(rate > 0, p["b_rebound"], p["b_compression"]) * rate


def test_speed_to_omega():
    assert speed_to_omega(20.0, 5.0) == pytest.approx(2 * np.pi * 4)
    np.testing.assert_allclose(speed_to_omega(np.array([5.0, 10.0]), 5.0), [2 * np.pi, 4 * np.pi])
    assert omega_to_speed(speed_to_omega(13.0, 2.0), 2.0) == pytest.approx(13.0)
    with pytest.raises(VibroError, match="^speed:"):
        speed_to_omega(np.array([1.0, -2.0]), 5.0)
    with pytest.raises(VibroError, match="^L:"):
        speed_to_omega(1.0, 0.0)


# -- the damper -------------------------------------------------------------------------
@pytest.mark.parametrize("rate, b, region", [(0.3, 2300.0, 1), (-0.3, 1351.0, 0)])
def test_damper_force_in_both_engines(rate, b, region):
    """Rebound ((z2 - z1)' > 0) is resisted with 2300 N*s/m, compression with 1351."""
    car = quarter_car()
    state = np.array([0.0, -rate / 2, 0.0, rate / 2])  # springs at rest: only the damper acts
    expected = -b * rate  # N on m2, opposing the suspension velocity
    assert damper_force(car.params, state) == pytest.approx(expected, rel=1e-15)

    engine = ReferenceEngine(car, [10.0])
    assert engine.region_of(state[None])[0] == region
    z = np.concatenate([state, [0.0, 1.0, 1.0]])  # at t = 0: sin = 0, cos = 1
    accel = engine.generator[0, region, :4] @ z
    assert car.params["m2"] * accel[3] == pytest.approx(expected, rel=1e-12)
    assert car.params["m1"] * accel[1] == pytest.approx(-expected, rel=1e-12)

    model = build_model(car, ModelOptions())
    data = mujoco.MjData(model)
    data.qvel[:] = state[1::2]
    mujoco.mj_forward(model, data)
    # the active actuator carries the whole force, the other is clamped to zero
    active = "damper1_extension" if rate > 0 else "damper1_compression"
    idle = "damper1_compression" if rate > 0 else "damper1_extension"
    assert data.actuator_force[model.actuator(active).id] == pytest.approx(expected, rel=1e-12)
    assert data.actuator_force[model.actuator(idle).id] == 0.0
    assert car.params["m2"] * data.qacc[1] == pytest.approx(expected, rel=1e-12)


# -- the linear case ----------------------------------------------------------------------
def frequency_response(p: Parameters, omega: float) -> np.ndarray:
    """Complex amplitudes (Z1, Z2) of the linear car (one damper b) on the road z0 = a sin(wt).

    The textbook displacement form: the tyre spring c1 (z1 - z0) moves with the road.
    """
    b = p["b_rebound"]
    M = np.diag([p["m1"], p["m2"]])
    K = np.array([[p["c1"] + p["c2"], -p["c2"]], [-p["c2"], p["c2"]]])
    C = np.array([[b, -b], [-b, b]])
    return np.linalg.solve(K - omega**2 * M + 1j * omega * C, [p["c1"] * p["a"], 0.0])  # z = Im(Z e^{iwt})


@pytest.mark.parametrize("speed", [3.0, 7.0, 20.0, 35.0])  # below, near and above the body mode (7 m/s)
def test_linear_car_against_the_analytic_response(speed):
    p = quarter_car_params(b_compression=2300.0)  # equal coefficients: a linear 2-DOF system
    omega = speed_to_omega(speed, p["L"])
    Z = frequency_response(p, omega)
    for engine, tol in [
        # exact solution; after 20 s the slowest transient (rate ~2.4 1/s) is down by e^-48,
        # measured 1e-11 (rounding)
        (ReferenceEngine(quarter_car(p), [omega]), 1e-10),
        # Euler at dt = 1e-4 is first order: O(w_hop dt) ~ 8e-3 at the wheel-hop mode (83 rad/s),
        # measured <= 1.6e-3 relative in amplitude and 2.6e-3 rad in phase (at 35 m/s)
        (MujocoEngine(quarter_car(p), [omega]), 1e-2),
    ]:
        sec = stroboscopic(engine, np.zeros(4), transient=20, periods=2)
        z, v = sec.points[0, -1, 0::2], sec.points[0, -1, 1::2]
        # at the section wt = pi/2 + 2 pi k: z = |Z| cos(phi), z' = -w |Z| sin(phi)
        amplitude = np.hypot(z, v / omega)
        phase = np.arctan2(-v / omega, z)
        np.testing.assert_allclose(amplitude, np.abs(Z), rtol=tol)
        np.testing.assert_allclose(phase, np.angle(Z), atol=tol)


def test_road_force_is_the_moving_tyre_base():
    """c1 a sin(wt) on m1 (the model's form) = the tyre spring c1 (z1 - z0) on a moving road."""
    car = quarter_car(quarter_car_params(a=0.02))
    p, omega, dt = car.params, speed_to_omega(15.0, 5.0), 1e-4
    options = ModelOptions(timestep=dt)
    force_form = build_model(car, options)
    assert [name for name, _, _ in forcing_actuators(car)] == ["base_spring_z1"]

    spec = build_spec(car, options)
    spec.joint("z1").stiffness[0] = 0.0
    spec.actuator("base_spring_z1").gear[0] = 0.0
    road = spec.worldbody.add_body(name="road", pos=[0, 0, 0.0])
    road.add_joint(name="z0", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    road.add_geom(size=[0.05, 0.05, 0.01], type=mujoco.mjtGeom.mjGEOM_BOX, contype=0, conaffinity=0, mass=1)
    tyre = spec.add_tendon(name="tyre")
    tyre.wrap_joint("z1", 1.0)
    tyre.wrap_joint("z0", -1.0)
    tyre.stiffness[0] = p["c1"]
    displacement_form = compile_spec(spec, options)

    runs = []
    for model, drive in ((force_form, "ctrl"), (displacement_form, "road")):
        data = mujoco.MjData(model)
        data.qvel[:2] = [0.1, -0.05]
        out = []
        for _ in range(round(1.0 / dt)):
            if drive == "ctrl":
                data.ctrl[model.actuator("base_spring_z1").id] = np.sin(omega * data.time)
            else:  # the road's position and velocity are prescribed
                data.qpos[2], data.qvel[2] = (
                    p["a"] * np.sin(omega * data.time),
                    p["a"] * omega * np.cos(omega * data.time),
                )
            mujoco.mj_step(model, data)
            out.append(np.r_[data.qpos[:2], data.qvel[:2]])
        runs.append(np.array(out))
    # the same forces in the same order each step: equal to rounding over 10^4 steps
    np.testing.assert_allclose(runs[1], runs[0], atol=1e-12)
    assert np.abs(runs[0][:, 1]).max() > 1e-3  # and the road did move the body


# -- the paper's case at v = 20 m/s --------------------------------------------------------
@pytest.fixture(scope="module")
def at_20():
    omega = speed_to_omega(np.array([20.0]), 5.0)
    out = {}
    for name, engine, method in [
        ("reference", ReferenceEngine(quarter_car(), omega), lyapunov.tangent),
        ("mujoco", MujocoEngine(quarter_car(), omega), lyapunov.benettin),
    ]:
        sec = stroboscopic(engine, np.zeros(4), transient=20, periods=6)
        out[name] = sec, method(engine, sec.points[:, -1], sec.q0 + 24, 400)
    return out


def test_period_one_at_20_mps_mujoco_against_reference(at_20):
    ref, mj = at_20["reference"][0], at_20["mujoco"][0]
    assert detect_period(ref.points[0], tol=1e-10) == 1
    assert detect_period(mj.points[0], tol=1e-10) == 1
    # contract 1e-4 m; Euler at dt = 1e-4 measured 3.1e-6 m in z2 and 2.7e-4 m/s in z1'
    np.testing.assert_allclose(mj.points[0, :, 0::2], ref.points[0, :, 0::2], atol=1e-5)
    np.testing.assert_allclose(mj.points[0, :, 1::2], ref.points[0, :, 1::2], atol=1e-3)


def test_negative_lle_at_20_mps(at_20):
    sec, ref = at_20["reference"]
    mj = at_20["mujoco"][1]
    # the exact LLE of a period-1 orbit: its largest Floquet exponent, from the monodromy
    # matrix (the tangent flow of the four unit vectors over one period)
    omega = sec.omega[0]
    engine = ReferenceEngine(quarter_car(), [omega] * 4)
    _, monodromy = engine.advance_tangent(
        np.repeat(sec.points[:, -1], 4, axis=0), np.repeat(sec.q0 + 20, 4), 4, np.eye(4)
    )
    floquet = np.log(np.abs(np.linalg.eigvals(monodromy)).max()) * omega / (2 * np.pi)
    assert floquet == pytest.approx(-2.6173, abs=1e-4)  # measured; a complex pair of multipliers
    # the complex pair makes the per-period growth oscillate, an O(1) / t bias: +-0.04 1/s
    # over 40 s; over 100 s measured -2.6177 (tangent) and -2.6178 (Benettin, MuJoCo)
    assert abs(ref.lle[0] - floquet) < 0.02
    assert abs(mj.lle[0] - ref.lle[0]) < 0.01


# -- the bump stop -------------------------------------------------------------------------
def test_bump_stop_engages_at_the_clearance():
    car = quarter_car(quarter_car_params(**BUMP))
    c = car.params["clearance"]
    states = np.array([[c - 1e-6, 0, 0, 0], [c + 1e-3, 0, 0, 0]])
    np.testing.assert_allclose(car.impact_force(states), [0.0, car.params["bump_stiffness"] * 1e-3])
    assert ReferenceEngine(car, [10.0]).region_of(states).tolist() == [0, 2]
    model = build_model(car, ModelOptions())
    data = mujoco.MjData(model)
    forces = {}
    for z1, ncon in ((c - 1e-6, 0), (c + 1e-3, 1)):
        data.qpos[:] = [z1, 0.0]
        mujoco.mj_forward(model, data)
        assert data.ncon == ncon
        forces[ncon] = data.qfrc_constraint[1]
    # impedance 1e-4 leaves a fraction 1e-4 of the free-acceleration term
    assert forces[1] == pytest.approx(car.params["bump_stiffness"] * 1e-3, rel=1e-3)
    # without a bump stop nothing collides
    assert len(quarter_car().stops) == 0
    plain = build_model(quarter_car(), ModelOptions())
    assert (plain.geom_contype == 0).all()


@pytest.mark.parametrize("obstacle", ["contact", "limit", "spring"])
def test_bump_stop_mujoco_against_reference(obstacle):
    car = quarter_car(quarter_car_params(**BUMP))
    omega = speed_to_omega(np.array([10.0]), 5.0)  # hits the stop every period
    ref = stroboscopic(
        ReferenceEngine(car, omega), np.zeros(4), transient=10, periods=2, samples_per_period=200
    )
    mj = stroboscopic(
        MujocoEngine(car, omega, options=ModelOptions(obstacle=obstacle), samples_per_period=200),
        np.zeros(4),
        transient=10,
        periods=2,
        samples_per_period=200,
    )
    assert ref.trajectory.force.max() > 1000  # N: the stop carries load
    # Euler at dt = 1e-4 through 10 ms contacts: measured 4.5e-4 m/s (positions 2.5e-5 m), peak force 0.4 %
    np.testing.assert_allclose(mj.points[0], ref.points[0], atol=2e-3)
    np.testing.assert_allclose(mj.trajectory.force.max(), ref.trajectory.force.max(), rtol=1e-2)


@pytest.mark.parametrize("obstacle", ["contact", "limit", "spring", "mujoco-default"])
@pytest.mark.parametrize("integrator", ["Euler", "implicitfast", "RK4"])
def test_variants_step_without_warnings(obstacle, integrator):
    model = build_model(
        quarter_car(quarter_car_params(**BUMP)), ModelOptions(obstacle=obstacle, integrator=integrator)
    )
    data = mujoco.MjData(model)
    data.qvel[:] = [1.0, -1.0]  # drive the suspension into the stop
    for _ in range(round(1.0 / model.opt.timestep)):
        data.ctrl[model.actuator("base_spring_z1").id] = np.sin(25.0 * data.time)
        mujoco.mj_step(model, data)
    assert not data.warning.number.any()
    assert np.isfinite(data.qpos).all()


# -- CLI -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, field",
    [
        (["--speed", "-20"], "speed"),
        (["--speed", "0"], "speed"),
        (["--speed", "20", "--param", "L=0"], "L"),
        (["--speed", "20", "--param", "clearance=-0.01"], "clearance"),
        (["--speed", "20", "--param", "b_rebound=-1"], "b_rebound"),
        (["--speed", "20", "--param", "B=0.03"], "B"),
        (["--speed", "20", "--obstacle-force", "literal"], "obstacle-force"),
    ],
)
def test_bad_input_is_one_line_naming_the_field(capsys, argv, field):
    code = main(["simulate", "--system", "quarter-car", *argv])
    _, err = capsys.readouterr()
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("vibro: error:")
    assert field in err


def test_speed_needs_the_quarter_car(capsys):
    assert main(["simulate", "--speed", "20"]) == 2
    assert "speed" in capsys.readouterr().err


def test_json_and_npz_contract(capsys, tmp_path):
    out = tmp_path / "car.npz"
    argv = ["simulate", "--system", "quarter-car", "--engine", "reference", "--speed", "20"]
    argv += ["--transient", "10", "--periods", "3", "--lyapunov", "--lyapunov-time", "5", "--json"]
    code = main([*argv, "--out", str(out), "--param", "a=0.02"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["status"] == "ok"
    assert summary["speed"] == pytest.approx(20.0) and summary["omega"] == pytest.approx(8 * np.pi)
    assert len(summary["poincare"]) == 3 and len(summary["poincare"][0]) == 4
    assert summary["lle"] < 0
    result = load_run(out)
    config = result.config
    assert config.params == quarter_car_params(a=0.02)
    again = simulate(config)
    np.testing.assert_array_equal(again.poincare, result.poincare)


# -- figures -------------------------------------------------------------------------------
def test_figures_are_written(tmp_path):
    from vibro.plots.quarter_car import (
        plot_bump_stop_map,
        plot_lle_vs_speed,
        plot_section_vs_speed,
        speed_sweep,
    )

    params = quarter_car_params(**BUMP)
    sweep = speed_sweep("reference", [10.0, 30.0], params=params, transient=2.0, periods=2, lle_time=1.0)
    assert sweep.points.shape == (2, 2, 4) and np.isfinite(sweep.lle).all()
    assert (sweep.peak_force > 0).any()  # the stop engages at 10 m/s
    paths = [
        plot_section_vs_speed(tmp_path / "fig10.png", [sweep]),
        plot_lle_vs_speed(tmp_path / "lle.png", [sweep]),
        plot_bump_stop_map(
            tmp_path / "map.png",
            sweep.speed,
            np.array([0.0, 0.5]),
            np.stack([sweep.lle, sweep.lle]),
            params=params,
            value_label="clearance / a",
            orbit_period=np.array([[1, 2], [0, 1]]),
        ),
    ]
    assert all(p.stat().st_size > 10_000 for p in paths)
