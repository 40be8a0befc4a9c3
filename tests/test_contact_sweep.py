"""A MuJoCo contact setting as a sweep axis (``--param mujoco.NAME=START:STOP:STEP``): each row is
the same run as its setting given one point at a time, bit for bit, and the map names the axis."""

import dataclasses

import numpy as np
import pytest

import vibro
from vibro.cli.main import main
from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.options import ModelOptions
from vibro.errors import VibroError
from vibro.plots.maps import map_grid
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


INTEGRATORS = ("Euler", "implicitfast", "RK4")


def test_an_integrator_axis_is_its_points_one_at_a_time(tmp_path):
    config = SweepConfig(
        run=dataclasses.replace(_run(), transient=2.0),
        omega=OMEGA,
        param="mujoco.integrator",
        values=(0.0, 1.0, 2.0),
        categories=INTEGRATORS,
        nthread=1,
    )
    swept = run_sweep(config, progress=False)
    for row, integrator in enumerate(INTEGRATORS):
        run = dataclasses.replace(_run(integrator=integrator), transient=2.0)
        alone = run_sweep(SweepConfig(run=run, omega=OMEGA, nthread=1), progress=False)
        np.testing.assert_array_equal(swept.poincare[row], alone.poincare)
        np.testing.assert_array_equal(swept.period[row], alone.period)
    # the integrators differ: the axis is not a no-op
    assert np.nanmax(np.abs(swept.poincare[0] - swept.poincare[2])) > 1e-9
    out = tmp_path / "s.npz"
    swept.save(out)
    loaded = load_sweep(out)
    assert loaded.config == config and loaded.config.fingerprint() == config.fingerprint()
    assert [loaded.config.run_at(v).model.integrator for v in loaded.values] == list(INTEGRATORS)
    assert list(swept.to_xarray()["mujoco.integrator"].values) == list(INTEGRATORS)


def test_an_integrator_axis_on_the_command_line_and_its_map(tmp_path):
    out = tmp_path / "s.npz"
    argv = ["sweep", "--omega", "3.64", "--transient", "1", "--periods", "2", "--obstacle", "mujoco-default"]
    argv += [
        "--coarse-dt",
        "none",
        "--dt",
        "1e-4",
        "--param",
        "mujoco.integrator=RK4,Euler",
        "--out",
        str(out),
    ]
    assert main([*argv, "--quiet"]) == 0
    result = load_sweep(out)
    assert result.config.categories == ("RK4", "Euler") and result.values.tolist() == [0.0, 1.0]
    assert [result.config.run_at(v).model.integrator for v in result.values] == ["RK4", "Euler"]
    grid = map_grid(result)
    assert grid.categories == ("RK4", "Euler") and grid.param_title == "mujoco.integrator"
    assert main(["map", str(out), "--figure", str(tmp_path / "m.png")]) == 0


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
        (["--param", "mujoco.integrator=Euler,Verlet"], "unknown 'Verlet'; accepted: a comma list of Euler,"),
        (["--param", "mujoco.integrator=RK4,RK4"], "RK4 is given twice"),
        (["--param", "mujoco.integrator=RK4"], "--integrator"),
    ],
)
def test_bad_contact_axes_are_one_line(argv, words, capsys, tmp_path):
    code = main(["sweep", "--omega", "3.64", *argv, "--out", str(tmp_path / "s.npz")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and words in err, err


def test_a_categorical_axis_is_checked_in_the_python_api():
    config = vibro.sweep(omega=[3.64], param="mujoco.integrator", values="Euler,RK4", engine="mujoco",
                         obstacle="mujoco-default", dt=1e-4, coarse_dt=None, transient=0.5, periods=1,
                         progress=False).config  # fmt: skip
    assert config.categories == ("Euler", "RK4") and config.values == (0.0, 1.0)
    with pytest.raises(VibroError, match="its values are the indices 0, 1, ... of its categories"):
        SweepConfig(
            run=_run(), omega=OMEGA, param="mujoco.integrator", values=(0.0, 2.0), categories=INTEGRATORS
        )
    with pytest.raises(VibroError, match="takes numbers, not categories"):
        SweepConfig(run=_run(), omega=OMEGA, param="mujoco.dt", values=(0.0,), categories=("RK4",))
