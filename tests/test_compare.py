"""The contact-vs-penalty study: solver-parameter overrides, per-impact measures, ``vibro compare``."""

import dataclasses

import numpy as np
import pytest
from conftest import vibro_impact
from rerun.chunk import RrdReader

from vibro.cli.main import main
from vibro.dynamics.simulate import RunConfig, simulate
from vibro.engines.mujoco.mjcf import build_model
from vibro.engines.mujoco.options import DEFAULT_SOLIMP, MIN_SOLIMP, ModelOptions
from vibro.errors import VibroError
from vibro.studies import contact as compare
from vibro.studies.contact import (
    Variant,
    contact_time,
    damped_restitution,
    energy_balance,
    impacts,
    read_csv,
    section_map_error,
    section_point,
    single_impact,
    variants,
)


def obstacle_solver(options: ModelOptions) -> tuple[np.ndarray, np.ndarray]:
    """(solref, solimp) MuJoCo compiled for the obstacle: the wall geom's, or x2's limit."""
    model = build_model(vibro_impact(), options)
    if options.obstacle == "limit":
        x2 = model.joint("x2").id
        return model.jnt_solref[x2], model.jnt_solimp[x2]
    wall = model.geom("obstacle_wall").id
    return model.geom_solref[wall], model.geom_solimp[wall]


@pytest.mark.parametrize(
    "options, solref, solimp",
    [
        (ModelOptions(), (-484260.0, 0.0), MIN_SOLIMP),  # tuned: c3 / m2 = 1000 c1 / 50 kg
        (ModelOptions(solref=(0.005, 0.5)), (0.005, 0.5), MIN_SOLIMP),
        (ModelOptions(obstacle="limit", solref=(-1e5, -10.0)), (-1e5, -10.0), MIN_SOLIMP),
        (
            ModelOptions(obstacle="mujoco-default", solimp=(0.5, 0.6, 0.01, 0.5, 2.0)),
            (0.02, 1.0),
            (0.5, 0.6, 0.01, 0.5, 2.0),
        ),
        (ModelOptions(obstacle="mujoco-default"), (0.02, 1.0), DEFAULT_SOLIMP),
    ],
)
def test_solver_override_reaches_the_model(options, solref, solimp):
    got_solref, got_solimp = obstacle_solver(options)
    np.testing.assert_allclose(got_solref, solref)
    np.testing.assert_allclose(got_solimp, solimp)


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"solref": (0.01, -1.0)}, "solref: expected timeconst,dampratio > 0"),
        ({"solref": (1.0,)}, "solref: expected 2 finite numbers"),
        ({"solimp": (0.9, 0.95, 0.001, 0.5, 0.5)}, "solimp: expected dmin"),
        ({"obstacle": "spring", "solref": (0.01, 1.0)}, "solref/solimp: the 'spring' obstacle"),
    ],
)
def test_bad_solver_override_is_a_one_line_error(kw, message):
    with pytest.raises(VibroError, match=message.replace("(", r"\(")):
        ModelOptions(**kw)


@pytest.fixture(scope="module")
def orbit_point():
    """A section point of the period-1 orbit at omega = 1.3 and its quarter-period index."""
    return section_point(1.3, transient=60.0)


@pytest.mark.parametrize("ctrl_phase, order", [(0.0, 1), (0.5, 2)])
def test_rk4_order_is_set_by_where_the_forcing_is_evaluated(orbit_point, ctrl_phase, order):
    # one period of RK4 from a point of the period-1 orbit against its exact image
    point, q0 = orbit_point
    errors = [
        section_map_error(
            1.3, point, q0, model=ModelOptions(timestep=dt, integrator="RK4"), ctrl_phase=ctrl_phase
        )
        for dt in (2e-3, 1e-3)
    ]
    measured = np.log2(errors[0] / errors[1])
    assert abs(measured - order) < 0.1, errors


# -- per-impact measures ------------------------------------------------------------------
def test_penalty_spring_impact_is_elastic_with_the_half_period_contact(paper):
    p = paper
    c3 = vibro_impact(p).stops[0].stiffness
    hit, *_ = single_impact(variants()["reference"])  # exact solution, sampled every 1e-4 s
    omega_c = np.sqrt(c3 / p["m2"])
    assert len(hit) == 1
    assert abs(hit.restitution[0] - 1.0) < 1e-9  # free-flight velocities before and after
    # entry and exit by Hermite interpolation of (x2, x2') between samples h = 1e-4 s apart
    assert abs(hit.duration[0] - contact_time(p)) < 1e-6  # pi sqrt(m2 / c3) = 4.5145 ms
    assert abs(hit.penetration[0] - 1.0 / omega_c) < 1e-8  # v / omega_c
    assert abs(hit.peak_force[0] / (c3 / omega_c) - 1) < 1e-4


def test_mujoco_spring_impact_matches_the_penalty_spring(paper):
    p = paper
    hit, *_ = single_impact(Variant(name="spring", model=ModelOptions(obstacle="spring", timestep=1e-5)))
    assert abs(hit.restitution[0] - 1.0) < 1e-4
    assert abs(hit.duration[0] - contact_time(p)) < 1e-5


@pytest.mark.parametrize("zeta", [0.05, 0.2])
def test_damped_direct_contact_restitution(zeta, paper):
    # direct solref (-c3 / m2, -b): m2 r'' = -c3 r - m2 b r', zeta = b / (2 omega_c)
    damping = 2 * zeta * np.sqrt(vibro_impact(paper).stops[0].stiffness / paper["m2"])
    model = ModelOptions(timestep=1e-5, contact_damping=damping)
    hit, *_ = single_impact(Variant(name="damped", model=model))
    kelvin_voigt, no_tension = damped_restitution(zeta)
    # MuJoCo's contact cannot pull: it ends once its force is 0, before r = 0
    assert abs(hit.restitution[0] - no_tension) < 1e-3
    assert abs(hit.restitution[0] - kelvin_voigt) < 2 * zeta**2  # the two differ at O(zeta^2)


def test_impacts_leave_out_contacts_cut_by_the_record():
    t = np.linspace(0.1, 1.1, 101)
    x2 = 0.03 + 0.01 * np.sin(2 * np.pi * 2 * t)  # in contact at both ends: those two are cut
    v2 = 0.01 * 2 * np.pi * 2 * np.cos(2 * np.pi * 2 * t)
    state = np.stack([0 * t, 0 * t, x2, v2], axis=1)
    hit = impacts(t, state, np.clip(x2 - 0.03, 0, None), 0.03)
    assert len(hit) == 1  # the contact in (0.5, 0.75) s
    np.testing.assert_allclose([hit.t_in[0], hit.t_out[0]], [0.5, 0.75], atol=1e-6)
    np.testing.assert_allclose(hit.restitution, 1.0, atol=1e-3)


def test_energy_balance_closes_for_the_exact_solution():
    config = RunConfig(engine="reference", omega=6.0, transient=5.0, periods=3, sample_dt=2e-4)
    run = simulate(config)
    spp = len(run.t) // len(run.poincare)
    balance = energy_balance(config.make_system(), 6.0, run.t, run.trajectory, spp)
    assert len(balance.work) == 2 and (balance.work > 0).all()
    assert np.all(np.abs(balance.residual) < 1e-5 * balance.work)


# -- the command --------------------------------------------------------------------------
def test_vibro_compare_writes_the_csv(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "--omega", "1.3", "--out-dir", str(out), "--variants", "contact,mujoco-default"]
    rrd = tmp_path / "all.rrd"
    code = main([*argv, "--transient", "10", "--periods", "1", "--lyapunov-time", "0", "--rrd", str(rrd)])
    assert code == 0
    paths = {chunk.entity_path for chunk in RrdReader(rrd).stream().to_chunks()}
    assert {f"/{name}/series/x2" for name in ("reference", "contact", "mujoco-default")} <= paths
    rows = read_csv(out / "compare.csv")
    assert [r.variant for r in rows] == ["contact", "mujoco-default"]
    assert rows[0].section_err_x2_m < 1e-5  # tuned contact follows the reference
    assert (out / "compare_omega1.3.png").is_file() and (out / "single_impact.csv").is_file()
    table = capsys.readouterr().out
    assert "mujoco-default" in table and "|dx2| m" in table


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--omega", "abc"], "omega: expected"),
        (["--omega", "0"], "omega: every value must be > 0"),
        (["--omega", "1.3", "--variants", "nope"], "variants: unknown 'nope'"),
        (["--omega", "1.3", "--out-dir", "/nonexistent/dir/x"], "out-dir: cannot write"),
        (["--omega", "1.3", "--periods", "x"], "expected an integer"),
        # 65001 omegas x 10 runs: the cost, estimated before any config of a run is built
        (["--omega", "0.5:7:0.0001"], "compare: estimated 764 h of one core, above the 1 h run"),
    ],
)
def test_vibro_compare_bad_input_is_one_line_exit_2(argv, message, capsys):
    assert main(["compare", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_compare_in_python_refuses_an_hour_without_yes():
    with pytest.raises(VibroError, match="compare: estimated .* h of one core"):
        compare.compare(np.arange(0.5, 7, 0.001), compare.variants())  # 6500 omegas x 10 runs: 76 h


def test_a_diverged_row_does_not_read_like_a_measured_one():
    chosen = {"reference": compare.variants()["reference"]}
    rows, _ = compare.compare([3.64], chosen, transient=5.0, periods=2, lyapunov_time=0.0)
    table = compare.format_table(rows)
    assert "DIVERGED" not in table
    diverged = dataclasses.replace(rows[0], status="diverged")
    assert "reference DIVERGED" in compare.format_table([diverged])
    assert "reference DIVERGED" in compare.format_table([diverged], markdown=True)
