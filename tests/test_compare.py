"""The contact-vs-penalty study: solver-parameter overrides, per-impact measures, ``vibro compare``."""

import numpy as np
import pytest

from vibro.errors import VibroError
from vibro.models import DEFAULT_SOLIMP, MIN_SOLIMP, ModelOptions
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
