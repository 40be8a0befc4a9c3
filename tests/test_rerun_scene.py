"""The Rerun 3D scene drawn from each system's MuJoCo model: the .rrd read back against the model.

Three short exact-engine runs: the vibro-impact oscillator, the quarter car with a bump stop, and a
3-DOF chain from a system file (a stop on x3 against a wall, a relative stop between x1 and x2).
"""

import mujoco
import numpy as np
import pytest
import rerun as rr
from conftest import temporal
from rerun.chunk import RrdReader

from vibro.dynamics.simulate import RunConfig, simulate
from vibro.engines.mujoco.mjcf import build_model
from vibro.engines.mujoco.options import ModelOptions
from vibro.systems.registry import load_system
from vibro.viz.rerun import replay_indices, scene_geometry, write_runs

CHAIN = """
name = "chain3"
plotted = "x3"
axis = "x"
[parameters]
k = 4000.0
[[mass]]
name = "x1"
mass = 10.0
[[mass]]
name = "x2"
mass = 10.0
[[mass]]
name = "x3"
mass = 5.0
[[spring]]
between = ["x1", "ground"]
stiffness = "k"
[[spring]]
between = ["x2", "x1"]
stiffness = "0.75 * k"
[[spring]]
between = ["x3", "x2"]
stiffness = "0.5 * k"
[[damper]]
between = ["x1", "ground"]
damping = 40.0
[[force]]
on = "x3"
amplitude = 60.0
[[stop]]
name = "wall"
on = "x3"
gap = 0.01
stiffness = "100 * k"
[[stop]]
name = "bump"
between = ["x1", "x2"]
gap = 0.004
stiffness = "100 * k"
"""

CASES = ("vibro-impact", "quarter-car", "chain3")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """case -> (result, model, chunks of its .rrd): each run logged alone by ``write_runs``."""
    rr.set_strict_mode(True)  # a rerun logging mistake raises instead of warning
    tmp = tmp_path_factory.mktemp("scene")
    (tmp / "chain3.toml").write_text(CHAIN)
    car = load_system("quarter-car").parameters.replace(bump_stiffness=2.4e6, clearance=0.005)
    configs = {
        "vibro-impact": dict(system="vibro-impact", omega=4.64),
        "quarter-car": dict(system="quarter-car", params=car, omega=25.1),
        "chain3": dict(system=str(tmp / "chain3.toml"), omega=12.0),
    }
    out = {}
    for case, kw in configs.items():
        result = simulate(RunConfig(engine="reference", transient=1.0, periods=2, sample_dt=2e-3, **kw))
        assert not result.failed and (result.force > 0).any()
        write_runs({"run": result}, tmp / f"{case}.rrd")
        model = build_model(result.config.make_system(), ModelOptions())
        out[case] = result, model, RrdReader(tmp / f"{case}.rrd").stream().to_chunks()
    return out


def static(chunks, path: str, component: str):
    """The first row of the static ``component`` logged on ``path``."""
    for chunk in chunks:
        if chunk.entity_path == path and chunk.is_static:
            batch = chunk.to_record_batch()
            if component in batch.schema.names:
                return batch.column(component).to_pylist()[0]
    raise KeyError(f"{path} {component}")


def axis_of(model) -> np.ndarray:
    return model.jnt_axis[0]


def logged_q(result) -> np.ndarray:
    """(m, N) the coordinates at the logged samples."""
    return result.trajectory[replay_indices(result.t, result.force), 0::2]


@pytest.mark.parametrize("case", CASES)
def test_one_entity_per_mass_stop_geom_and_spring(runs, case):
    result, model, chunks = runs[case]
    system = result.config.make_system()
    paths = {
        c.entity_path.removeprefix("/run/scene/") for c in chunks if c.entity_path.startswith("/run/scene/")
    }
    coordinates = system.coordinates
    expected = set(coordinates) | {"contact"}
    for stop in system.stops:
        if stop.single is not None:
            expected |= {f"{coordinates[stop.single]}/{stop.name}_impactor", f"{stop.name}_wall"}
        else:
            (a, _), (b, _) = sorted(stop.link.ends, key=lambda end: -end[1])
            expected |= {f"{coordinates[a]}/{stop.name}_pad", f"{coordinates[b]}/{stop.name}_bumper"}
    grounded = [model.joint(j).name for j in range(model.njnt) if model.jnt_stiffness[j] > 0]
    expected |= {f"ground/{c}" for c in grounded} | {f"springs/{c}_ground" for c in grounded}
    expected |= {f"springs/{model.tendon(t).name}" for t in range(model.ntendon) if model.tendon_stiffness[t]}
    assert paths == expected
    assert len(system.stops) == (2 if case == "chain3" else 1)
    assert len(grounded) == 1 and len([p for p in paths if p.startswith("springs/")]) == len(coordinates)


@pytest.mark.parametrize("case", CASES)
def test_shapes_are_the_model_geoms(runs, case):
    result, model, chunks = runs[case]
    system = result.config.make_system()
    for stop in system.stops:  # a wall: a thin box behind the plane, its face on it
        if stop.single is not None:
            wall = model.geom(f"{stop.name}_wall")
            center = np.array(static(chunks, f"/run/scene/{wall.name}", "Boxes3D:centers")[0])
            half = np.array(static(chunks, f"/run/scene/{wall.name}", "Boxes3D:half_sizes")[0])
            toward_mass = -stop.link.ends[0][1] * axis_of(model)
            np.testing.assert_allclose(center + half * toward_mass, model.body(wall.bodyid[0]).pos, atol=1e-6)
            assert sorted(half) == pytest.approx([scene_geometry(system).unit, *wall.size[:2]])
    for g in range(model.ngeom):
        name, body = model.geom(g).name, model.body(model.geom_bodyid[g]).name
        size, rgba = model.geom_size[g], np.round(255 * model.geom_rgba[g]).astype(int)
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        path = f"/run/scene/{name}" if name == body else f"/run/scene/{body}/{name}"
        kind = "Ellipsoids3D" if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE else "Boxes3D"
        half = static(chunks, path, f"{kind}:half_sizes")[0]
        np.testing.assert_allclose(half, size if kind == "Boxes3D" else [size[0]] * 3, rtol=1e-6)
        np.testing.assert_allclose(static(chunks, path, f"{kind}:centers")[0], model.geom_pos[g], atol=1e-6)
        color = static(chunks, path, f"{kind}:colors")[0]
        assert [(color >> s) & 255 for s in (24, 16, 8, 0)] == list(rgba)  # 0xRRGGBBAA


@pytest.mark.parametrize("case", CASES)
def test_masses_move_by_their_coordinates(runs, case):
    result, model, chunks = runs[case]
    q = logged_q(result)
    for i, name in enumerate(result.config.make_system().coordinates):
        t, rows = temporal(chunks, f"/run/scene/{name}", "Transform3D:translation")
        np.testing.assert_allclose(t, result.t[replay_indices(result.t, result.force)], atol=1e-9)
        expected = model.body(name).pos + q[:, i, None] * axis_of(model)
        np.testing.assert_allclose(np.array(rows)[:, 0], expected, atol=1e-6)
    # the same arrays from the helper
    scene = scene_geometry(result.config.make_system())
    np.testing.assert_allclose(
        scene.translations(q),
        np.array([model.body(c).pos for c in scene.coordinates]) + q[..., None] * axis_of(model),
    )


@pytest.mark.parametrize("case", CASES)
def test_springs_span_their_attachments(runs, case):
    result, model, chunks = runs[case]
    axis, q = axis_of(model), logged_q(result)
    scene = scene_geometry(result.config.make_system())
    half = {c: model.geom(c).size @ np.abs(axis) for c in scene.coordinates}  # the boxes along the axis
    along = int(np.argmax(axis))

    def span(name):
        _, start = temporal(chunks, f"/run/scene/springs/{name}", "Transform3D:translation")
        _, scale = temporal(chunks, f"/run/scene/springs/{name}", "Transform3D:scale")
        start, scale = np.array(start)[:, 0], np.array(scale)[:, 0]
        return start @ axis, start @ axis + scale[:, along]

    for t in np.flatnonzero(model.tendon_stiffness > 0):  # from the lower mass's face to the other's
        a, b = (model.joint(j).name for j in model.wrap_objid[model.tendon_adr[t] : model.tendon_adr[t] + 2])
        i, k = (scene.coordinates.index(c) for c in (a, b))
        lo, hi = span(model.tendon(t).name)
        np.testing.assert_allclose(lo, model.body(a).pos @ axis + q[:, i] + half[a], atol=1e-6)
        np.testing.assert_allclose(hi, model.body(b).pos @ axis + q[:, k] - half[b], atol=1e-6)
    for j in np.flatnonzero(model.jnt_stiffness > 0):  # from the static anchor to the mass's face
        name = model.joint(j).name
        lo, hi = span(f"{name}_ground")
        center = np.array(static(chunks, f"/run/scene/ground/{name}", "Boxes3D:centers")[0])
        extent = np.array(static(chunks, f"/run/scene/ground/{name}", "Boxes3D:half_sizes")[0])
        np.testing.assert_allclose(lo, (center + extent) @ axis, atol=1e-6)  # the anchor's face
        face = model.body(name).pos @ axis + q[:, scene.coordinates.index(name)] - half[name]
        np.testing.assert_allclose(hi, face, atol=1e-6)
        assert np.all(hi > lo)


@pytest.mark.parametrize("case", CASES)
def test_contact_flash_at_the_engaged_stop(runs, case):
    result, model, chunks = runs[case]
    system = result.config.make_system()
    axis = axis_of(model)
    contact = result.force > 0
    starts = np.flatnonzero(contact & ~np.r_[False, contact[:-1]])
    t, rows = temporal(chunks, "/run/scene/contact", "Points3D:positions")
    assert [len(row) for row in rows] == [1, 0] * len(starts)
    np.testing.assert_allclose(t[::2], result.t[starts], atol=1e-9)
    points = np.array([row[0] for row in rows[::2]])
    q = result.trajectory[starts, 0::2]
    touched = set()
    for point, state in zip(points, q, strict=True):
        d = np.array([state @ stop.link.positions(len(state)) - stop.gap for stop in system.stops])
        stop = system.stops[int(np.argmax(d))]
        touched.add(stop.name)
        if stop.single is not None:  # on the wall's plane
            np.testing.assert_allclose(point, model.body(f"{stop.name}_wall").pos, atol=1e-6)
        else:  # on the pad's face, as far as the sample is past the contact
            pad = model.geom(f"{stop.name}_pad")
            a = model.body(pad.bodyid[0])
            face = (
                a.pos @ axis
                + pad.pos @ axis
                + pad.size @ np.abs(axis)
                + state[system.coordinates.index(a.name)]
            )
            assert point @ axis - face == pytest.approx(-d.max(), abs=1e-6)  # float32
    assert touched == {stop.name for stop in system.stops}  # chain3: both stops


@pytest.mark.parametrize("case", CASES)
def test_eye_frames_the_whole_model(runs, case):
    result, _, _ = runs[case]
    scene = scene_geometry(result.config.make_system())
    position, target = (np.array(v) for v in scene.eye())
    lo, hi = scene.bounds()
    np.testing.assert_allclose(target, (lo + hi) / 2)
    assert position[1] < lo[1] and position[2] > target[2]  # in front (-y), a little above
    forward = (target - position) / np.linalg.norm(target - position)
    corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(3, -1).T
    rays = (corners - position) / np.linalg.norm(corners - position, axis=1, keepdims=True)
    angles = np.degrees(np.arccos(rays @ forward))
    assert angles.max() < 35 and angles.max() > 15  # inside the view, not lost in it
    # the distance scales with the model's size
    assert np.linalg.norm(position - target) == pytest.approx(np.linalg.norm(hi - lo), rel=0.3)


def test_a_system_without_stops_has_a_scene():
    from vibro.systems.oscillator import ImpactOscillator

    scene = scene_geometry(ImpactOscillator(load_system("quarter-car")))  # bump_stiffness = 0: no stop
    assert [s.path for s in scene.shapes] == ["z1", "z2", "ground/z1"]
    assert [s.name for s in scene.springs] == ["z1_ground", "z1_z2"]
    assert scene.contact_points(np.zeros((3, 2))).shape == (3, 3)


def test_springs_that_would_cross_a_mass_go_beside_the_chain(tmp_path):
    from vibro.systems.oscillator import ImpactOscillator

    extra = '[[spring]]\nbetween = ["x3", "ground"]\nstiffness = 1.0\n'
    extra += '[[spring]]\nbetween = ["x1", "x3"]\nstiffness = 1.0\n'
    (tmp_path / "crossed.toml").write_text(CHAIN + extra)
    scene = scene_geometry(ImpactOscillator(load_system(tmp_path / "crossed.toml")))
    springs = {s.name: s for s in scene.springs}
    q = np.zeros((1, 3))
    line = scene.origins[0] @ scene.lateral  # the chain's line, across the axis
    for name, beside in (("x1_ground", False), ("x1_x2", False), ("x3_ground", True), ("x1_x3", True)):
        ends = [scene.world(mass, point, q)[0] for mass, point in springs[name].ends]
        assert all((end @ scene.lateral < line - scene.unit) == beside for end in ends), name
    anchor = springs["x3_ground"].ends[0][1] @ scene.axis  # between x2 and x3
    assert scene.origins[1] @ scene.axis < anchor < scene.origins[2] @ scene.axis
