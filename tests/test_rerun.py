"""Rerun replay: the .rrd read back against the simulation arrays, a headless screenshot, bad input."""

import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from conftest import temporal
from rerun.chunk import RrdReader

from vibro.cli.main import main
from vibro.dynamics.simulate import load_run
from vibro.viz.rerun import REPLAY_RATE, replay_indices, scene_geometry

OMEGA, TRANSIENT, PERIODS = 4.64, 10.0, 3  # impacts every period: about 4 s of replay


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    """`vibro replay` of both engines: the .rrd, the saved runs (engine -> (config, arrays)), the chunks."""
    rr.set_strict_mode(True)  # a rerun logging mistake raises instead of warning
    tmp = tmp_path_factory.mktemp("replay")
    rrd = tmp / "replay.rrd"
    argv = ["replay", "--omega", str(OMEGA), "--transient", str(TRANSIENT), "--periods", str(PERIODS)]
    assert main([*argv, "--rrd", str(rrd), "--out-dir", str(tmp / "runs")]) == 0
    runs = {engine: load_run(tmp / "runs" / f"{engine}.npz") for engine in ("mujoco", "reference")}
    return rrd, runs, RrdReader(rrd).stream().to_chunks()


def scalars(chunks, path: str) -> tuple[np.ndarray, np.ndarray]:
    t, rows = temporal(chunks, path, "Scalars:scalars")
    return t, np.array([row[0] for row in rows])


def test_entity_paths_and_blueprint(replay):
    rrd, _, chunks = replay
    paths = {c.entity_path for c in chunks}
    for run in ("mujoco", "reference"):
        for leaf in (
            "scene/x1",
            "scene/x2",
            "scene/x2/obstacle_impactor",
            "scene/obstacle_wall",
            "scene/ground/x1",
            "scene/springs/x1_ground",
            "scene/springs/x1_x2",
            "scene/contact",
            "series/x1",
            "series/x1_dot",
            "series/x2",
            "series/x2_dot",
            "series/force",
            "impacts",
            "poincare/points",
            "poincare/attractor",
        ):
            assert f"/{run}/{leaf}" in paths
    assert {"/section/frame/box", "/section/frame/labels"} <= paths
    reader = RrdReader(rrd)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1


@pytest.mark.parametrize("engine", ["mujoco", "reference"])
def test_series_are_the_simulation_decimated_to_the_replay_rate(replay, engine):
    _, runs, chunks = replay
    a = runs[engine]
    idx = replay_indices(a.t, a.force)
    t, x2 = scalars(chunks, f"/{engine}/series/x2")
    # every 10 ms, plus every sample within one sample of a contact
    duration = a.t[-1] - a.t[0]
    contact = int((a.force > 0).sum())
    assert contact > 0
    assert duration * REPLAY_RATE < len(t) <= duration * REPLAY_RATE + 3 * contact + 2
    assert len(t) == len(idx)
    np.testing.assert_allclose(t, a.t[idx], atol=1e-9)
    np.testing.assert_array_equal(x2, a.trajectory[idx, 2])
    for j, name in enumerate(("x1", "x1_dot", "x2", "x2_dot")):
        np.testing.assert_array_equal(scalars(chunks, f"/{engine}/series/{name}")[1], a.trajectory[idx, j])
    _, force = scalars(chunks, f"/{engine}/series/force")
    # all contact samples are kept, so the replayed force has the full-resolution peak
    assert force.max() == a.force.max() > 1e3
    assert (force > 0).sum() == contact


@pytest.mark.parametrize("engine", ["mujoco", "reference"])
def test_poses_follow_the_displacements(replay, engine):
    _, runs, chunks = replay
    a = runs[engine]
    config = a.config
    idx = replay_indices(a.t, a.force)
    x1, x2 = a.trajectory[idx, 0], a.trajectory[idx, 2]
    # the drawing axis is x; each mass at its body's position in the model, plus its coordinate
    scene = scene_geometry(config.make_system())
    assert scene.coordinates == ("x1", "x2") and scene.axis.tolist() == [1.0, 0.0, 0.0]
    m1_origin, m2_origin = scene.origins[:, 0]
    _, m2 = temporal(chunks, f"/{engine}/scene/x2", "Transform3D:translation")
    np.testing.assert_allclose(np.array(m2)[:, 0, 0], m2_origin + x2, atol=1e-6)
    _, m1 = temporal(chunks, f"/{engine}/scene/x1", "Transform3D:translation")
    np.testing.assert_allclose(np.array(m1)[:, 0, 0], m1_origin + x1, atol=1e-6)
    # the springs span their attachments: the ground anchor's face and the boxes' faces
    shapes = {shape.path: shape for shape in scene.shapes}
    m1_half, m2_half = shapes["x1"].half[0], shapes["x2"].half[0]
    ground_x = shapes["ground/x1"].center[0] + shapes["ground/x1"].half[0]
    _, c1 = temporal(chunks, f"/{engine}/scene/springs/x1_ground", "Transform3D:scale")
    np.testing.assert_allclose(np.array(c1)[:, 0, 0], m1_origin + x1 - m1_half - ground_x, atol=1e-6)
    _, c2 = temporal(chunks, f"/{engine}/scene/springs/x1_x2", "Transform3D:scale")
    np.testing.assert_allclose(
        np.array(c2)[:, 0, 0], m2_origin + x2 - m2_half - (m1_origin + x1 + m1_half), atol=1e-6
    )


@pytest.mark.parametrize("engine", ["mujoco", "reference"])
def test_impacts_and_section_points(replay, engine):
    _, runs, chunks = replay
    a = runs[engine]
    config = a.config
    contact = a.force > 0
    starts = np.flatnonzero(contact & ~np.r_[False, contact[:-1]])
    ends = np.flatnonzero(contact & ~np.r_[contact[1:], False])
    peaks = [a.force[s : e + 1].max() for s, e in zip(starts, ends, strict=True)]
    assert len(peaks) >= PERIODS  # about one impact per period or more at omega = 4.64
    t, peak = scalars(chunks, f"/{engine}/impacts")
    np.testing.assert_array_equal(peak, peaks)
    assert np.all((t >= a.t[starts] - 1e-9) & (t <= a.t[ends] + 1e-9))
    # the 3D contact marker: on at each impact start, off again
    t_flash, flash = temporal(chunks, f"/{engine}/scene/contact", "Points3D:positions")
    np.testing.assert_allclose(t_flash[::2], a.t[starts], atol=1e-9)
    assert [len(row) for row in flash] == [1, 0] * len(starts)
    # section points: one per period at the section times, drawn with x2' upwards (the 2D view's y is down)
    t_sec, points = temporal(chunks, f"/{engine}/poincare/points", "Points2D:positions")
    assert len(t_sec) == PERIODS == config.periods
    np.testing.assert_allclose(t_sec, a.section_t, atol=1e-9)
    uv = np.array(points)[:, 0]
    slope_u = np.polyfit(a.poincare[:, 2], uv[:, 0], 1)[0]
    slope_v = np.polyfit(a.poincare[:, 3], uv[:, 1], 1)[0]
    assert slope_u > 0 and slope_v < 0


def test_both_runs_line_up_on_sim_time(replay):
    _, runs, chunks = replay
    t_mj, _ = scalars(chunks, "/mujoco/series/x2")
    t_ref, _ = scalars(chunks, "/reference/series/x2")
    assert t_mj[0] == t_ref[0] and t_mj[-1] == t_ref[-1]
    np.testing.assert_allclose(runs["mujoco"].section_t, runs["reference"].section_t, atol=1e-9)
    # the 100 Hz grid is common to both
    grid = np.intersect1d(np.round(t_mj, 6), np.round(t_ref, 6))
    assert len(grid) >= (t_mj[-1] - t_mj[0]) * REPLAY_RATE


def test_bifurcation_diagram(tmp_path):
    from vibro.viz.rerun import write_bifurcation

    omega = np.array([1.0, 2.0, 3.0, 4.0])
    poincare = np.zeros((4, 3, 4))
    poincare[:, :, 2] = [[0.01, 0.01, 0.01], [0.02, 0.02, 0.02], [0.01, 0.02, 0.03], [np.nan] * 3]
    status = np.array(["ok", "ok", "ok", "diverged"])
    path = tmp_path / "sweep.rrd"
    write_bifurcation(path, omega, poincare, status, prefix="sweep")
    static = {c.entity_path: c.to_record_batch() for c in RrdReader(path).stream().to_chunks() if c.is_static}
    points = np.array(static["/sweep/points"].column("Points2D:positions").to_pylist()[0])
    failed = np.array(static["/sweep/failed"].column("Points2D:positions").to_pylist()[0])
    assert points.shape == (9, 2) and failed.shape == (1, 2)
    # omega to the right, x2 upwards; the failed run sits on the lower edge at its omega
    assert np.all(np.diff(points[::3, 0]) > 0)
    assert points[6, 1] > points[7, 1] > points[8, 1]
    assert failed[0, 0] > points[-1, 0] and failed[0, 1] > points[:, 1].max()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _vulkan_driver() -> bool:
    return any(any(Path(d).glob("*.json")) for d in ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d"))


@pytest.mark.skipif(not _vulkan_driver(), reason="no Vulkan driver: apt-get install mesa-vulkan-drivers")
def test_headless_viewer_screenshot(replay, tmp_path):
    from PIL import Image
    from rerun import Viewer

    rrd, runs, _ = replay
    shot = tmp_path / "replay.png"
    with Viewer.spawn(
        headless=True,
        port=_free_port(),
        hide_welcome_screen=True,
        executable_path=str(Path(sys.executable).with_name("rerun")),
    ) as viewer:
        viewer.open(str(rrd))
        deadline = time.monotonic() + 30
        while (state := viewer.get_state()).loading and time.monotonic() < deadline:
            time.sleep(0.2)
        # at the last section point: all section points drawn, the cursor on the plots
        t_end = float(runs["mujoco"].section_t[-1])
        viewer.set_time("sim_time", duration=t_end, play_state="paused")
        # the plots animate to their new bounds: wait for two equal frames
        frames = [viewer.take_screenshot()]
        while len(frames) < 20 and (len(frames) < 2 or frames[-1] != frames[-2]):
            time.sleep(0.2)
            frames.append(viewer.take_screenshot())
        shot.write_bytes(frames[-1])
        state = viewer.get_state()
    views = {v.name: v for v in state.views}
    assert {"MuJoCo contact", "reference offset", "x2 (m)", "obstacle force (N)"} <= set(views)
    assert sum(v.view_class == "3D" for v in views.values()) == 2
    assert all(not v.reports for v in views.values()), [v.reports for v in views.values()]

    image = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    h, w, _ = image.shape
    assert (h, w) == (1080, 1920)
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    blue_box = (b > r + 80) & (b > g + 40)  # m1
    red_box = (r > g + 80) & (r > b + 80)  # m2
    orange = (r > 200) & (g > 90) & (g < 170) & (b < 80)  # the reference's series
    top = slice(0, int(0.35 * h))
    for half in (slice(0, w // 2), slice(w // 2, w)):  # both 3D views show both masses
        assert blue_box[top, half].sum() > 1000 and red_box[top, half].sum() > 500
    bottom = slice(int(0.45 * h), h)
    assert orange[bottom].sum() > 500 and blue_box[bottom].sum() > 100
    # not blank: many colours, and no single colour covers most of the picture
    colours, counts = np.unique(image.reshape(-1, 3) // 16, axis=0, return_counts=True)
    assert len(colours) > 50 and counts.max() < 0.9 * h * w


# bad input: one line, non-zero exit, results still saved


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


SHORT = ["--omega", "4.64", "--transient", "1", "--periods", "1"]


def test_an_unwritable_rrd_is_refused_before_the_run(capsys, tmp_path):
    # since 0.2.0 every output is checked before any work (a failure while writing, such as
    # rerun missing, still names the saved npz: test_rerun_not_installed)
    out = tmp_path / "run.npz"
    code, stdout, err = run_cli(
        capsys, "simulate", *SHORT, "--out", str(out), "--rrd", str(tmp_path / "missing" / "x.rrd")
    )
    assert code == 2 and err.count("\n") == 1 and err.startswith("vibro: error: rrd:")
    assert "missing" in err and stdout == "" and not out.exists()


def test_rrd_that_is_a_directory(capsys, tmp_path):
    code, _, err = run_cli(capsys, "replay", *SHORT, "--rrd", str(tmp_path))
    assert code == 2 and err.count("\n") == 1 and "rrd" in err and "folder" in err


@pytest.mark.parametrize("engines", ["mujoco,bullet", "mujoco,mujoco", ""])
def test_bad_engines(capsys, tmp_path, engines):
    code, out, err = run_cli(capsys, "replay", *SHORT, "--engines", engines, "--rrd", str(tmp_path / "x.rrd"))
    assert code == 2 and err.count("\n") == 1 and "engines" in err
    assert out == "" and not (tmp_path / "x.rrd").exists()  # nothing was simulated


def test_rerun_not_installed(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun raises ImportError
    code, _, err = run_cli(
        capsys, "replay", *SHORT, "--rrd", str(tmp_path / "x.rrd"), "--out-dir", str(tmp_path)
    )
    assert code == 2 and err.count("\n") == 1 and "rerun-sdk" in err
    assert load_run(tmp_path / "reference.npz").config.engine == "reference"
    assert not (tmp_path / "x.rrd").exists()


def test_no_display_needs_an_rrd(capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    for extra in ([], ["--spawn"]):
        code, out, err = run_cli(capsys, "replay", *SHORT, *extra)
        assert code == 2 and err.count("\n") == 1 and "display" in err and out == ""


def test_simulate_rrd_single_run(capsys, tmp_path):
    rrd = tmp_path / "run.rrd"
    code, out, _ = run_cli(capsys, "simulate", "--engine", "reference", *SHORT, "--rrd", str(rrd))
    assert code == 0 and f"wrote {rrd}" in out
    paths = {c.entity_path for c in RrdReader(rrd).stream().to_chunks()}
    assert "/reference/series/x2" in paths and not any(p.startswith("/mujoco") for p in paths)


def test_import_vibro_does_not_import_rerun():
    modules = "vibro, vibro.cli.main, vibro.dynamics.simulate, vibro.viz.rerun"
    code = f"import sys, {modules}; print('rerun' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "False"


def test_quarter_car_run_has_series_and_its_scene(capsys, tmp_path):
    # every system's scene is drawn from its MuJoCo model now (tests/test_rerun_scene.py)
    rrd = tmp_path / "car.rrd"
    argv = ["simulate", "--system", "quarter-car", "--speed", "20", "--transient", "1", "--periods", "2"]
    code, _, _ = run_cli(capsys, *argv, "--rrd", str(rrd))
    assert code == 0
    chunks = RrdReader(rrd).stream().to_chunks()
    assert {"/mujoco/scene/z1", "/mujoco/scene/z2"} <= {c.entity_path for c in chunks}
    t, z2 = scalars(chunks, "/mujoco/series/z2")
    assert len(t) > 0 and np.all(np.abs(z2) < 0.1)
    assert len(temporal(chunks, "/mujoco/poincare/points", "Points2D:positions")[0]) == 2
