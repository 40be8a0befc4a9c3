"""Every MJCF file and obstacle variant compiles, steps 1 s and raises no MuJoCo warning."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from vibro.errors import VibroError
from vibro.models import MJCF_DIR, OBSTACLES, ModelOptions, load_spec
from vibro.params import VibroImpactParams
from vibro.systems import VibroImpact
from vibro.systems.vibro_impact import REQUIRED_NAMES

MJCF_FILES = sorted(MJCF_DIR.glob("*.xml"))


def step_one_second(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qvel[: model.nv] = 0.5  # drive the impactor into the wall
    for _ in range(round(1.0 / model.opt.timestep)):
        data.ctrl[:] = np.sin(4.0 * data.time)
        mujoco.mj_step(model, data)
    return data


@pytest.mark.parametrize("path", MJCF_FILES, ids=lambda p: p.name)
def test_mjcf_file_steps_without_warnings(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    data = step_one_second(model)
    assert not data.warning.number.any(), data.warning.number
    assert np.isfinite(data.qpos).all()


def test_mjcf_files_exist():
    names = {p.name for p in MJCF_FILES}
    assert {"vibro_impact.xml", "scene.xml"} <= names


@pytest.mark.parametrize("obstacle", OBSTACLES)
@pytest.mark.parametrize("integrator", ["Euler", "implicitfast", "RK4"])
def test_variants_step_without_warnings(obstacle, integrator):
    model = VibroImpact().build_model(ModelOptions(obstacle=obstacle, integrator=integrator))
    data = step_one_second(model)
    assert not data.warning.number.any()


def test_overrides_reach_the_compiled_model():
    p = VibroImpactParams(
        m1=80, m2=40, c1=20000, c2=3000, b1=100, b2=5, a1=10, a2=50, B=0.02, stiffness_factor=100
    )
    m = VibroImpact(p).build_model(ModelOptions(timestep=2e-4, integrator="RK4"))
    assert m.body("m1").mass[0] == 80 and m.body("m2").mass[0] == 40
    assert m.jnt_stiffness[m.joint("x1").id] == 20000
    assert m.dof_damping[m.joint("x1").dofadr[0]] == 100
    assert m.tendon_stiffness[m.tendon("coupling").id] == 3000
    assert m.tendon_damping[m.tendon("coupling").id] == 5
    assert m.actuator_gear[:, 0].tolist() == [10, 50]
    assert m.geom_solref[m.geom("wall").id].tolist() == [-100 * 20000 / 40, 0]
    assert m.opt.timestep == 2e-4 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    # the contact starts exactly at x2 = B
    d = mujoco.MjData(m)
    for x2, ncon in ((0.02 - 1e-6, 0), (0.02 + 1e-6, 1)):
        d.qpos[1] = x2
        mujoco.mj_forward(m, d)
        assert d.ncon == ncon


def test_limit_and_spring_match_contact_force():
    p = VibroImpactParams()
    forces = {}
    for obstacle in ("contact", "limit", "spring"):
        m = VibroImpact(p).build_model(ModelOptions(obstacle=obstacle))
        d = mujoco.MjData(m)
        d.qpos[1], d.qvel[1] = p.B + 1e-3, 0.3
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
        load_spec(incomplete, REQUIRED_NAMES)
    with pytest.raises(VibroError, match="no such file"):
        load_spec(tmp_path / "missing.xml")
