"""MuJoCo's contact settings on every MuJoCo command (--solref, --solimp, --integrator, --dt,
--coarse-dt): checked in one line, stored in the result's config, and applied to the model."""

import json

import mujoco
import numpy as np
import pytest

from vibro.cli.main import main
from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.mjcf import build_model
from vibro.errors import VibroError
from vibro.studies.contact import select, variants

SHORT = ["--omega", "3.64", "--transient", "1", "--periods", "1"]


@pytest.mark.parametrize(
    "command, extra",
    [
        ("simulate", []),
        ("sweep", ["--quiet"]),
        ("basins", ["--grid", "x2=-0.02:0:0.02,v2=0:0.1:0.1", "--quiet"]),
        ("replay", []),
    ],
)
@pytest.mark.parametrize(
    "option, value, words",
    [
        ("--solref", "0.01", "TIMECONST,DAMPRATIO"),
        ("--solref", "0.01,-1", "solref"),
        ("--solref", "1e-5,1", "below 2 dt"),  # MuJoCo would clamp it to 2 dt without a word
        ("--solimp", "0.9,0.95,0.001,0.5", "DMIN,DMAX,WIDTH,MID,POWER"),
        ("--solimp", "0.9,1.5,0.001,0.5,2", "solimp"),
        ("--integrator", "Verlet", "integrator"),
    ],
)
def test_bad_contact_settings_are_one_line(command, extra, option, value, words, capsys, tmp_path):
    outputs = {
        "simulate": [],
        "sweep": ["--out", str(tmp_path / "s.npz")],
        "replay": ["--rrd", str(tmp_path / "r.rrd")],
        "basins": ["--out", str(tmp_path / "b.npz"), "--figure", str(tmp_path / "b.png")],
    }
    argv = [command, *SHORT, *extra, *outputs[command], option, value]
    if command == "basins":
        argv.remove("--transient")
        argv.remove("1")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert not any(tmp_path.iterdir())


def test_solref_on_a_spring_stop_is_refused(capsys):
    assert main(["simulate", *SHORT, "--obstacle", "spring", "--solref", "0.01,1"]) == 2
    assert "the 'spring' obstacle (a tendon spring) has no solver options" in capsys.readouterr().err


def test_contact_settings_are_stored_and_applied(capsys, tmp_path):
    argv = ["simulate", *SHORT, "--solref", "0.004,0.5", "--solimp", "0.8,0.9,0.002,0.5,2", "--json"]
    assert main([*argv, "--integrator", "implicitfast"]) == 0
    config = RunConfig.from_dict(json.loads(capsys.readouterr().out)["config"])
    assert config.model.solref == (0.004, 0.5) and config.model.solimp == (0.8, 0.9, 0.002, 0.5, 2.0)
    model = build_model(config.make_system(), config.model)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    contact = [
        model.geom_solref[i] for i in range(model.ngeom) if model.geom_contype[i] or model.geom_conaffinity[i]
    ]
    assert any(np.allclose(s, (0.004, 0.5)) for s in contact) or np.allclose(model.pair_solref, (0.004, 0.5))
    out = tmp_path / "s.npz"
    assert main(["sweep", *SHORT, "--solref", "0.004,0.5", "--out", str(out), "--quiet"]) == 0
    from vibro.sweeps.result import load_sweep

    assert load_sweep(out).config.run.model.solref == (0.004, 0.5)


def test_compare_takes_any_standard_solref():
    chosen = select(["std-0.01-1", "contact"], variants(dt=2.5e-5))
    assert chosen["std-0.01-1"].model.solref == (0.01, 1.0) and chosen["std-0.01-1"].model.timestep == 2.5e-5
    for bad in ("std-0.01", "std-a-1", "std-0-1", "other-0.01-1"):
        with pytest.raises(VibroError, match="variants"):
            select([bad], variants())
