"""Comparing two sweeps at their common resolution: a period split below the coarser engine's
tolerance is not a disagreement."""

import numpy as np

from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.options import ModelOptions
from vibro.sweeps.classify import agreement, coarsened_period
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.result import SweepResult


def orbit_sweep(engine: str, splits: list[float], period: int) -> SweepResult:
    """A 1-D sweep of len(splits) points, each a period-``period`` cycle: a period // 2 orbit,
    doubled, its second round ``splits[i]`` m off in x2."""
    n, count = len(splits), 4 * period
    j = np.arange(count)
    points = np.zeros((n, count, 4))
    for i, split in enumerate(splits):
        half = period // 2
        points[i, :, 2] = 0.01 * (j % half) + split * ((j // half) % 2)
    run = RunConfig(engine=engine, model=ModelOptions(timestep=2.5e-5), periods=count)
    return SweepResult(
        config=SweepConfig(run=run, omega=tuple(1.0 + np.arange(n)), lyapunov=True),
        poincare=points,
        count=np.full(n, count),
        lle=np.full(n, -0.1),
        status=np.full(n, "ok", dtype="<U8"),
        message=np.full(n, "", dtype=object),
        period=np.full(n, period),
        dt=np.full(n, np.nan),
        sim_time=np.zeros(n),
        wall_time=0.0,
    )


def test_a_period_split_below_the_tolerance_is_coarsened_to_its_divisor():
    result = orbit_sweep("reference", [1e-5, 1e-3], 4)
    np.testing.assert_array_equal(coarsened_period(result, np.full(4, 2.3e-5)), [2, 4])
    np.testing.assert_array_equal(coarsened_period(result, np.full(4, 1e-6)), [4, 4])


def test_agreement_is_judged_at_the_coarser_engines_tolerance():
    # the exact engine resolves a period-4 orbit split by 1e-5 m; MuJoCo at dt = 2.5e-5 s
    # (label tolerance 2.3e-5 m) sees period 2. A split of 1e-3 m both see
    exact = orbit_sweep("reference", [1e-5, 1e-3], 4)
    mujoco = orbit_sweep("mujoco", [0.0, 1e-3], 4)
    mujoco.period[0] = 2
    agree = agreement(mujoco, exact)
    assert agree.same.all() and agree.same_category.all()
    assert agree.labels[1].tolist() == ["period-2", "period-4"]
    mujoco.period[1] = 3  # a real disagreement stays one
    assert agreement(mujoco, exact).same.tolist() == [True, False]
