"""System files: the shipped systems reproduce the hand-written built-ins they replaced, bit for bit.

``tests/data/builtin_runs.npz`` holds runs of both built-in systems (both engines, every obstacle
variant), recorded from the code before the system files (at commit 5fe8548, with the quarter
car's tyre and suspension stiffness summed before the division by m1, the assembly order the
files use: a change of <= 1.3e-14 m). Each config is run again from the shipped files.

Re-recorded since, on purpose: the ``lle_running`` of the two Benettin runs (vi_mj_contact_refined,
vi_ref_5.0_benettin), when the twin's separation became scale-free (d0 and the distance in units
of the state scale, ``vibro.lyapunov``). Over their 10 s of averaging the LLE moved from -0.453
to -0.555 1/s and from -0.172 to -0.258 1/s: the initial direction still weighs over so few
periods. Their trajectories and section points are the built-ins' bit for bit.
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
