"""Every shipped system's generated model, in every obstacle variant, compiles, steps 1 s and
raises no MuJoCo warning."""

from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import quarter_car, quarter_car_params, vibro_impact

from vibro.engines.mujoco.mjcf import build_model, forcing_actuators, required_names, system_stepping
from vibro.engines.mujoco.options import OBSTACLES, ModelOptions, load_spec
from vibro.errors import VibroError
from vibro.systems.oscillator import ImpactOscillator
from vibro.systems.registry import SYSTEM_FILES, load_system


def step_one_second(model: mujoco.MjModel, system: ImpactOscillator | None = None) -> mujoco.MjData:
    """Step 1 s under sin(4t) forcing, the stops' masses driven into them; with ``system``, its
    forcing actuators only are driven (its dampers are velocity actuators at control 0)."""
    data = mujoco.MjData(model)
    data.qvel[: model.nv] = 0.5  # drive the impactor into the wall
    forcing = slice(None)
    if system is not None:
        for stop in system.stops:
            for i, sign in stop.link.ends:
                data.qvel[i] = 0.5 * sign
        forcing = [model.actuator(name).id for name, _, _ in forcing_actuators(system)]
    for _ in range(round(1.0 / model.opt.timestep)):
        data.ctrl[forcing] = np.sin(4.0 * data.time)
        mujoco.mj_step(model, data)
    return data


def shipped_systems() -> list[tuple[str, ImpactOscillator]]:
    """Every shipped system with its file's parameters; the quarter car also with a bump stop."""
    out = [(name, ImpactOscillator(load_system(name))) for name in SYSTEM_FILES]
    out.append(
        ("quarter-car-bump-stop", quarter_car(quarter_car_params(bump_stiffness=2.4e6, clearance=0.005)))
    )
    return out


SHIPPED = shipped_systems()


@pytest.mark.parametrize("obstacle", OBSTACLES)
@pytest.mark.parametrize("system", [s for _, s in SHIPPED], ids=[name for name, _ in SHIPPED])
def test_shipped_system_model_steps_without_warnings(system, obstacle):
    model = build_model(system, ModelOptions(obstacle=obstacle, timestep=system_stepping(system)[0]))
    data = step_one_second(model, system)
    assert not data.warning.number.any(), data.warning.number
    assert np.isfinite(data.qpos).all()


def test_shipped_stops_engage_in_the_one_second_run():
    # the run above reaches every stop of every shipped system that has one
    for name, system in SHIPPED:
        if not system.stops:
            continue
        model = build_model(system, ModelOptions(obstacle="limit", timestep=system_stepping(system)[0]))
        data = mujoco.MjData(model)
        for stop in system.stops:
            for i, sign in stop.link.ends:
                data.qvel[i] = 0.5 * sign
        deepest = np.inf
        for _ in range(round(1.0 / model.opt.timestep)):
            mujoco.mj_step(model, data)
            state = np.stack([data.qpos, data.qvel], axis=1).ravel()
            deepest = min(deepest, float(system.impact_gap(state)))
        assert deepest < 0, name


@pytest.mark.parametrize("obstacle", OBSTACLES)
@pytest.mark.parametrize("integrator", ["Euler", "implicitfast", "RK4"])
def test_variants_step_without_warnings(obstacle, integrator):
    model = build_model(vibro_impact(), ModelOptions(obstacle=obstacle, timestep=1e-4, integrator=integrator))
    data = step_one_second(model)
    assert not data.warning.number.any()


def test_overrides_reach_the_compiled_model(paper):
    p = paper.replace(
        m1=80, m2=40, c1=20000, c2=3000, b1=100, b2=5, a1=10, a2=50, B=0.02, stiffness_factor=100
    )
    m = build_model(vibro_impact(p), ModelOptions(timestep=2e-4, integrator="RK4"))
    assert m.body("x1").mass[0] == 80 and m.body("x2").mass[0] == 40
    assert m.jnt_stiffness[m.joint("x1").id] == 20000
    assert m.dof_damping[m.joint("x1").dofadr[0]] == 100
    assert m.tendon_stiffness[m.tendon("x1_x2").id] == 3000
    assert m.tendon_damping[m.tendon("x1_x2").id] == 5
    assert m.actuator_gear[:, 0].tolist() == [10, 50]
    assert m.geom_solref[m.geom("obstacle_wall").id].tolist() == [-100 * 20000 / 40, 0]
    assert m.opt.timestep == 2e-4 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    # the contact starts exactly at x2 = B
    d = mujoco.MjData(m)
    for x2, ncon in ((0.02 - 1e-6, 0), (0.02 + 1e-6, 1)):
        d.qpos[1] = x2
        mujoco.mj_forward(m, d)
        assert d.ncon == ncon


def test_limit_and_spring_match_contact_force(paper):
    forces = {}
    for obstacle in ("contact", "limit", "spring"):
        m = build_model(vibro_impact(paper), ModelOptions(obstacle=obstacle, timestep=1e-4))
        d = mujoco.MjData(m)
        d.qpos[1], d.qvel[1] = paper["B"] + 1e-3, 0.3
        mujoco.mj_forward(m, d)
        forces[obstacle] = d.qacc[1]
    assert forces["limit"] == pytest.approx(forces["contact"], rel=1e-9)
    assert forces["spring"] == pytest.approx(forces["contact"], rel=1e-3)


def test_malformed_and_incomplete_mjcf(tmp_path: Path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(VibroError, match="malformed MJCF"):
        load_spec(bad)
    incomplete = tmp_path / "incomplete.xml"
    incomplete.write_text(
        "<mujoco><worldbody><body><joint name='x1' type='slide'/>"
        "<geom size='0.1'/></body></worldbody></mujoco>"
    )
    with pytest.raises(VibroError, match="missing joint 'x2'"):
        load_spec(incomplete, required_names(vibro_impact()))
    with pytest.raises(VibroError, match="no such file"):
        load_spec(tmp_path / "missing.xml")
