"""The Python API (``vibro.__init__``): the CLI's defaults, typed results, and a light import."""

import json
import subprocess
import sys

import numpy as np
import pytest

import vibro
from vibro.cli.main import main


def test_import_vibro_leaves_matplotlib_rerun_and_distributed_unimported():
    code = "import sys, vibro; print([m for m in ('matplotlib', 'rerun', 'distributed') if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_simulate_at_omega_6_with_the_defaults_is_the_cli_bit_for_bit(capsys):
    # the defaults a user gets: MuJoCo, the system's stepping (2.5e-5 s at impacts, RK4 at 3e-3 s
    # in free flight), the 150 s transient, 20 periods; before 0.2.0 Python stepped at 1e-4 s
    result = vibro.simulate(omega=6.0)
    assert main(["simulate", "--omega", "6", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    np.testing.assert_array_equal(result.poincare, np.array(summary["poincare"]))
    assert result.config.to_dict() == summary["config"]
    assert result.config.model.timestep == 2.5e-5 and result.config.coarse_dt == 3e-3
    assert result.period == summary["period"] == 1


def test_sweep_defaults_are_the_cli_defaults(tmp_path):
    out = tmp_path / "cli.npz"
    argv = ["sweep", "--engine", "reference", "--omega", "3.6:3.7:0.05", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    cli = vibro.load(out)
    api = vibro.sweep(omega="3.6:3.7:0.05", engine="reference", progress=False)
    assert api.config.fingerprint() == cli.config.fingerprint()
    assert not api.config.lyapunov and api.config.run.periods == 100
    np.testing.assert_array_equal(api.poincare, cli.poincare)


def test_results_save_load_and_plot_into_a_given_ax(tmp_path):
    from matplotlib.figure import Figure

    run = vibro.simulate(omega=3.64, engine="reference", transient=20.0, periods=4)
    run.save(tmp_path / "run.npz")
    again = vibro.load(tmp_path / "run.npz")
    assert isinstance(again, vibro.RunResult) and again.config == run.config
    np.testing.assert_array_equal(again.poincare, run.poincare)
    assert again.period == run.period
    fig = Figure()
    ax = fig.subplots()
    assert run.plot(ax=ax) is fig
    swept = vibro.sweep(omega=[3.6, 3.64], engine="reference", transient=20.0, periods=8, progress=False)
    swept.save(tmp_path / "sweep.npz")
    assert isinstance(vibro.load(tmp_path / "sweep.npz"), vibro.SweepResult)
    assert isinstance(swept.plot(), Figure)


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: vibro.simulate(omega=1.3, engine="reference", peroids=3), "peroids"),
        (lambda: vibro.simulate(omega=-1.0, engine="reference"), "omega"),
        (lambda: vibro.sweep(omega="1:0:0.1", engine="reference"), "omega"),
        (lambda: vibro.simulate(omega=1.3, params={"m9": 1.0}), "m9"),
        (lambda: vibro.simulate(omega=1.3, model={"obstacle": "spring"}), "model"),
        (lambda: vibro.sweep(omega=[1.3], model=vibro.ModelOptions(), obstacle="spring"), "model"),
        (lambda: vibro.simulate(omega=1.3, description="x"), "description"),
    ],
)
def test_bad_options_are_one_line_naming_the_field(call, field):
    with pytest.raises(vibro.VibroError) as info:
        call()
    assert field in str(info.value) and "\n" not in str(info.value)


def test_model_options_given_whole_are_the_same_run_as_their_fields():
    whole = vibro.simulate(
        omega=1.3,
        model=vibro.ModelOptions(obstacle="mujoco-default", solref=(0.5, 0.003)),
        transient=1.0,
        periods=2,
    )
    fields = vibro.simulate(
        omega=1.3, obstacle="mujoco-default", solref=(0.5, 0.003), transient=1.0, periods=2
    )
    assert whole.config == fields.config
    np.testing.assert_array_equal(whole.poincare, fields.poincare)


def test_load_refuses_what_is_not_a_result(tmp_path):
    text = tmp_path / "notes.npz"
    text.write_text("not a zip")
    with pytest.raises(vibro.VibroError, match="not a vibro"):
        vibro.load(text)


def test_to_xarray_labels_the_dimensions_by_the_system():
    xarray = pytest.importorskip("xarray")
    swept = vibro.sweep(
        omega=[3.6, 3.64],
        engine="reference",
        param="B",
        values=[0.02, 0.03],
        transient=20.0,
        periods=8,
        progress=False,
    )
    ds = swept.to_xarray()
    assert isinstance(ds, xarray.Dataset)
    assert ds["poincare"].dims == ("B", "omega", "point", "state")
    assert list(ds["state"].values) == ["x1", "x1'", "x2", "x2'"] and ds["B"].attrs["units"] == "m"
    np.testing.assert_array_equal(ds["poincare"].sel(B=0.03, omega=3.64).values, swept.poincare[1, 1])
    run = vibro.simulate(omega=3.64, engine="reference", transient=20.0, periods=4)
    assert run.to_xarray()["trajectory"].dims == ("time", "state")


def test_every_result_file_says_what_made_it(tmp_path):
    from vibro._files import read_npz

    vibro.simulate(omega=3.64, engine="reference", transient=5.0, periods=2).save(tmp_path / "run.npz")
    vibro.sweep(
        omega=[3.64], engine="reference", transient=5.0, periods=4, out=tmp_path / "s.npz", progress=False
    )
    grid = ["--grid", "x2=-0.02:0.0:0.02,v2=0:0.1:0.1", "--engine", "reference", "--transient", "5"]
    files = ["--out", str(tmp_path / "b.npz"), "--figure", str(tmp_path / "b.png"), "--quiet"]
    assert main(["basins", "--omega", "6", *grid, *files]) == 0
    argv = ["continue", "--omega-bounds", "3.6:3.62", "--omega", "3.61", "--max-period", "1"]
    assert main([*argv, "--out-dir", str(tmp_path / "c")]) == 0
    for path in ("run.npz", "s.npz", "b.npz", "c/branches.npz"):
        made = read_npz(tmp_path / path, "file", ())["meta"]["made_by"]
        assert made["vibro"] == vibro.__version__ and set(made) == {
            "vibro",
            "mujoco",
            "numpy",
            "python",
            "platform",
        }


def test_resume_refuses_a_file_of_another_mujoco(tmp_path, capsys, monkeypatch):
    import importlib

    import vibro._version

    out = tmp_path / "s.npz"
    argv = ["sweep", "--omega", "3.6:3.7:0.05", "--engine", "reference", "--transient", "5", "--periods", "4"]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    real = vibro._version.made_by
    module = importlib.import_module("vibro.jobs.checkpoint")
    monkeypatch.setattr(module, "made_by", lambda: {**real(), "mujoco": "9.9.9"})
    assert main([*argv, "--out", str(out), "--quiet", "--resume"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "made with mujoco" in err and "9.9.9" in err
