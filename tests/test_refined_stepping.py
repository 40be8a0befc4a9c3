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
"""

from pathlib import Path

import numpy as np
import pytest

from vibro.dynamics.poincare import label_tolerance, stroboscopic
from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.engine import MujocoEngine, sampled_stepping
from vibro.engines.mujoco.mjcf import system_stepping
from vibro.engines.reference import ReferenceEngine

ABSORBER = str(Path(__file__).parent.parent / "docs" / "systems" / "absorber.toml")
POINTS = 8  # states on the attractor per frequency
CASES = [("vibro-impact", w) for w in (1.3, 3.64, 4.64, 6.0)] + [(ABSORBER, 25.0)]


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
