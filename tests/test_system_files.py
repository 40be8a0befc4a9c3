"""System files: the shipped systems reproduce the hand-written built-ins they replaced, bit for bit.

``tests/data/builtin_runs.npz`` holds runs of both built-in systems (both engines, every obstacle
variant), recorded from the code before the system files (at commit 5fe8548, with the quarter
car's tyre and suspension stiffness summed before the division by m1, the assembly order the
files use: a change of <= 1.3e-14 m). Each config is run again from the shipped files.

Re-recorded since, on purpose: ``lle_running`` of the runs with an LLE, when the perturbations
became scale-free (Benettin's d0 and separations, and the tangent vectors, in units of the state
scale, ``vibro.lyapunov``). Over their short averaging (4 to 25 periods) the LLE moved by up to
0.1 1/s (vi_mj_contact_refined -0.453 -> -0.555, vi_ref_1.3 -0.399 -> -0.433): the initial
direction still weighs over so few periods. On the paper's 326-point exact sweep (100 periods)
no label changed (median |change| 0.018 1/s, 0.0036 among the chaotic points). Trajectories,
forces and section points are the built-ins' bit for bit.
"""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from vibro.simulate import RunConfig, simulate

GOLDEN = Path(__file__).parent / "data" / "builtin_runs.npz"


def _golden():
    with np.load(GOLDEN) as f:
        return json.loads(str(f["meta"])), json.loads(str(f["sha256"]))


META, DIGEST = _golden()


@pytest.mark.parametrize("name", sorted(META))
def test_a_shipped_system_reproduces_its_builtin_bit_for_bit(name):
    config = RunConfig.from_dict(META[name])  # an old config: the system by name, no description
    result = simulate(config)
    assert not result.failed, result.reason
    for key, digest in DIGEST[name].items():
        value = np.ascontiguousarray(getattr(result, key))
        assert hashlib.sha256(value.tobytes()).hexdigest() == digest, (name, key)
