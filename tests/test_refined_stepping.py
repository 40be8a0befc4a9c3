"""Impact-refined stepping (``vibro.engines.mujoco.engine``): passes to the quarter period, and a
kept part sampled from coarse free-flight steps, keep MuJoCo's section map within the label
tolerance of the fine-step MuJoCo map and of the exact engine's.

The map is checked one period from states on each attractor (the exact engine's section points
after its transient), so chaotic points are checked too: over one period no divergence grows.

On the absorber the fine-step MuJoCo map itself is not within the label tolerance of the exact one
where the stops act (measured, the same before the refined stepping changed: 0.7x the tolerance
at 25 rad/s, 2.5x at 28, 40x at 38, 500x at the chaotic 31): the tolerance counts the free
flight's Euler error (``SECTION_ERROR`` x free rate x dt), not a stiff contact's. There the refined
stepping is held to be no further from the exact map than twice the fine stepping.

The quarter car has no [mujoco] coarse_dt: its smooth step (``vibro.engines.mujoco.mjcf.system_stepping``,
2.55e-3 s, FREE_STEP / free_rate below ``switch_step``'s 3.0e-3 s) steps RK4 through every sign switch
of its asymmetric damper, and without a bump stop it never steps at dt. Measured, in label
tolerances from the exact map (the fine Euler stepping's in brackets): without a bump stop 0.002
(0.003) at 5 m/s, 0.015 (0.049) at 20, 0.049 (0.42) at 40; with the study's bump stop 0.002
(0.004), 0.13 (0.07), 0.76 (0.60).
"""

from pathlib import Path

import numpy as np
import pytest

import vibro.engines.mujoco.engine as engine_module
from vibro.dynamics.poincare import label_tolerance, stroboscopic
from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.engine import MujocoEngine, StepTally, sampled_stepping
from vibro.engines.mujoco.mjcf import system_stepping
from vibro.engines.reference import ReferenceEngine
from vibro.systems.oscillator import speed_to_omega

ABSORBER = str(Path(__file__).parent.parent / "docs" / "systems" / "absorber.toml")
POINTS = 8  # states on the attractor per frequency
CASES = [("vibro-impact", w) for w in (1.3, 3.64, 4.64, 6.0)] + [(ABSORBER, 25.0)]
BUMP = dict(bump_stiffness=100 * 24123.21, clearance=0.005)  # tests/test_quarter_car.py's, engaged from 5 m/s


@pytest.mark.parametrize(("system", "omega"), CASES)
def test_the_refined_section_map_is_within_the_label_tolerance(system, omega):
    oscillator = RunConfig(system=system, engine="reference", omega=omega).make_system()
    _, coarse = system_stepping(oscillator)
    assert coarse is not None  # both systems step their free flight coarse
    exact = ReferenceEngine(oscillator, [omega])
    on = stroboscopic(exact, np.zeros(oscillator.dim), transient=60.0, periods=POINTS)
    states, q0, omegas = on.points[0], np.full(POINTS, on.q0[0]), np.full(POINTS, omega)
    engines = {
        "refined": MujocoEngine(oscillator, omegas, coarse_dt=coarse),
        "fine": MujocoEngine(oscillator, omegas),
        "exact": exact.with_omega(omegas),
    }
    after = {name: engine.advance(states, q0, 4).last for name, engine in engines.items()}
    tol = label_tolerance(engines["refined"])
    if system == ABSORBER:  # no further from the exact map than the fine stepping (module docstring)
        force = np.abs(engines["exact"].advance(states, q0, 4, samples=400).force)
        assert (force.max(axis=1) > 0).all(), "the stops act on every checked period"
        fine_error = (np.abs(after["fine"] - after["exact"]) / tol).max(axis=1)
        refined_error = (np.abs(after["refined"] - after["exact"]) / tol).max(axis=1)
        assert (refined_error <= np.maximum(1.0, 2 * fine_error)).all(), (refined_error, fine_error)
        return
    for other in ("fine", "exact"):
        error = np.abs(after["refined"] - after[other])
        assert (error <= tol).all(), (other, (error / tol).max())


@pytest.mark.parametrize("sample_dt", [1e-3, 2.5e-4, 5e-3, 1.7e-3])
def test_sampled_stepping_keeps_the_samples_on_whole_coarse_steps(sample_dt):
    # any sample spacing: its stride divides the period's steps, and the coarse step divides it
    oscillator = RunConfig(engine="reference").make_system()
    dt, coarse = system_stepping(oscillator)
    for omega in (0.5, 1.3, 4.64, 7.0):
        stride = max(1, round(sample_dt / dt))
        spp, sample_coarse = sampled_stepping(2 * np.pi / omega, dt, stride, coarse)
        engine = MujocoEngine(oscillator, [omega], coarse_dt=sample_coarse, samples_per_period=spp)
        assert engine.steps_per_period[0] == spp * stride, (omega, sample_dt)
        assert stride % engine.coarse_factor == 0
        assert sample_coarse is None or sample_coarse <= coarse


@pytest.mark.parametrize("bump", [False, True])
@pytest.mark.parametrize("speed", [5.0, 20.0, 40.0])
def test_the_quarter_car_steps_rk4_through_its_damper_switches_within_the_label_tolerance(speed, bump):
    plain = RunConfig(system="quarter-car", engine="reference")
    car = RunConfig(
        system="quarter-car", engine="reference", params=plain.params.replace(**(BUMP if bump else {}))
    ).make_system()
    _, coarse = system_stepping(car)
    assert coarse is not None and coarse >= 20 * 1e-4  # a smooth step, not the contact's 1e-4 s
    omega = speed_to_omega(speed, car.params["L"])
    exact = ReferenceEngine(car, [omega])
    on = stroboscopic(exact, np.zeros(car.dim), transient=20.0, periods=POINTS)
    states, q0, omegas = on.points[0], np.full(POINTS, on.q0[0]), np.full(POINTS, omega)
    tally = StepTally()
    refined = MujocoEngine(car, omegas, coarse_dt=coarse, tally=tally)
    after = refined.advance(states, q0, 4).last
    force = exact.with_omega(omegas).advance(states, q0, 4, samples=400).force.max(axis=1)
    assert (force > 0).all() if bump else (force == 0).all()  # the stop acts on every checked period
    assert tally.coarse_steps > 0 and (tally.fine_steps > 0) == bump  # no stop: never a step of dt
    error = np.abs(after - exact.with_omega(omegas).advance(states, q0, 4).last) / label_tolerance(refined)
    assert error.max() <= 1.0, error.max()


@pytest.mark.parametrize(
    ("system", "omega"), [("vibro-impact", 4.64), ("vibro-impact", 6.0), (ABSORBER, 25.0)]
)
def test_the_steps_near_the_surface_do_not_depend_on_the_rollout_length(system, omega, monkeypatch):
    """Near the surface the engine keeps the units of a check after every unit, however many units
    one rollout takes and undoes (at most ``FINE_UNITS``, and ``FINE_BUDGET`` over the rollout's
    simulations): one unit per rollout is the plain rule. Twins and a run that diverges near the
    surface (its failure found in its own unit) included."""
    oscillator = RunConfig(system=system, engine="reference", omega=omega).make_system()
    _, coarse = system_stepping(oscillator)
    exact = ReferenceEngine(oscillator, [omega])
    on = stroboscopic(exact, np.zeros(oscillator.dim), transient=60.0, periods=3)
    states = np.concatenate([on.points[0], on.points[0][:1] * [1, 1e7, 1, 1e7][: oscillator.dim]])
    q0, omegas = np.full(len(states), on.q0[0]), np.full(len(states), omega)
    results = {}
    for units in ((1, 64), (3, 64), (engine_module.FINE_UNITS, 64), (engine_module.FINE_UNITS, 8)):
        monkeypatch.setattr(engine_module, "FINE_UNITS", units[0])
        monkeypatch.setattr(engine_module, "FINE_BUDGET", units[1])
        tally = StepTally()
        engine = MujocoEngine(oscillator, omegas, coarse_dt=coarse, tally=tally)
        run = engine.advance(states, q0, 8, samples=8)
        pair = engine.twins().advance(np.concatenate([states, states + 1e-9]), np.tile(q0, 2), 4)
        results[units] = (run.state, run.force, run.failed, run.reason, pair.state, tally.fine_steps)
    plain = results.pop((1, 64))
    assert plain[2][-1] and not plain[2][:-1].any(), plain[3]  # the last one diverges, alone
    assert plain[5] > 0  # the runs step at dt near the surface
    for units, result in results.items():
        for got, want in zip(result[:5], plain[:5], strict=True):
            np.testing.assert_array_equal(got, want, err_msg=f"FINE_UNITS, FINE_BUDGET = {units}")
