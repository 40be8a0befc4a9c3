"""Hysteresis sweeps: each omega starts from the one before, the up and down sweeps differ at
omega = 4.46, and an interrupted pair resumes to the same files."""

import dataclasses

import numpy as np
import pytest
from conftest import vibro_impact

from vibro import hysteresis
from vibro.analysis import classify
from vibro.cli import main
from vibro.engines import ReferenceEngine
from vibro.simulate import RunConfig
from vibro.sweep import SweepConfig, load_sweep, orbit_points, run_sweep

OMEGA = (4.40, 4.42, 4.44, 4.46, 4.48, 4.50, 4.52)


def config(**kw) -> SweepConfig:
    run = RunConfig(engine="reference", transient=150.0, periods=100)
    return SweepConfig(run=run, omega=OMEGA, lyapunov=True, **kw)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    out = tmp_path_factory.mktemp("hysteresis")
    paths = {d: out / f"{d}.npz" for d in ("up", "down")}
    return paths, hysteresis.follow_sweeps(config(), paths, progress=False)


def test_each_omega_starts_from_the_previous_final_state(pair):
    _, results = pair
    up = results["up"]
    # omega[2] of the up sweep, run by hand from omega[1]'s last section point at phase pi/2
    handed = up.poincare[1, up.count[1] - 1]
    engine = ReferenceEngine(vibro_impact(), [OMEGA[2]])
    by_hand = orbit_points(engine, handed, transient=150.0, periods=100, lyapunov=True, q0=1)
    np.testing.assert_array_equal(by_hand.points[0, : by_hand.count[0]], up.poincare[2, : up.count[2]])
    assert by_hand.lle[0] == up.lle[2]
    # the down sweep starts its first run (the highest omega) from rest, as a plain sweep does
    plain = run_sweep(dataclasses.replace(config(), omega=(OMEGA[-1],)), progress=False)
    np.testing.assert_array_equal(results["down"].poincare[-1], plain.poincare[0])


def test_up_and_down_end_differently_at_4_46(pair):
    # from below, the period-1 orbit is followed through 4.46; from above, the run is still on
    # the chaotic saddle when the budget ends (its lifetime is ~350 s, docs/basins.md): within
    # the sweep's budget the two differ, as a run from rest does with a 1e-7 m change of x2(0)
    _, results = pair
    labels = {d: classify(r) for d, r in results.items()}
    assert labels["up"][3] == "period-1" and labels["down"][3] == "chaotic"
    assert results["down"].lle[3] > 0.05 > -0.05 > results["up"].lle[3]
    assert hysteresis.multistable_windows(results["up"], results["down"]) == [(4.46, 4.46, 1)]


def test_an_interrupted_pair_resumes_to_the_same_files(pair, tmp_path, monkeypatch):
    _, whole = pair
    paths = {d: tmp_path / f"{d}.npz" for d in ("up", "down")}
    calls = []
    real = hysteresis.sweep_orbits

    def interrupted(*args, **kw):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(hysteresis, "sweep_orbits", interrupted)
    with pytest.raises(KeyboardInterrupt):
        hysteresis.follow_sweeps(config(), paths, progress=False)
    assert (load_sweep(paths["up"]).status == "ok").sum() == 2
    monkeypatch.setattr(hysteresis, "sweep_orbits", real)
    resumed = hysteresis.follow_sweeps(config(), paths, resume=True, progress=False)
    for d in paths:
        for name in ("poincare", "lle", "period", "status"):
            np.testing.assert_array_equal(getattr(resumed[d], name), getattr(whole[d], name))


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--omega", "1:2:0.5", "--follow", "up", "--param", "B=0.02:0.03:0.01"], "follow"),
        (["--omega", "1:2:0.5", "--follow", "sideways"], "follow"),
        (["--omega", "1:2:0.5", "--follow", "both", "--workers", "2"], "follow"),
    ],
)
def test_bad_follow_is_one_line(capsys, tmp_path, argv, field):
    code = main(["sweep", "--engine", "reference", *argv, "--out", str(tmp_path / "s.npz"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and field in err
