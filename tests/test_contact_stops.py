"""Per-stop contact settings (``--solref STOP=T,D``, ``ModelOptions.stop_solref``), the direct
(-stiffness, -damping) solref form, ``vibro compare``'s solver variants and system-named columns,
and ``vibro continue``'s refusal of MuJoCo's map."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import vibro
from vibro.cli.main import main
from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.mjcf import build_model
from vibro.engines.mujoco.options import DEFAULT_SOLIMP, MIN_SOLIMP, ModelOptions
from vibro.errors import VibroError
from vibro.studies import contact as compare
from vibro.sweeps.result import load_sweep
from vibro.systems.registry import load_system

ABSORBER = str(Path(__file__).parents[1] / "docs" / "systems" / "absorber.toml")
SHORT = ["--omega", "31", "--transient", "1", "--periods", "1"]


def _geom_solver(model, geom: str) -> tuple[np.ndarray, np.ndarray]:
    return model.geom(geom).solref, model.geom(geom).solimp


def test_a_stop_setting_is_stored_and_written_into_that_stop_only(capsys):
    argv = ["simulate", "--system", ABSORBER, *SHORT, "--obstacle", "mujoco-default", "--json"]
    argv += [
        "--solref",
        "0.01,1",
        "--solref",
        "stop_in=0.005,0.5",
        "--solimp",
        "stop_out=0.8,0.9,0.002,0.5,2",
    ]
    assert main(argv) == 0
    config = RunConfig.from_dict(json.loads(capsys.readouterr().out)["config"])
    assert config.model.solref == (0.01, 1.0)
    assert config.model.stop_solref == (("stop_in", (0.005, 0.5)),)
    assert config.model.stop_solimp == (("stop_out", (0.8, 0.9, 0.002, 0.5, 2.0)),)
    model = build_model(config.make_system(), config.model)
    for geom in ("stop_in_pad", "stop_in_bumper"):
        np.testing.assert_array_equal(_geom_solver(model, geom)[0], (0.005, 0.5))
        np.testing.assert_array_equal(_geom_solver(model, geom)[1], DEFAULT_SOLIMP)
    for geom in ("stop_out_pad", "stop_out_bumper"):
        np.testing.assert_array_equal(_geom_solver(model, geom)[0], (0.01, 1.0))
        np.testing.assert_array_equal(_geom_solver(model, geom)[1], (0.8, 0.9, 0.002, 0.5, 2.0))


def test_a_stop_setting_reaches_a_limit_and_the_sweep_file(tmp_path):
    options = ModelOptions(obstacle="limit", stop_solref={"stop_out": (-2e5, -3.0)})
    system = RunConfig(system=ABSORBER, model=options).make_system()
    model = build_model(system, options)
    tuned = -system.stops[1].stiffness * (1 / 10 + 1 / 1)  # k (1/m1 + 1/m2): the other stop's own
    out_limit, in_limit = model.tendon("stop_out_limit").id, model.tendon("stop_in_limit").id
    np.testing.assert_array_equal(model.tendon_solref_lim[out_limit], (-2e5, -3.0))
    np.testing.assert_allclose(model.tendon_solref_lim[in_limit], (tuned, 0.0))
    np.testing.assert_array_equal(model.tendon_solimp_lim[in_limit], MIN_SOLIMP)
    out = tmp_path / "s.npz"
    argv = ["sweep", "--system", ABSORBER, *SHORT, "--solref", "stop_out=0.004,1", "--out", str(out)]
    assert main([*argv, "--quiet"]) == 0
    assert load_sweep(out).config.run.model.stop_solref == (("stop_out", (0.004, 1.0)),)
    toml = tmp_path / "s.toml"
    toml.write_text(f'system = "{ABSORBER}"\nomega = 31\ntransient = 1\nperiods = 1\nout = "{out}"\n'
                    "[stop_solimp]\nstop_in = [0.8, 0.9, 0.002, 0.5, 2]\n")  # fmt: skip
    assert main(["sweep", "--config", str(toml), "--quiet", "--force"]) == 0
    assert load_sweep(out).config.run.model.stop_solimp == (("stop_in", (0.8, 0.9, 0.002, 0.5, 2.0)),)


def test_the_python_api_takes_stop_settings_and_keeps_them_in_one_order():
    a = ModelOptions(stop_solref={"stop_out": (0.01, 1), "stop_in": (0.02, 1)})
    b = ModelOptions(stop_solref=[("stop_in", [0.02, 1.0]), ("stop_out", (0.01, 1.0))])
    assert a == b and a.stop_solref == (("stop_in", (0.02, 1.0)), ("stop_out", (0.01, 1.0)))
    run = vibro.simulate(ABSORBER, omega=31, transient=0.5, periods=1, stop_solref={"stop_in": (0.01, 1)})
    assert run.config.model.stop_solref == (("stop_in", (0.01, 1.0)),)
    with pytest.raises(VibroError, match=r"solref obstacle: no such stop; accepted: stop_out, stop_in"):
        RunConfig(system=ABSORBER, model=ModelOptions(stop_solref={"obstacle": (0.01, 1)}))


@pytest.mark.parametrize("command", ["simulate", "sweep", "basins", "replay"])
@pytest.mark.parametrize(
    "option, value, words",
    [
        ("--solref", "nope=0.01,1", "solref nope: no such stop; accepted: stop_out, stop_in"),
        ("--solref", "stop_in=0.01,-1", "solref stop_in: expected timeconst,dampratio > 0"),
        ("--solref", "stop_in=1e-7,1", "solref stop_in: timeconst 1e-07 s is below 2 dt"),
        ("--solimp", "stop_out=0.9,1.5,0.001,0.5,2", "solimp stop_out: expected dmin, dmax in (0, 1)"),
        ("--solimp", "stop_out=0.9,0.95", "[STOP=]DMIN,DMAX,WIDTH,MID,POWER"),
        ("--solref", "=0.01,1", "[STOP=]TIMECONST,DAMPRATIO"),
    ],
)
def test_bad_stop_settings_are_one_line(command, option, value, words, capsys, tmp_path):
    outputs = {
        "simulate": [],
        "sweep": ["--out", str(tmp_path / "s.npz"), "--quiet"],
        "replay": ["--rrd", str(tmp_path / "r.rrd")],
        "basins": ["--grid", "x2=-0.002:0:0.002,v2=0:0.1:0.1", "--out", str(tmp_path / "b.npz"), "--quiet"],
    }
    argv = [command, "--system", ABSORBER, *SHORT, *outputs[command], option, value]
    if command == "basins":
        argv[argv.index("--transient") : argv.index("--transient") + 2] = []
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert not any(tmp_path.iterdir())


def test_a_setting_given_twice_is_one_line(capsys):
    argv = [
        "simulate",
        "--system",
        ABSORBER,
        *SHORT,
        "--solref",
        "stop_in=0.01,1",
        "--solref",
        "stop_in=0.02,1",
    ]
    assert main(argv) == 2
    assert capsys.readouterr().err.strip().endswith("solref: given twice for stop_in")


def test_the_direct_solref_form_is_the_tuned_contact_bit_for_bit(capsys):
    """-stiffness,-damping (1/s^2, 1/s) as the contact variant tunes it (c3 / m2 = 484260, no
    damping): the same run; and mixed signs, MuJoCo's "mixed solref format", are refused."""
    argv = ["simulate", "--omega", "3.64", "--transient", "2", "--periods", "2", "--json"]
    assert main(argv) == 0
    tuned = json.loads(capsys.readouterr().out)
    assert main([*argv, "--solref=-484260,0"]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert direct["config"]["model"]["solref"] == [-484260.0, 0.0]
    assert direct["poincare"] == tuned["poincare"]
    assert main([*argv, "--solref", "obstacle=-484260,-10"]) == 0
    damped = json.loads(capsys.readouterr().out)
    assert damped["config"]["model"]["stop_solref"] == [["obstacle", [-484260.0, -10.0]]]
    assert damped["poincare"] != tuned["poincare"]
    for bad in ("--solref=-484260,10", "--solref=0,-10"):
        assert main([*argv, bad]) == 2
        assert "-stiffness < 0,-damping <= 0" in capsys.readouterr().err


def test_a_stop_solref_changes_the_restitution_of_that_stop_only():
    """The absorber's two stops on MuJoCo's default contact: dampratio 0.2 on stop_in alone moves
    stop_in's restitution and leaves stop_out's as it is."""
    omega, params = [31.0], load_system(ABSORBER).parameters
    base = ModelOptions(obstacle="mujoco-default", timestep=1e-4, solref=(0.005, 1.0))
    softer = dataclasses.replace(base, stop_solref={"stop_in": (0.005, 0.2)})
    chosen = {
        "both": compare.Variant(name="both", model=base),
        "in": compare.Variant(name="in", model=softer),
    }
    e = {}
    for stop in ("stop_out", "stop_in"):
        rows, _ = compare.compare(
            omega,
            chosen,
            system=ABSORBER,
            params=params,
            transient=2.0,
            periods=3,
            lyapunov_time=0,
            stop=stop,
        )
        e[stop] = {row.variant: row.restitution_mean for row in rows}
        assert all(row.stop == stop for row in rows)
    assert e["stop_in"]["in"] > e["stop_in"]["both"] + 0.2  # less damping: a livelier rebound
    assert abs(e["stop_out"]["in"] - e["stop_out"]["both"]) < 0.05 * e["stop_out"]["both"]


@pytest.mark.parametrize(
    "name, solref, solimp",
    [
        ("std-0.01-1", (0.01, 1.0), DEFAULT_SOLIMP),
        ("std-1e-2-0.5", (0.01, 0.5), DEFAULT_SOLIMP),
        ("imp-0.95-0.99-1e-3", None, (0.95, 0.99, 0.001, 0.5, 2.0)),
        ("imp-0.8-0.9-0.002-0.4-3", None, (0.8, 0.9, 0.002, 0.4, 3.0)),
        ("std-0.005-0.5+imp-0.9-0.95-0.001", (0.005, 0.5), (0.9, 0.95, 0.001, 0.5, 2.0)),
    ],
)
def test_compare_takes_solver_variants(name, solref, solimp):
    variant = compare.select([name], compare.variants(dt=2.5e-5))[name]
    assert variant.model.obstacle == "mujoco-default" and variant.model.timestep == 2.5e-5
    assert variant.model.solref == solref and (variant.model.solimp or DEFAULT_SOLIMP) == solimp


@pytest.mark.parametrize(
    "name, words",
    [
        ("imp-0.9-1.5-0.001", "solimp: expected dmin, dmax in (0, 1)"),
        ("imp-0.9-0.95", "expected imp-DMIN-DMAX-WIDTH[-MID-POWER]"),
        ("std-0.01-1+std-0.02-1", "once"),
        ("std-1e-6-1", "below 2 dt"),
        ("soft-1-2", "unknown 'soft-1-2'"),
    ],
)
def test_bad_compare_variants_are_one_line(name, words, capsys):
    assert main(["compare", "--omega", "3", "--dt", "1e-4", "--variants", name]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "variants: " in err and words in err, err


def test_compare_names_its_columns_for_the_system(tmp_path, capsys):
    system = tmp_path / "absorber_x1.toml"
    system.write_text(Path(ABSORBER).read_text().replace('plotted = "x2"', 'plotted = "x1"'))
    argv = ["compare", "--system", str(system), "--omega", "31", "--variants", "contact", "--stop", "stop_in"]
    assert main([*argv, "--transient", "1", "--periods", "2", "--lyapunov-time", "0"]) == 0
    header, row = capsys.readouterr().out.splitlines()[:2]
    assert "|dx1| m" in header and "|dx2|" not in header and "stop" in header.split()
    assert "stop_in" in row.split()
    assert main([*argv[:-1], "nope"]) == 2
    assert "stop: no stop 'nope' in absorber; accepted: stop_out, stop_in" in capsys.readouterr().err


def test_continue_refuses_mujoco_in_one_line_saying_why(tmp_path, capsys):
    out = tmp_path / "orbits"
    assert (
        main(
            ["continue", "--engine", "mujoco", "--omega", "3", "--omega-bounds", "2:4", "--out-dir", str(out)]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "piecewise affine" in err and "vibro.orbits.locate" in err, err
    assert not out.exists()
