"""LLE: the linear case against the analytic exponent, Benettin against tangent + saltation."""

import numpy as np
import pytest
from conftest import free_generator, vibro_impact, vibro_impact_params

from vibro.dynamics import lyapunov
from vibro.dynamics.poincare import stroboscopic
from vibro.engines import _exact
from vibro.engines.mujoco.engine import MujocoEngine
from vibro.engines.mujoco.mjcf import system_stepping
from vibro.engines.mujoco.options import ModelOptions
from vibro.engines.reference import ReferenceEngine
from vibro.systems.description import Parameters


def linear_lle(p: Parameters) -> float:
    """-zeta w_n of the slowest mode: the largest real part of the eigenvalues, 1/s."""
    return float(np.linalg.eigvals(free_generator(p)).real.max())


@pytest.mark.parametrize("engine_cls", [ReferenceEngine, MujocoEngine])
def test_lle_of_damped_linear_system(engine_cls):
    p = vibro_impact_params(B=1.0)  # no impact: a damped linear 2-DOF oscillator
    expected = linear_lle(p)  # -0.396 1/s; its mode is underdamped
    system = vibro_impact(p)
    # MuJoCo at a sweep's default stepping (all RK4 at the coarse step: the stop is 1 m away)
    options = {"coarse_dt": system_stepping(system)[1]} if engine_cls is MujocoEngine else {}
    engine = engine_cls(system, [2.0], **options)
    state = np.array([[0.001, 0.0, 0.002, 0.0]])
    result = lyapunov.benettin(engine, state, np.zeros(1, dtype=int), 60)
    # over 188 s, the O(1) offset of log|projection on the slowest mode| and the
    # oscillation of an underdamped mode's norm bias the mean by <~ 1/188 s
    assert abs(result.lle[0] - expected) < 0.01


def test_tangent_lle_of_damped_linear_system():
    p = vibro_impact_params(B=1.0)
    engine = ReferenceEngine(vibro_impact(p), [2.0])
    result = lyapunov.tangent(engine, np.zeros((1, 4)), np.zeros(1, dtype=int), 60)
    assert abs(result.lle[0] - linear_lle(p)) < 0.01


@pytest.mark.parametrize("obstacle_force", ["offset", "literal"])
def test_benettin_agrees_with_tangent_and_saltation(obstacle_force):
    # omega = 4.64 is chaotic in the accurate solution. The twin starts 1e-9 away and is
    # renormalised every quarter period, so it follows the tangent vector closely: the
    # two estimates agree far better than their statistical spread (~0.05 1/s).
    p = vibro_impact_params()
    engine = ReferenceEngine(vibro_impact(p, obstacle_force), [4.64, 1.3])
    sec = stroboscopic(engine, np.zeros(4), transient=100, periods=1)
    start = sec.points[:, -1]
    q = sec.q0 + 4
    a = lyapunov.benettin(engine, start, q, 40)
    b = lyapunov.tangent(engine, start, q, 40)
    np.testing.assert_allclose(a.lle, b.lle, atol=0.02)
    if obstacle_force == "offset":
        assert a.lle[0] > 0.1  # chaotic
        assert a.lle[1] < -0.1  # the period-1 orbit at 1.3


def test_saltation_matters_for_the_literal_force():
    # the literal force jumps by c3 B at the switch: without the saltation matrix
    # the tangent flow would miss the stretching that the twin trajectory sees
    p = vibro_impact_params()
    engine = ReferenceEngine(vibro_impact(p, "literal"), [1.3])
    z = np.zeros(7)
    z[2], z[3], z[6] = p["B"], 0.5, 1.0
    s = saltation_matrix(engine, z)
    c3 = vibro_impact(p).stops[0].stiffness
    assert s[3, 2] == pytest.approx(-c3 * p["B"] / p["m2"] / 0.5)
    offset = saltation_matrix(ReferenceEngine(vibro_impact(p), [1.3]), z)
    np.testing.assert_allclose(offset, np.eye(4), atol=1e-9)


def saltation_matrix(engine, z):
    """(4, 4) the compiled loop's map of tangents on entering the contact region at the augmented
    state z (7,), column by column."""
    columns = []
    for c in range(4):
        pair = np.zeros((7, 2))
        pair[:, 0], pair[c, 1] = z, 1.0
        _exact._saltate(engine.generator[0, 0], engine.generator[0, 1], engine.normals[0], pair)
        columns.append(pair[:4, 1])
    return np.stack(columns, axis=1)


def test_mujoco_lle_positive_at_a_chaotic_frequency():
    p = vibro_impact_params()
    engine = MujocoEngine(vibro_impact(p), [4.64], options=ModelOptions(timestep=1e-4))
    sec = stroboscopic(engine, np.zeros(4), transient=150, periods=1)
    result = lyapunov.benettin(engine, sec.points[:, -1], sec.q0 + 4, 100)
    assert result.lle[0] > 0.05
