"""The command line: JSON and npz contracts, and one-line errors for every bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from vibro.cli.main import main
from vibro.dynamics.simulate import load_run, simulate


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--omega", "0"], "omega"),
        (["--omega", "-1.3"], "omega"),
        (["--omega", "nan"], "omega"),
        (["--omega", "abc"], "omega"),
        (["--omega", "1.3", "--param", "m1=-100"], "m1"),
        (["--omega", "1.3", "--param", "m2=0"], "m2"),
        (["--omega", "1.3", "--param", "c1=nan"], "c1"),
        (["--omega", "1.3", "--param", "mass=3"], "mass"),
        (["--omega", "1.3", "--param", "B"], "B"),
        (["--omega", "1.3", "--periods", "-3"], "periods"),
        (["--omega", "1.3", "--transient", "-1"], "transient"),
        (["--omega", "1.3", "--dt", "-1e-4"], "dt"),
        (["--omega", "1.3", "--dt", "0"], "dt"),
        (["--omega", "1.3", "--engine", "bullet"], "engine"),
        (["--omega", "1.3", "--obstacle", "glue"], "obstacle"),
        (["--omega", "1.3", "--integrator", "leapfrog"], "integrator"),
        (["--omega", "1.3", "--obstacle-force", "literal"], "obstacle-force"),
        (["--omega", "1.3", "--out", "/nonexistent-dir/run.npz"], "out"),
        (["--omega", "1.3", "--initial-state", "1,2"], "initial-state"),
    ],
)
def test_bad_input_is_one_line_naming_the_field(capsys, argv, field):
    code, out, err = run_cli(capsys, "simulate", *argv)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("vibro: error:")
    assert field in err
    assert "Traceback" not in err


def test_malformed_mjcf_is_one_line(capsys, tmp_path):
    bad = tmp_path / "model.xml"
    bad.write_text("<mujoco><worldbody>")
    code, _, err = run_cli(capsys, "simulate", "--omega", "1.3", "--model", str(bad))
    assert code == 2 and err.count("\n") == 1 and "model" in err


def test_no_traceback_from_a_subprocess():
    proc = subprocess.run(
        [sys.executable, "-m", "vibro", "simulate", "--omega", "-2"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "omega" in proc.stderr


def test_json_and_npz_contract(capsys, tmp_path):
    out = tmp_path / "run.npz"
    code, stdout, _ = run_cli(
        capsys,
        "simulate",
        "--engine",
        "reference",
        "--omega",
        "1.3",
        "--transient",
        "60",
        "--periods",
        "5",
        "--lyapunov",
        "--lyapunov-time",
        "20",
        "--json",
        "--out",
        str(out),
    )
    assert code == 0
    summary = json.loads(stdout)
    assert len(summary["poincare"]) == 5 and len(summary["poincare"][0]) == 4
    assert isinstance(summary["lle"], float) and summary["lle"] < 0
    assert summary["status"] == "ok"
    result = load_run(out)
    config = result.config
    np.testing.assert_array_equal(result.poincare, np.array(summary["poincare"]))
    assert result.trajectory.shape[1] == 4
    # the file reproduces the run
    again = simulate(config)
    np.testing.assert_array_equal(again.poincare, result.poincare)
    assert again.lle == summary["lle"]


def test_diverged_run_is_reported(capsys):
    code, stdout, _ = run_cli(
        capsys,
        "simulate",
        "--omega",
        "6",
        "--coarse-dt",
        "none",
        "--transient",
        "10",
        "--periods",
        "2",
        "--initial-state",
        "0,0,0,1e6",
        "--json",
    )
    summary = json.loads(stdout)
    assert code == 1
    assert summary["status"] == "diverged" and summary["reason"]
    assert summary["poincare"] == []


def test_version_and_exit_codes_in_help(capsys):
    import vibro

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.strip() == f"vibro {vibro.__version__}"
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "exit codes: 0 done; 1" in capsys.readouterr().out
