"""The plan phase (``vibro._plan``): the CLI and the Python API refuse the same inputs before any
work, by the same rules: an existing output without force, a run estimated above the --yes limit,
NAME=VALUE text in one parser."""

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import vibro
from vibro import _plan
from vibro.attractors.basins import load_basins
from vibro.cli.main import main

SHORT = ["--engine", "reference", "--transient", "1", "--periods", "2"]
TINY_SWEEP = {
    "omega": "3.6:3.7:0.1",
    "engine": "reference",
    "transient": 1.0,
    "periods": 2,
    "progress": False,
}
TINY_MAP = ["basins", "--omega", "6", "--grid", "x2=-0.05:0.03:0.04,v2=-0.5:0.5:0.5", *SHORT, "--quiet"]


def one_line(capsys, argv) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("vibro: error:"), (code, err)
    return err


# -- the run-time estimate against --yes ------------------------------------------------------
@pytest.mark.parametrize(
    "argv, what",
    [
        # 6501 MuJoCo points of 150 s + 100 periods: 6.4 h of one core; main ran it (< 10^6 points)
        (["sweep", "--omega", "0.5:7:0.001"], "sweep"),
        # 201 x 201 MuJoCo basin runs at omega = 6: 5.3 h
        (["basins", "--omega", "6", "--grid", "x2=-0.05:0.03:0.0004,v2=-0.5:0.5:0.005"], "basins"),
    ],
)
def test_a_run_estimated_above_the_limit_is_refused_before_any_work(argv, what, tmp_path):
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "vibro", *argv, "--out", str(tmp_path / "o.npz")],
        capture_output=True,
        text=True,
        timeout=30,
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(Path(vibro.__file__).parents[1])},
    )
    assert time.perf_counter() - start < 30
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert done.stderr.startswith(f"vibro: error: {what}: estimated ") and " h of one core" in done.stderr
    assert "above the 1 h" in done.stderr and "--yes" in done.stderr and "fewer points" in done.stderr
    assert not any(tmp_path.iterdir())


def test_the_estimate_is_the_measured_cost_per_step():
    # 10 MuJoCo points at omega = 2 pi: (150 s + 100 s) / 3e-3 s coarse steps x 2.5e-5 s each
    config = vibro.SweepConfig(run=vibro.RunConfig(engine="mujoco", periods=100), omega=(2 * math.pi,) * 10)
    assert config.run.coarse_dt == 3e-3 and config.run.transient == 150.0
    assert _plan.sweep_seconds(config) == pytest.approx(10 * 250 / 3e-3 * _plan.STEP_SECONDS_COARSE)
    exact = vibro.SweepConfig(run=vibro.RunConfig(engine="reference", periods=100), omega=(2 * math.pi,))
    assert _plan.sweep_seconds(exact, 7) == pytest.approx(7 * 250 * _plan.PERIOD_SECONDS_EXACT)


def test_the_estimate_is_printed_unless_quiet(capsys, tmp_path):
    argv = ["sweep", "--omega", "3.6:3.7:0.1", *SHORT, "--threads", "1"]
    assert main([*argv, "--out", str(tmp_path / "a.npz")]) == 0
    err = capsys.readouterr().err
    assert "sweep: estimated " in err and "of one core (without --yes at most 1 h)" in err, err
    assert main([*argv, "--out", str(tmp_path / "b.npz"), "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_python_refuses_what_the_cli_refuses_and_yes_goes_on(monkeypatch):
    monkeypatch.setattr(_plan, "MAX_SECONDS_WITHOUT_YES", 1e-4)  # below the tiny sweep's estimate
    with pytest.raises(vibro.VibroError, match=r"sweep: estimated .* --yes") as info:
        vibro.sweep(**TINY_SWEEP)
    assert "\n" not in str(info.value)
    assert (vibro.sweep(**TINY_SWEEP, yes=True).status == "ok").all()


# -- Python overwrites where the CLI refuses ----------------------------------------------------
def test_python_sweep_refuses_an_existing_out_without_force(tmp_path):
    out = tmp_path / "s.npz"
    out.write_bytes(b"keep")
    with pytest.raises(vibro.VibroError, match="exists; give --resume to continue it or --force"):
        vibro.sweep(**TINY_SWEEP, out=out)
    assert out.read_bytes() == b"keep"
    vibro.sweep(**TINY_SWEEP, out=out, force=True)
    assert isinstance(vibro.load(out), vibro.SweepResult)


def test_python_basins_refuses_an_existing_out_without_force(tmp_path, capsys):
    out, figure = tmp_path / "b.npz", tmp_path / "b.png"
    assert main([*TINY_MAP, "--out", str(out), "--figure", str(figure)]) == 0
    config, before = load_basins(out).config, out.read_bytes()
    with pytest.raises(vibro.VibroError, match="exists; give --resume to continue it or --force"):
        vibro.basins(config, out=out, progress=False)
    assert out.read_bytes() == before
    assert vibro.basins(config, out=out, force=True, progress=False).status.size == 9


# -- one NAME=VALUE parser -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "option, bad",
    [("--param", "m1"), ("--initial-state", "x1=0,x2")],
)
def test_parameters_and_state_components_say_the_same(option, bad, capsys):
    field = option.removeprefix("--")
    argv = ["simulate", "--omega", "1.3", *SHORT]
    assert f"{field}: expected NAME=VALUE, got " in one_line(capsys, [*argv, option, bad])
    name = "m1" if field == "param" else "x1"
    assert f"{field} {name}: expected a number, got 'abc'" in one_line(capsys, [*argv, option, f"{name}=abc"])
    twice = ["--param", "m1=100", "--param", "m1=90"] if field == "param" else [option, "x1=0,x1=1"]
    assert f"{field}: {name} given twice" in one_line(capsys, [*argv, *twice])


def test_python_initial_state_by_name_is_the_cli_s(capsys):
    argv = ["simulate", "--omega", "3.64", *SHORT, "--initial-state", "x2=0.01,v2=0.1", "--json"]
    assert main(argv) == 0
    cli = json.loads(capsys.readouterr().out)["config"]["initial_state"]
    options = {"engine": "reference", "transient": 1.0, "periods": 2}
    run = vibro.simulate(omega=3.64, initial_state={"x2": 0.01, "v2": 0.1}, **options)
    assert run.config.initial_state == tuple(cli) == (0.0, 0.0, 0.01, 0.1)
    assert vibro.simulate(omega=3.64, initial_state="x2=0.01,v2=0.1", **options).config == run.config
    with pytest.raises(vibro.VibroError, match="initial-state: vibro-impact has no state component 'y1'"):
        vibro.simulate(omega=3.64, initial_state={"y1": 0.0}, **options)
