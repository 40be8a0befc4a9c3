"""Hysteresis sweeps: each omega starts from the one before, the up sweep follows the period-1
orbit through omega = 4.46 while the down sweep hands on a state on its chaotic saddle, and an
interrupted pair resumes to the same files."""

import dataclasses

import numpy as np
import pytest
from conftest import vibro_impact

from vibro.cli.main import main
from vibro.dynamics.settle import orbit_points
from vibro.dynamics.simulate import RunConfig
from vibro.engines.reference import ReferenceEngine
from vibro.sweeps import hysteresis
from vibro.sweeps.classify import classify
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.result import load_sweep
from vibro.sweeps.run import run_sweep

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


def test_at_4_46_up_follows_period_1_and_down_hands_on_a_chaotic_saddle(pair):
    # from below, the period-1 orbit is followed through 4.46: a stable orbit, which a last-bit
    # change cannot flip. From above, the state handed on is on a chaotic saddle (lifetime ~350 s,
    # docs/basins.md), where whether one run is still chaotic when the budget ends flips with the
    # last bit (it did with NumPy 2.4.6). So the down side asserts a share over 64 states 1e-7 m
    # apart in x2 around the handed one: 38 of 64 still chaotic (NumPy 2.4.6), binomial sd 0.06.
    _, results = pair
    up, down = results["up"], results["down"]
    assert classify(up)[3] == "period-1" and up.lle[3] < -0.05
    i = OMEGA.index(4.48)
    handed = down.poincare[i, down.count[i] - 1]
    n = 64
    states = np.tile(handed, (n, 1))
    states[:, 2] += 1e-7 * np.arange(n)
    engine = ReferenceEngine(vibro_impact(), [4.46] * n)
    runs = orbit_points(engine, states, transient=150.0, periods=100, lyapunov=True, q0=1)
    chaotic = (runs.period == 0) & (runs.lle > 0.02)
    assert 0.25 < chaotic.mean() < 0.9, chaotic.mean()
    assert ((runs.period == 1) | chaotic).all()  # the rest have left the saddle for period 1


def test_multistable_windows_are_where_the_two_ends_differ(pair):
    # the up sweep against itself, and against a copy whose 4.46 ends on another period-1 point
    _, results = pair
    up = results["up"]
    assert hysteresis.multistable_windows(up, up) == []
    poincare = up.poincare.copy()
    poincare[3] += 0.01  # m, m/s: far beyond the label tolerance
    moved = dataclasses.replace(up, poincare=poincare)
    assert hysteresis.multistable_windows(up, moved) == [(4.46, 4.46, 1)]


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


def test_a_hysteresis_sweep_runs_on_any_system_file(tmp_path):
    # the 3-DOF, two-stop system of tests/test_system_description.py: states of width 6, each
    # omega handed the previous one's last section point, as on the seed's oscillator
    from test_system_description import THREE_DOF, _write

    system_file = _write(tmp_path, THREE_DOF)
    run = RunConfig(system=str(system_file), engine="reference", transient=20.0, periods=8)
    omega = (25.0, 26.0, 27.0)
    up = hysteresis.follow_sweeps(SweepConfig(run=run, omega=omega), {"up": None}, progress=False)["up"]
    assert up.poincare.shape == (3, 8, 6) and (up.status == "ok").all()
    handed = up.poincare[0, up.count[0] - 1]
    engine = ReferenceEngine(run.make_system(), [omega[1]])
    by_hand = orbit_points(engine, handed, transient=20.0, periods=8, lyapunov=False, q0=1)
    np.testing.assert_array_equal(by_hand.points[0, : by_hand.count[0]], up.poincare[1, : up.count[1]])
