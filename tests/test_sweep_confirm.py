"""The confirmation pass of MuJoCo sweeps: uncertain points re-run at exactly dt / 2, recorded per
point, step-dependent labels, bit-identity alone, batched, chunked and resumed, and its switches."""

import dataclasses
import importlib
import subprocess
import sys

import numpy as np
import pytest

import vibro
from vibro.cli.main import main
from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.options import ModelOptions
from vibro.sweeps.classify import category, classify, label_tolerances, uncertain
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.labels import STEP_DEPENDENT, step_labels
from vibro.sweeps.result import CONFIRM_ARRAYS, PointArrays, SweepResult, load_sweep
from vibro.sweeps.run import refined, run_sweep

sweep_module = importlib.import_module("vibro.sweeps.run")
pytestmark = pytest.mark.filterwarnings("ignore::vibro.errors.VibroWarning")  # dt 16x: deliberately

# at a deliberately coarse dt = 4e-4 s (16x the system's), 20 s transient and 16 kept points
# without the LLE: 3.2 finds no period at dt and period 6 at dt / 2; 3.4 none at either step;
# 3.6 is period-1 at dt (not re-run)
COARSE = 4e-4
OMEGA = (3.2, 3.4, 3.6)


def coarse_config(omega=OMEGA, **kw) -> SweepConfig:
    run = RunConfig(model=ModelOptions(timestep=COARSE), coarse_dt=None, transient=20, periods=16)
    return SweepConfig(run=run, omega=tuple(omega), **{"nthread": 1, **kw})


@pytest.fixture(scope="module")
def confirmed():
    return run_sweep(coarse_config(), progress=False)


def test_uncertain_points_are_rerun_at_half_the_step_and_recorded(confirmed):
    r = confirmed
    assert r.config.confirm
    np.testing.assert_array_equal(r.confirmed, uncertain(r))
    np.testing.assert_array_equal(r.confirmed, [True, True, False])
    # exactly half of each point's own step (T / N -> T / 2N), the same settle options
    np.testing.assert_array_equal(r.confirm_dt[:2], r.dt[:2] / 2)
    assert np.isnan(r.confirm_dt[2]) and r.confirm_period[2] == 0 and r.confirm_status[2] == ""
    assert r.confirm_period.tolist() == [6, 0, 0] and (r.confirm_sim_time[:2] > 0).all()
    # the record is that of a sweep of those points at dt / 2, bit for bit
    half = run_sweep(refined(coarse_config(omega=OMEGA[:2])), progress=False)
    assert not half.config.confirm and half.config.run.model.refine == 2
    for name in ("period", "lle", "dt", "sim_time", "status"):
        np.testing.assert_array_equal(getattr(r, f"confirm_{name}")[:2], getattr(half, name))


def test_a_label_that_changes_at_half_the_step_is_step_dependent(confirmed):
    at_dt, at_half = step_labels(confirmed)
    assert at_dt.tolist() == ["aperiodic", "aperiodic", "period-1"]
    assert at_half.tolist() == ["period-6", "aperiodic", ""]
    labels = classify(confirmed)
    assert labels.tolist() == [STEP_DEPENDENT, "aperiodic", "period-1"]
    assert category(labels).tolist() == ["step-dependent", "periodic", "periodic"]


def test_confirmed_results_are_bit_identical_alone_batched_chunked_and_in_processes(confirmed):
    results = [run_sweep(coarse_config(omega=(w,)), progress=False) for w in OMEGA]
    results += [
        run_sweep(coarse_config(chunk=1, nthread=2), progress=False),  # 3 chunks, 2 worker processes
        run_sweep(coarse_config(chunk=2, nthread=1), progress=False),
    ]
    alone = {name: np.concatenate([getattr(r, name) for r in results[:3]]) for name in CONFIRM_ARRAYS}
    for name in CONFIRM_ARRAYS:
        np.testing.assert_array_equal(alone[name], getattr(confirmed, name))
        for other in results[3:]:
            np.testing.assert_array_equal(getattr(other, name), getattr(confirmed, name))


def test_an_interrupted_confirmation_resumes(confirmed, tmp_path, monkeypatch):
    cfg = coarse_config(chunk=1)
    out = tmp_path / "s.npz"
    real = sweep_module.compute_chunk
    calls = []

    def interrupted(config, *args, **kw):
        if config.run.model.refine == 2:  # the confirmation pass: stop in its second chunk
            calls.append(1)
            if len(calls) == 2:
                raise KeyboardInterrupt
        return real(config, *args, **kw)

    monkeypatch.setattr(sweep_module, "compute_chunk", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(cfg, out=out, progress=False)
    partial = load_sweep(out)
    assert (partial.status == "ok").all()  # the sweep's points all done and saved
    assert partial.confirmed.sum() == 1 and partial.confirmed[0]  # the first chunk's confirmation
    monkeypatch.setattr(sweep_module, "compute_chunk", real)
    resumed = run_sweep(cfg, out=out, resume=True, progress=False)
    for name in ("poincare", "period", *CONFIRM_ARRAYS):
        np.testing.assert_array_equal(getattr(resumed, name), getattr(confirmed, name))
    assert load_sweep(out).confirmed.tolist() == [True, True, False]


def test_confirm_switches_the_fingerprint_and_the_exact_engine_has_none(tmp_path):
    cfg = coarse_config()
    assert cfg.fingerprint() != dataclasses.replace(cfg, confirm=False).fingerprint()
    exact = SweepConfig(run=RunConfig(engine="reference", transient=20, periods=16), omega=OMEGA)
    assert not exact.confirm  # no step to halve
    assert not dataclasses.replace(cfg, follow="up").confirm  # points start from each other
    r = run_sweep(coarse_config(omega=OMEGA[:1], confirm=False), out=tmp_path / "s.npz", progress=False)
    assert not r.confirmed.any() and classify(r).tolist() == ["aperiodic"]
    again = load_sweep(tmp_path / "s.npz")
    assert not again.config.confirm and not again.confirmed.any()


def test_cli_no_confirm_and_the_api_default(tmp_path, monkeypatch):
    seen = []
    for module in ("vibro.cli.sweep", "vibro._api"):
        monkeypatch.setattr(f"{module}.run_sweep", lambda config, **kw: seen.append(config) or 1 / 0)
    for flag, expected in ((["--no-confirm"], False), ([], True)):
        with pytest.raises(ZeroDivisionError):
            main(["sweep", "--omega", "3.2", "--out", str(tmp_path / "s.npz"), "--quiet", "--force", *flag])
        assert seen.pop().confirm is expected
    for options, expected in (({"confirm": False}, False), ({}, True)):
        with pytest.raises(ZeroDivisionError):
            vibro.sweep(omega="3.2", **options)
        assert seen.pop().confirm is expected


def test_step_dependent_points_in_the_plot_the_summary_and_the_windows(confirmed, capsys, tmp_path):
    legend = confirmed.plot().axes[0].get_legend()
    assert "1 step-dependent (the label changes at dt/2)" in [t.get_text() for t in legend.get_texts()]
    argv = ["sweep", "--omega", "3.2", "--dt", str(COARSE), "--coarse-dt", "none", "--transient", "20"]
    windows = tmp_path / "w.csv"
    argv += [
        "--periods",
        "16",
        "--threads",
        "1",
        "--out",
        str(tmp_path / "s.npz"),
        "--classify",
        str(windows),
    ]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "confirmation at dt/2: 1 uncertain re-run, 1 step-dependent:" in err
    assert "omega=3.2: aperiodic at dt, period-6 at dt/2" in err
    assert "step-dependent,step-dependent,3.2000,3.2000,1" in windows.read_text()


def test_a_period_split_within_a_few_label_tolerances_is_uncertain():
    # period-4 orbits split from period-2 by 2 and by 10 label tolerances (MuJoCo at 5.08: 2.1,
    # period-2 at dt / 2), and a period-2 one: only the first is uncertain, by its own points
    cfg = SweepConfig(run=RunConfig(engine="reference"), omega=(1.0, 2.0, 3.0), lyapunov=True)
    empty = SweepResult(config=cfg, wall_time=0.0, **PointArrays.pending((3,), 8, 4))
    tol = label_tolerances(empty)
    a, b = np.array([0.01, 0.1, 0.02, 0.1]), np.array([-0.01, 0.2, -0.02, 0.3])
    poincare = np.zeros((3, 8, 4))
    for i, split in enumerate((2.0, 10.0, 0.0)):
        poincare[i] = [a, b, a + split * tol[i], b] * 2
    arrays = PointArrays.pending((3,), 8, 4) | dict(poincare=poincare, count=np.full(3, 8))
    arrays |= dict(period=np.array([4, 4, 2]), lle=np.full(3, -0.5), status=np.full(3, "ok"))
    result = SweepResult(config=cfg, wall_time=0.0, **arrays)
    assert classify(result).tolist() == ["period-4", "period-4", "period-2"]
    assert uncertain(result).tolist() == [True, False, False]


def test_a_step_far_above_the_systems_is_warned_once(tmp_path):
    """The confirmation pass (dt / 2 of the same step) adds no second warning line."""
    argv = ["sweep", "--omega", "3", "--dt", "4e-4", "--transient", "4", "--periods", "4", "--quiet"]
    command = [sys.executable, "-m", "vibro", *argv, "--out", str(tmp_path / "s.npz")]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("vibro: warning: dt = 0.0004 s is 16x the system's step") == 1, done.stderr
