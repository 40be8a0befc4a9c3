"""Shooting on MuJoCo's map: the monodromy matrix by central differences (``fd_monodromy``),
Newton on it, and bifurcations located on any engine's map (``vibro.orbits.locate``)."""

import numpy as np
import pytest

from vibro.engines.mujoco.engine import MujocoEngine
from vibro.engines.mujoco.options import ModelOptions
from vibro.engines.reference import ReferenceEngine
from vibro.errors import VibroError
from vibro.orbits.locate import locate
from vibro.orbits.shooting import NEWTON_TOL, fd_monodromy, monodromy, shoot
from vibro.systems.oscillator import ImpactOscillator
from vibro.systems.registry import load_system
from vibro.systems.scales import free_rate, state_scale

SYSTEM = ImpactOscillator(load_system("vibro-impact"))
SCALE = state_scale(SYSTEM)


def exact_orbit(omega: float):
    """The reference's period-1 orbit at omega, shot from the state 40 periods after rest."""
    engine = ReferenceEngine(SYSTEM, [omega])
    start = engine.advance(np.zeros((1, 4)), np.ones(1, dtype=np.int64), 160).last
    return shoot(engine, start)


def lower_orbit(omega: float) -> np.ndarray:
    """(d,) the section point at omega of the lower period-1 orbit, stable from 5.588 to the fold at
    6.970 rad/s (above 6.06 it coexists with another): followed from 5.7 rad/s in steps of 0.1."""
    state = exact_orbit(5.7).state
    for w in np.arange(5.8, omega + 0.05, 0.1):
        state = shoot(ReferenceEngine(SYSTEM, [min(w, omega)]), state).state
    return state[0]


def mujoco(omega: float, dt: float, **settings) -> MujocoEngine:
    """The tuned contact (solref = the penalty spring), Euler at dt, uniform steps unless told."""
    return MujocoEngine(SYSTEM, [omega], options=ModelOptions(obstacle="contact", timestep=dt), **settings)


def test_fd_monodromy_at_1_3_is_the_exact_one_to_eulers_first_order_error():
    # At 1.3 rad/s the orbit clears the obstacle by 8.1e-5 m, and the copies (2e-3 of the state
    # scale: 5.9e-5 m) do too: the map is affine there, so the differences are exact but for
    # rounding, and what is left is Euler's O(dt) error in DP. Measured max |mu - mu_exact|:
    # 1.29e-4 at dt = 1e-4, 6.46e-5 at 5e-5 (3.2e-5 at 2.5e-5): 0.042 free_rate dt; the bound is
    # 0.06 free_rate dt, and the error must halve with dt.
    orbit = exact_orbit(1.3)
    assert orbit.impacts[0] == 0 and orbit.peak_gap[0] == pytest.approx(8.15e-5, abs=1e-7)
    errors = []
    for dt in (1e-4, 5e-5):
        engine = mujoco(1.3, dt)
        _, m, failed, _ = fd_monodromy(engine, orbit.state, 1)
        assert not failed[0]
        mu = np.sort_complex(np.linalg.eigvals(m[0]))
        errors.append(np.abs(mu - np.sort_complex(orbit.multipliers[0])).max())
        assert errors[-1] < 0.06 * free_rate(SYSTEM) * engine.dt[0]
    assert errors[1] / errors[0] == pytest.approx(0.5, abs=0.05)


def test_fd_monodromy_of_the_exact_engine_is_its_tangent_monodromy():
    # the same differences on the exact map, impacting at 3.64 rad/s: the truncation error is
    # (h^2 / 6) P''' = 5.79e-5 of the scaled M at the default step 2e-3 (1.45e-5 at 1e-3: h^2)
    orbit = exact_orbit(3.64)
    engine = ReferenceEngine(SYSTEM, [3.64])
    _, exact, _, _ = monodromy(engine, orbit.state, 1)
    _, m, _, _ = fd_monodromy(engine, orbit.state, 1)
    scaled = (m[0] - exact[0]) * SCALE[None, :] / SCALE[:, None]
    assert np.abs(scaled).max() == pytest.approx(5.8e-5, rel=0.05)


def test_shooting_on_mujocos_map_converges_to_the_exact_orbit():
    # from the exact fixed point displaced by 1e-3 of the state scale; 3.64 rad/s, one impact per
    # period, Euler at dt = 1e-4. Measured: 9 Newton iterations to 5.2e-13 of the scale (linear
    # convergence: below the spacing of the kinks where a contact gains or loses a step, the map's
    # own Jacobian is not the differences' averaged one), the fixed point 0.030 of the section
    # tolerance from the exact one, |mu_1| 0.5560 (exact 0.5538).
    orbit = exact_orbit(3.64)
    engine = mujoco(3.64, 1e-4)
    found = shoot(engine, orbit.state + 1e-3 * SCALE)
    assert found.residual[0] < NEWTON_TOL and found.iterations[0] >= 2
    assert np.all(np.abs(found.state - orbit.state) < engine.section_tolerance)
    assert found.impacts[0] == orbit.impacts[0] == 1
    # the 4.5 ms contact, sampled on every step (0.22 ms apart at most): 1.2568e-4 m deep, 2.2e-8
    # deeper than the exact one
    assert found.min_gap[0] == pytest.approx(orbit.min_gap[0], abs=5e-8)
    # Euler's error and the copies' kinks where a contact gains or loses a step: 2.3e-3 at the
    # default step (docs/contact-vs-penalty.md, section 8)
    assert np.abs(np.abs(found.multipliers[0]) - np.abs(orbit.multipliers[0])).max() < 5e-3


def test_finite_differences_refuse_impact_refined_stepping():
    engine = mujoco(3.64, 2.5e-5, coarse_dt=3e-3)
    with pytest.raises(VibroError, match="uniform steps.*coarse_dt") as err:
        shoot(engine, exact_orbit(3.64).state)
    assert "\n" not in str(err.value)


def test_locate_finds_the_exact_period_doubling_from_nearby():
    # on the reference (its tangent monodromy), from the orbit 0.11 rad/s away: docs/orbits.md's
    # 5.5881442, found there by continuation to 1e-9 rad/s
    located = locate(ReferenceEngine(SYSTEM, [5.7]), "period-doubling", 5.7, lower_orbit(5.7))
    assert located.omega == pytest.approx(5.5881442, abs=1e-6)
    assert abs(located.test) < 1e-6


def test_locate_extrapolates_the_exact_fold():
    # the fold at 6.9696208 (docs/orbits.md), its orbits below it, from 6.97: the line of test^2
    # through 6.93-6.965 reaches 0 7.7e-4 rad/s before it, the line through the two closest 7.3e-5
    # (test^2 is not linear that far from the fold)
    located = locate(ReferenceEngine(SYSTEM, [6.97]), "fold", 6.97, lower_orbit(6.96), side=-1)
    assert located.omega - 6.9696208 == pytest.approx(-7.7e-4, abs=2e-5)
    assert located.bracket[1] - 6.9696208 == pytest.approx(-7.3e-5, abs=2e-6)
    assert located.samples.shape == (4, 2)
