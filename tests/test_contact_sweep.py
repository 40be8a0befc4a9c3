"""A MuJoCo contact setting as a sweep axis (``--param mujoco.NAME=START:STOP:STEP``): each row is
the same run as its setting given one point at a time, bit for bit, and the map names the axis."""

import numpy as np
import pytest

from vibro.cli.main import main
from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.options import ModelOptions
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.result import load_sweep
from vibro.sweeps.run import run_sweep

OMEGA = (3.64, 6.0)
TIMECONST = (0.002, 0.005)


def _run(**model) -> RunConfig:
    return RunConfig(
        engine="mujoco",
        model=ModelOptions(obstacle="mujoco-default", timestep=1e-4, **model),
        coarse_dt=None,
        transient=20.0,
        periods=8,
    )


def test_a_timeconst_axis_is_its_points_one_at_a_time():
    swept = run_sweep(
        SweepConfig(run=_run(), omega=OMEGA, param="mujoco.timeconst", values=TIMECONST, nthread=1),
        progress=False,
    )
    for row, timeconst in enumerate(TIMECONST):
        alone = run_sweep(
            SweepConfig(run=_run(solref=(timeconst, 1.0)), omega=OMEGA, nthread=1), progress=False
        )
        np.testing.assert_array_equal(swept.poincare[row], alone.poincare)
        np.testing.assert_array_equal(swept.period[row], alone.period)
    # a softer contact moves the section points: the axis is not a no-op
    assert np.nanmax(np.abs(swept.poincare[0] - swept.poincare[1])) > 1e-6


def test_a_solimp_and_dt_axis_and_the_map_labels(tmp_path):
    out = tmp_path / "s.npz"
    argv = ["sweep", "--omega", "3.64", "--transient", "5", "--periods", "4", "--obstacle", "mujoco-default"]
    argv += ["--coarse-dt", "none", "--param", "mujoco.dt=1e-4,2e-4", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    result = load_sweep(out)
    assert [run.model.timestep for run in map(result.config.run_at, result.values)] == [1e-4, 2e-4]
    assert result.config.param_unit == "s"
    assert main(["map", str(out), "--figure", str(tmp_path / "m.png")]) == 0
    config = SweepConfig(run=_run(), omega=OMEGA, param="mujoco.dmax", values=(0.95, 0.99))
    assert config.run_at(0.99).model.solimp[1] == 0.99


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--param", "mujoco.timeconst=0.01"], "sweep axis"),
        (["--param", "mujoco.stiffness=1:2:1"], "not a MuJoCo setting"),
        (["--param", "mujoco.timeconst=1e-6:2e-6:1e-6"], "below 2 dt"),
        (["--param", "mujoco.dt=1e-4:2e-4:1e-4", "--engine", "reference"], "needs --engine mujoco"),
    ],
)
def test_bad_contact_axes_are_one_line(argv, words, capsys, tmp_path):
    code = main(["sweep", "--omega", "3.64", *argv, "--out", str(tmp_path / "s.npz")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and words in err, err
