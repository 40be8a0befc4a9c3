"""Sweeps: ranges, MuJoCo's impact-refined stepping against the reference, early stops,
checkpoints and resume, determinism, and the CLI's bad input."""

import dataclasses
import functools
import importlib
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from vibro.cli.main import main
from vibro.dynamics.simulate import RunConfig
from vibro.errors import VibroError
from vibro.sweeps.classify import category, classify
from vibro.sweeps.config import SweepConfig, parse_range
from vibro.sweeps.result import load_sweep
from vibro.sweeps.run import run_sweep

sweep_module = importlib.import_module("vibro.sweeps.run")

# periodic (1.3, 2.0, 3.64, 6.0) and chaotic (4.64) frequencies of the accurate solution
OMEGA = (1.3, 2.0, 3.64, 4.64, 6.0)


def config(engine="reference", omega=OMEGA, **kw):
    run = RunConfig(
        engine=engine,
        coarse_dt=kw.pop("coarse_dt", None),
        transient=kw.pop("transient", 100.0),
        periods=kw.pop("periods", 24),
    )
    return SweepConfig(run=run, omega=tuple(omega), **{"lyapunov": True, **kw})


def test_parse_range_includes_stop():
    w = parse_range("0.5:7:0.02", name="omega")
    assert w.size == 326 and w[0] == 0.5 and abs(w[-1] - 7.0) < 1e-12
    assert parse_range("1,2.5", name="omega").tolist() == [1.0, 2.5]
    for bad in ("2:1:0.1", "1:2:0", "1:2:-0.1", "a:b:c", "1:nan:0.1"):
        with pytest.raises(VibroError, match="omega"):
            parse_range(bad, name="omega")


@pytest.fixture(scope="module")
def reference():
    return run_sweep(config(lyapunov=True, periods=40, min_points=16, min_time=0), progress=False)


@pytest.fixture(scope="module")
def mujoco():
    return run_sweep(
        config("mujoco", lyapunov=True, periods=40, min_points=16, min_time=0, coarse_dt=2e-3), progress=False
    )


def test_impact_refined_mujoco_matches_reference(reference, mujoco):
    assert (mujoco.status == "ok").all() and (reference.status == "ok").all()
    labels_ref, labels_mj = classify(reference), classify(mujoco)
    assert labels_ref.tolist() == ["period-1", "period-1", "period-1", "chaotic", "period-1"]
    np.testing.assert_array_equal(category(labels_ref), category(labels_mj))
    periodic = labels_ref == "period-1"
    # contract 1e-4 m; Euler at dt = 1e-4 around impacts with RK4 at 2e-3 in free flight
    # measured <= 4e-5 m on these orbits (the error is Euler's, the coarse part adds < 1e-6 m)
    err = np.abs(mujoco.poincare[periodic, 0, 2] - reference.poincare[periodic, 0, 2])
    assert np.all(err < 1e-4), err
    # 14-period LLE averages of stable orbits scatter by ~0.1 1/s (complex Floquet multipliers
    # make the per-period growth oscillate); the sign is robust
    assert (mujoco.lle[periodic] < -0.03).all() and (reference.lle[periodic] < -0.03).all()
    assert mujoco.lle[3] > 0.05 and reference.lle[3] > 0.05


@pytest.mark.slow
def test_impact_refined_lle_of_periodic_orbits_over_long_windows():
    # over 150 periods the estimates settle: measured ref -0.156 / -0.336, MuJoCo -0.138 / -0.345
    cfg = dict(omega=(6.0, 3.64), periods=150, lyapunov=True, early_stop=False)
    ref = run_sweep(config(**cfg), progress=False)
    mj = run_sweep(config("mujoco", coarse_dt=2e-3, **cfg), progress=False)
    np.testing.assert_allclose(mj.lle, ref.lle, atol=0.03)


def test_early_stop_changes_nothing_but_the_cost(reference):
    full = run_sweep(config(lyapunov=True, periods=40, early_stop=False), progress=False)
    periodic = classify(reference) == "period-1"
    assert (reference.count[periodic] < full.count[periodic]).all()
    assert (reference.sim_time[periodic] < full.sim_time[periodic]).all()
    # converged to 1e-9 per period before stopping, so the last points are the same orbit's
    last = reference.poincare[np.arange(len(OMEGA)), reference.count - 1][periodic]
    np.testing.assert_allclose(last, full.poincare[periodic, -1], atol=1e-7)
    # the LLE is the same orbit's, averaged over 14 instead of 38 periods (spread ~0.1 1/s)
    np.testing.assert_allclose(reference.lle[periodic], full.lle[periodic], atol=0.12)


def test_checkpoint_and_resume(tmp_path, monkeypatch):
    cfg = config(omega=(1.3, 2.0, 6.0), chunk=1, periods=8, transient=30, nthread=1)
    out = tmp_path / "s.npz"
    real = sweep_module.compute_chunk
    calls = []

    def interrupted(*args, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(sweep_module, "compute_chunk", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(cfg, out=out, progress=False)
    partial = load_sweep(out)
    assert partial.status.tolist() == ["ok", "pending", "pending"]
    monkeypatch.setattr(sweep_module, "compute_chunk", real)
    # resumed in 2 worker processes (the exact engine's parallel path), compared with in-process
    resumed = run_sweep(dataclasses.replace(cfg, nthread=2), out=out, resume=True, progress=False)
    whole = run_sweep(cfg, progress=False)
    np.testing.assert_array_equal(resumed.poincare, whole.poincare)
    assert (resumed.status == "ok").all()
    with pytest.raises(VibroError, match="different sweep configuration"):
        run_sweep(config(omega=(1.3, 2.1, 6.0), chunk=1, periods=8, transient=30), out=out, resume=True)


def test_sweep_in_worker_processes_is_bit_identical():
    # 5 chunks over 2 worker processes, stored as they finish, against one chunk in-process
    parallel = run_sweep(config(lyapunov=True, chunk=1, nthread=2, transient=50), progress=False)
    serial = run_sweep(config(lyapunov=True, chunk=len(OMEGA), nthread=1, transient=50), progress=False)
    for name in ("poincare", "lle", "period", "count", "sim_time", "status"):
        np.testing.assert_array_equal(getattr(parallel, name), getattr(serial, name))


def test_coarse_dt_is_in_the_fingerprint_and_old_sweep_files_load(tmp_path):
    cfg = config(omega=(1.3,), coarse_dt=2e-3, periods=2, transient=1)
    others = (config(omega=(1.3,), coarse_dt=1e-3, periods=2, transient=1), config(omega=(1.3,), periods=2))
    assert all(cfg.fingerprint() != other.fingerprint() for other in others)
    out = tmp_path / "s.npz"
    run_sweep(cfg, out=out, progress=False)
    # the layout written while coarse_dt was a SweepConfig field, beside the run config's
    with np.load(out) as f:
        arrays = {k: f[k] for k in f.files}
    meta = json.loads(str(arrays["meta"]))
    meta["config"]["coarse_dt"] = meta["config"]["run"]["coarse_dt"]
    meta["config"]["run"]["coarse_dt"] = None
    del meta["config"]["extend"]  # nor was there an extension: such a file ran with none
    cfg = dataclasses.replace(cfg, extend=1)
    np.savez(out, **{**arrays, "meta": np.array(json.dumps(meta))})
    assert load_sweep(out).config == cfg
    assert (run_sweep(cfg, out=out, resume=True, progress=False).status == "ok").all()


def test_mujoco_sweep_is_bit_identical_at_any_thread_count():
    results = [
        run_sweep(
            config(
                "mujoco",
                omega=(1.3, 4.64),
                transient=20,
                periods=6,
                lyapunov=True,
                coarse_dt=2e-3,
                nthread=t,
                chunk=c,
            ),
            progress=False,
        )
        # in-process on 1 thread; one chunk on 2 batch threads; 2 chunks in 2 worker processes
        for t, c in ((1, 1), (2, 2), (2, 1))
    ]
    for other in results[1:]:
        np.testing.assert_array_equal(results[0].poincare, other.poincare)
        np.testing.assert_array_equal(results[0].lle, other.lle)


def test_diverged_points_are_marked():
    # a step of 1e-4 s is legal; 1e6 m/s into the wall is not survivable
    run = RunConfig(engine="mujoco", coarse_dt=None, transient=5.0, periods=4, initial_state=(0, 0, 0, 1e6))
    run = run.__class__(**{**run.__dict__, "model": run.model.__class__(timestep=1e-4)})
    result = run_sweep(SweepConfig(run=run, omega=(6.0,), lyapunov=True), progress=False)
    assert result.status[0] == "diverged" and result.message[0]
    assert np.isnan(result.poincare[0]).all() and np.isnan(result.lle[0])


def run_cli(capsys, *argv):
    code = main(["sweep", *argv])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--omega", "2:1:0.1"], "omega"),
        (["--omega", "1:2:0"], "omega"),
        (["--omega", "1:2:-1"], "omega"),
        (["--omega", "1e-6:300:1e-4", "--periods", "10", "--engine", "reference"], "--yes"),
        (["--omega", "1e-6:1e3:1e-4", "--engine", "reference"], "GiB of section points"),
        (["--omega", "1:2:0.5", "--param", "mass=3"], "mass"),
        (["--omega", "1:2:0.5", "--param", "B=0.04:0.02:0.01"], "param B"),
        (["--omega", "1:2:0.5", "--param", "m1=-1"], "m1"),
        (["--omega", "1:2:0.5", "--coarse-dt", "1e-5"], "coarse-dt"),
        (["--speed", "1:2:0.5"], "speed"),
        (["--omega", "1:2:0.5", "--extend", "0"], "extend"),
    ],
)
def test_cli_bad_input(capsys, tmp_path, argv, field):
    code, err = run_cli(capsys, *argv, "--out", str(tmp_path / "s.npz"), "--quiet")
    assert code == 2 and err.count("\n") == 1 and field in err, err


def test_cli_toml_and_override(capsys, tmp_path):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(
        'engine = "reference"\nomega = "1.3:1.5:0.1"\nperiods = 4\ntransient = 10\n'
        "lyapunov = true\n[params]\na2 = 90\n"
    )
    out = tmp_path / "s.npz"
    code, _ = run_cli(capsys, "--config", str(cfg), "--periods", "6", "--out", str(out), "--quiet")
    assert code == 0
    result = load_sweep(out)
    assert result.config.run.periods == 6  # the option overrides the file
    assert result.config.run.params["a2"] == 90 and result.omega.tolist() == pytest.approx([1.3, 1.4, 1.5])
    assert np.isfinite(result.lle).all()


@pytest.mark.parametrize(
    "text, field",
    [
        ("periods = 'many'\nomega = '1:2:0.5'\n", "periods"),
        ("omega = '1:2:0.5'\nfrequency = 3\n", "frequency"),
        ("omega = [1, 2\n", "malformed TOML"),
        ("omega = '1:2:0.5'\nlyapunov = 1\n", "lyapunov"),
        ("omega = '1:2:0.5'\nextend = 2.5\n", "extend"),
    ],
)
def test_cli_toml_errors(capsys, tmp_path, text, field):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    code, err = run_cli(capsys, "--config", str(cfg), "--out", str(tmp_path / "s.npz"), "--quiet")
    assert code == 2 and err.count("\n") == 1 and field in err, err


def test_cli_resume_of_corrupt_or_missing_file(capsys, tmp_path):
    bad = tmp_path / "s.npz"
    bad.write_bytes(b"not a sweep")
    code, err = run_cli(
        capsys, "--omega", "1:2:0.5", "--out", str(bad), "--resume", "--quiet", "--engine", "reference"
    )
    assert code == 2 and "corrupt" in err
    code, err = run_cli(
        capsys,
        "--omega",
        "1:2:0.5",
        "--out",
        str(tmp_path / "none.npz"),
        "--resume",
        "--quiet",
        "--engine",
        "reference",
    )
    assert code == 2 and "resume" in err


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "kill"])
def test_a_stopped_sweep_exits_at_once_keeps_what_finished_and_resumes(tmp_path, stop):
    # a real `vibro sweep` on 2 worker processes, stopped by Ctrl-C or a kill after its first
    # checkpoint: it terminates the chunks in flight, saves, and --resume finishes the grid
    out = tmp_path / "s.npz"
    argv = [sys.executable, "-m", "vibro", "sweep", "--engine", "reference", "--omega", "0.5:7:0.025"]
    argv += ["--lyapunov", "--transient", "60", "--periods", "40", "--chunk", "2", "--threads", "2"]
    argv += ["--out", str(out), "--quiet"]
    # a background job of a non-interactive shell inherits SIGINT ignored, and so would the sweep
    # (it then runs to its end): give it the default, as a terminal's Ctrl-C finds it
    default_sigint = functools.partial(signal.signal, signal.SIGINT, signal.SIG_DFL)
    proc = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    start = time.monotonic()
    while not out.exists():
        assert proc.poll() is None and time.monotonic() - start < 60
        time.sleep(0.05)
    proc.send_signal(stop)
    stopped = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - stopped < 5, "the chunks in flight were waited for"
    assert proc.returncode == 130 and err.strip() == "vibro: interrupted"
    partial = load_sweep(out)
    assert 0 < (partial.status == "ok").sum() < partial.status.size
    assert set(partial.status) <= {"ok", "pending"}
    resumed = subprocess.run(argv + ["--resume"], capture_output=True, text=True, check=False)
    assert resumed.returncode == 0, resumed.stderr
    assert (load_sweep(out).status == "ok").all()
