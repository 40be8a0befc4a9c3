"""System files: the shipped systems reproduce the hand-written built-ins they replaced.

``tests/data/builtin_runs.npz`` holds runs of both built-in systems (both engines, every obstacle
variant), recorded from the code before the system files (at commit 5fe8548, with the quarter
car's tyre and suspension stiffness summed before the division by m1, the assembly order the
files use: a change of <= 1.3e-14 m). Each config is run again from the shipped files.

Re-recorded since, on purpose: ``lle_running`` of the runs with an LLE, when the perturbations
became scale-free (Benettin's d0 and separations, and the tangent vectors, in units of the state
scale, ``vibro.dynamics.lyapunov``). Over their short averaging (4 to 25 periods) the LLE moved by up to
0.1 1/s (vi_mj_contact_refined -0.453 -> -0.555, vi_ref_1.3 -0.399 -> -0.433): the initial
direction still weighs over so few periods. On the paper's 326-point exact sweep (100 periods)
no label changed (median |change| 0.018 1/s, 0.0036 among the chaotic points). Trajectories,
forces and section points were the built-ins' bit for bit in the environment that recorded them.

Re-recorded on purpose in 0.3.0: vi_mj_contact_refined, when the sampled kept part of a run
began to step its free flight in coarse steps (``vibro.engines.mujoco.engine.sampled_stepping``;
its dt 2.4965e-5 -> 2.4760e-5 s at omega = 1.3). Its section points moved by up to 1.1e-6 of the
state scale, towards the exact engine's (9.3e-7 -> 3.1e-7 of the scale from them), its LLE by
3.6e-6 1/s. (The refined passes that run to the quarter period left every sweep bit-identical.)

Since 0.2.0 the recorded arrays (trajectory and force every 50th sample, all section points and
running LLEs) are compared with tolerances, not hashes: bit identity holds only within one
environment, and a NumPy or MuJoCo update moves last bits (NumPy 2.4.6 moved the exact engine's,
which does not use MuJoCo). Measured against the record with NumPy 2.4.6 and MuJoCo 4.1.0: the
exact engine within 1.8e-11 of the state scale (the literal force's jump at the stop, after 36 s
and ~40 impacts; 1.4e-12 elsewhere), MuJoCo within 3.6e-15, the tangent LLEs within 2e-13 1/s and
the Benettin LLE within 4.4e-5 1/s.

The bounds. ``STATE_RTOL``, 1e-10 of the state scale for both engines: an event time is located
to a few ulp of t (1e-14 s at t = 30 s), which times the contact's rate (~1e3 1/s) is ~1e-11 of
the scale per impact, and a stable orbit does not amplify it; a MuJoCo change beyond that is a
change of its physics, which this test should flag. ``BENETTIN_ATOL``, 1e-3 1/s: Benettin's
separation is ``DEFAULT_D0`` = 1e-9 of the scale, so a last-bit change moves each renormalised
log by ~1e-16 / 1e-9 = 1e-7, amplified at each impact; it is a twentieth of the chaos threshold.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from vibro.dynamics.simulate import RunConfig, simulate
from vibro.systems.scales import state_scale

GOLDEN = Path(__file__).parent / "data" / "builtin_runs.npz"
ARRAYS = ("trajectory", "force", "poincare", "lle_running")
STRIDE = 50  # the recorded trajectory and force keep every 50th sample
STATE_RTOL = 1e-10  # of the state scale (trajectory, section points) and of the peak force
TANGENT_ATOL = 1e-10  # 1/s, a tangent LLE
BENETTIN_ATOL = 1e-3  # 1/s, a Benettin LLE


def _golden():
    with np.load(GOLDEN) as f:
        meta = json.loads(str(f["meta"]))
        return meta, {name: {key: f[f"{name}/{key}"] for key in ARRAYS} for name in meta}


META, RECORDED = _golden()


@pytest.mark.parametrize("name", sorted(META))
def test_a_shipped_system_reproduces_its_builtin(name):
    config = RunConfig.from_dict(META[name])  # an old config: the system by name, no description
    result = simulate(config)
    assert not result.failed, result.reason
    recorded = RECORDED[name]
    scale = state_scale(config.make_system())
    for key, stride in (("trajectory", STRIDE), ("poincare", 1)):
        value = getattr(result, key)[::stride]
        assert value.shape == recorded[key].shape, (name, key)
        err = np.max(np.abs(value - recorded[key]) / scale, initial=0.0)
        assert err <= STATE_RTOL, (name, key, err)
    force = result.force[::STRIDE]
    assert force.shape == recorded["force"].shape, name
    peak = max(float(np.abs(recorded["force"]).max(initial=0.0)), 1.0)
    assert np.max(np.abs(force - recorded["force"]), initial=0.0) <= STATE_RTOL * peak, name
    atol = BENETTIN_ATOL if config.method == "benettin" else TANGENT_ATOL
    np.testing.assert_allclose(result.lle_running, recorded["lle_running"], rtol=0, atol=atol, err_msg=name)
