"""The contact-vs-penalty study: solver-parameter overrides, per-impact measures, ``vibro compare``."""

import numpy as np
import pytest

from vibro.engines import MujocoEngine, ReferenceEngine
from vibro.errors import VibroError
from vibro.models import DEFAULT_SOLIMP, MIN_SOLIMP, ModelOptions
from vibro.poincare import stroboscopic
from vibro.systems import VibroImpact


def obstacle_solver(options: ModelOptions) -> tuple[np.ndarray, np.ndarray]:
    """(solref, solimp) MuJoCo compiled for the obstacle: the wall geom's, or x2's limit."""
    model = VibroImpact().build_model(options)
    if options.obstacle == "limit":
        x2 = model.joint("x2").id
        return model.jnt_solref[x2], model.jnt_solimp[x2]
    wall = model.geom("wall").id
    return model.geom_solref[wall], model.geom_solimp[wall]


@pytest.mark.parametrize(
    "options, solref, solimp",
    [
        (ModelOptions(), (-484260.0, 0.0), MIN_SOLIMP),  # tuned: c3 / m2 = 1000 c1 / 50 kg
        (ModelOptions(solref=(0.005, 0.5)), (0.005, 0.5), MIN_SOLIMP),
        (ModelOptions(obstacle="limit", solref=(-1e5, -10.0)), (-1e5, -10.0), MIN_SOLIMP),
        (
            ModelOptions(obstacle="mujoco-default", solimp=(0.5, 0.6, 0.01, 0.5, 2.0)),
            (0.02, 1.0),
            (0.5, 0.6, 0.01, 0.5, 2.0),
        ),
        (ModelOptions(obstacle="mujoco-default"), (0.02, 1.0), DEFAULT_SOLIMP),
    ],
)
def test_solver_override_reaches_the_model(options, solref, solimp):
    got_solref, got_solimp = obstacle_solver(options)
    np.testing.assert_allclose(got_solref, solref)
    np.testing.assert_allclose(got_solimp, solimp)


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"solref": (0.01, -1.0)}, "solref: expected timeconst,dampratio > 0"),
        ({"solref": (1.0,)}, "solref: expected 2 finite numbers"),
        ({"solimp": (0.9, 0.95, 0.001, 0.5, 0.5)}, "solimp: expected dmin"),
        ({"obstacle": "spring", "solref": (0.01, 1.0)}, "solref/solimp: the 'spring' obstacle"),
    ],
)
def test_bad_solver_override_is_a_one_line_error(kw, message):
    with pytest.raises(VibroError, match=message.replace("(", r"\(")):
        ModelOptions(**kw)


@pytest.fixture(scope="module")
def periodic_point():
    """The reference's period-1 section point at omega = 1.3 and its quarter-period index."""
    sec = stroboscopic(ReferenceEngine(VibroImpact(), [1.3]), np.zeros(4), transient=150, periods=1)
    return sec.points[:, -1], sec.q0


@pytest.mark.parametrize("ctrl_phase, order", [(0.0, 1), (0.5, 2)])
def test_rk4_order_is_set_by_where_the_forcing_is_evaluated(periodic_point, ctrl_phase, order):
    # one period of RK4 from the exact fixed point: the error of the section map alone
    point, q0 = periodic_point
    errors = []
    for dt in (2e-3, 1e-3):
        options = ModelOptions(timestep=dt, integrator="RK4")
        engine = MujocoEngine(VibroImpact(), [1.3], options=options, ctrl_phase=ctrl_phase)
        errors.append(np.abs(engine.advance(point, q0, 4).last - point).max())
    measured = np.log2(errors[0] / errors[1])
    assert abs(measured - order) < 0.1, errors
