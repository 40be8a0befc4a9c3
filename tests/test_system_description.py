"""Systems written as files: one-line errors, an N-DOF system against the exact engine, units.

- A bad system file (or parameter) is one line naming the key, never a traceback.
- A 3-DOF chain with two stops (one on a mass, one between two masses): MuJoCo's section points
  on a periodic orbit against the exact engine's, to the seed's tolerance in state-scale units.
- The seed's oscillator in SI and with lengths and times scaled by 10^3: the same labels, and
  the section points scaled (positions by 10^3, velocities unchanged).
"""

from pathlib import Path

import numpy as np
import pytest

from vibro.cli.main import main
from vibro.dynamics.poincare import detect_period, label_tolerance, stroboscopic
from vibro.dynamics.simulate import RunConfig, simulate
from vibro.engines.mujoco.engine import MujocoEngine
from vibro.engines.mujoco.mjcf import build_model, system_stepping
from vibro.engines.mujoco.options import ModelOptions
from vibro.engines.reference import ReferenceEngine
from vibro.errors import VibroError
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.run import run_sweep
from vibro.systems.description import parse_system
from vibro.systems.oscillator import ImpactOscillator
from vibro.systems.registry import load_system
from vibro.systems.scales import default_transient, lle_tolerance, state_scale

DOCS_SYSTEMS = sorted((Path(__file__).parent.parent / "docs" / "systems").glob("*.toml"))

THREE_DOF = """
name = "three-dof"
plotted = "x3"
[parameters]
m = 2.0
k = 4000.0
c = 8.0
F = 30.0
gap3 = 0.012
gap12 = 0.008
k_stop = 4.0e6
[[mass]]
name = "x1"
mass = "m"
[[mass]]
name = "x2"
mass = "m"
[[mass]]
name = "x3"
mass = "0.5 * m"
[[spring]]
between = ["x1", "ground"]
stiffness = "k"
[[spring]]
between = ["x2", "x1"]
stiffness = "k"
[[spring]]
between = ["x3", "x2"]
stiffness = "0.5 * k"
[[damper]]
between = ["x1", "ground"]
damping = "c"
[[damper]]
between = ["x3", "x2"]
damping = "c"
[[force]]
on = "x3"
amplitude = "F"
[[stop]]
name = "wall"
on = "x3"
gap = "gap3"
stiffness = "k_stop"
[[stop]]
name = "bumper"
between = ["x1", "x2"]
gap = "gap12"
stiffness = "k_stop"
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "system.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda t: t + '\ncolour = "red"\n', "colour"),  # an unknown key
        (lambda t: t.replace('name = "x1"\nmass = "m"', 'name = "x1"\nmass = -2.0'), "mass[1].mass"),
        (lambda t: t.replace('between = ["x2", "x1"]', 'between = ["x2", "x9"]'), "spring[2].between"),
        (lambda t: t.replace('gap = "gap3"\n', ""), "stop[1]: no gap"),
        (lambda t: t.replace('name = "wall"', 'name = "wall"\nwidth = 1'), "stop[1]: unknown key 'width'"),
        (lambda t: t.replace('stiffness = "k_stop"', 'stiffness = "k_stopp"', 1), "k_stopp"),
        (lambda t: t.replace('stiffness = "k"\n', 'stiffness = "k"\n[', 1), "malformed TOML"),
        (
            lambda t: t.replace(
                '[[spring]]\nbetween = ["x1", "ground"]', '[[spring]]\nbetween = ["x1", "x3"]'
            ),
            "singular",
        ),
        (lambda t: t.replace('on = "x3"\namplitude', 'on = "x7"\namplitude'), "force[1].on"),
        (lambda t: t.replace("gap12 = 0.008", "gap12 = -0.008"), "gap12"),
        (lambda t: t.replace('name = "x2"', 'name = "x1"'), "mass[2].name"),
    ],
)
def test_a_bad_system_file_is_one_line_naming_the_key(capsys, tmp_path, edit, key):
    path = _write(tmp_path, edit(THREE_DOF))
    code = main(["simulate", "--system", str(path), "--engine", "reference", "--omega", "40"])
    _, err = capsys.readouterr()
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("vibro: error:"), err
    assert key in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "argv, key",
    [
        (["--param", "m=-1"], "m: must be > 0 kg (mass[1].mass)"),
        (["--param", "k_stop=-5"], "k_stop: must be >= 0 N/m"),
        (["--param", "mass=3"], "unknown parameter"),
        (["--initial-state", "0,0,0,0"], "6 numbers x1,x1',x2,x2',x3,x3'"),
    ],
)
def test_bad_parameters_of_a_file_are_one_line(capsys, tmp_path, argv, key):
    path = _write(tmp_path, THREE_DOF)
    code = main(["simulate", "--system", str(path), "--engine", "reference", "--omega", "40", *argv])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and key in err, err


def test_an_unknown_system_names_the_shipped_ones(capsys):
    code = main(["simulate", "--system", "pendulum", "--omega", "1"])
    _, err = capsys.readouterr()
    assert code == 2 and "vibro-impact, quarter-car" in err and err.count("\n") == 1


@pytest.mark.parametrize("path", DOCS_SYSTEMS, ids=lambda p: p.name)
def test_the_documented_systems_load_and_their_models_step_without_warnings(path):
    import mujoco

    system = ImpactOscillator(load_system(path))
    for obstacle in ("contact", "limit", "spring"):
        model = build_model(system, ModelOptions(obstacle=obstacle, timestep=system_stepping(system)[0]))
        data = mujoco.MjData(model)
        data.qpos[:] = 0.5 * state_scale(system)[0]
        for _ in range(2000):
            mujoco.mj_step(model, data)
        assert not data.warning.number.any(), (path.name, obstacle)


def test_a_three_dof_system_with_two_stops_matches_the_exact_engine(tmp_path):
    system = ImpactOscillator(load_system(_write(tmp_path, THREE_DOF)))
    assert system.dim == 6 and [s.single for s in system.stops] == [2, None]
    omega = [26.0]
    fine, _ = system_stepping(system)
    ref = stroboscopic(ReferenceEngine(system, omega), np.zeros(6), transient=30.0, periods=8)
    mj = stroboscopic(
        MujocoEngine(system, omega, options=ModelOptions(timestep=fine)),
        np.zeros(6),
        transient=30.0,
        periods=8,
    )
    assert not ref.failed[0] and not mj.failed[0], (ref.reason, mj.reason)
    tol = label_tolerance(ReferenceEngine(system, omega))[0]
    assert detect_period(ref.points[0], tol=tol) == 1
    # both stops are hit on the orbit: it is a two-impact orbit, not free flight
    seg = ReferenceEngine(system, omega).advance(ref.points[:, -1], ref.q0 + 32, 4, samples=2000)
    gaps = [stop.gap - ImpactOscillator.distance(stop, seg.state[0][:, 0::2]) for stop in system.stops]
    assert all((g < 0).any() for g in gaps), [g.min() for g in gaps]
    # the seed's contract (1e-5 m on its 0.029 m state scale), in units of this system's scale
    scale = state_scale(system)
    np.testing.assert_allclose(mj.points[0] / scale, ref.points[0] / scale, atol=3.4e-4)


def _scaled(description, length: float, time: float):
    """The system with lengths scaled by ``length`` and times by ``time`` (masses unchanged)."""
    data = description.to_dict()
    per = {"m1": 1, "m2": 1, "stiffness_factor": 1, "c1": time**-2, "c2": time**-2, "b1": 1 / time}
    per |= {"b2": 1 / time, "a1": length / time**2, "a2": length / time**2, "B": length}
    data["parameters"] = {k: v * per[k] for k, v in data["parameters"].items()}
    data["mujoco"] = {k: v * time for k, v in data["mujoco"].items()}
    return parse_system(data, "scaled")


@pytest.mark.parametrize("engine", ["reference", "mujoco"])
def test_the_same_system_in_other_units_gives_the_same_labels_and_scaled_points(engine):
    si = load_system("vibro-impact")
    scaled = _scaled(si, 1e3, 1e3)
    omega = np.array([1.3, 2.1, 3.64, 5.0, 6.0])
    results = {}
    for name, description, factor in (("si", si, 1.0), ("scaled", scaled, 1e3)):
        system = ImpactOscillator(description)
        dt, coarse = system_stepping(system)
        run = RunConfig(
            system=name,
            description=description,
            engine=engine,
            model=ModelOptions(timestep=dt),
            coarse_dt=coarse if engine == "mujoco" else None,
            transient=60.0 * factor,
            periods=40,
        )
        results[name] = run_sweep(
            SweepConfig(run=run, omega=tuple(omega / factor), lyapunov=True, chunk=5, nthread=1)
        )
    si_result, scaled_result = results["si"], results["scaled"]
    scale_si = state_scale(ImpactOscillator(si))
    scale_scaled = state_scale(ImpactOscillator(scaled))
    np.testing.assert_allclose(scale_scaled, scale_si * [1e3, 1, 1e3, 1], rtol=1e-12)
    assert default_transient(ImpactOscillator(scaled)) == 1e3 * default_transient(ImpactOscillator(si))
    assert lle_tolerance(ImpactOscillator(scaled)) == pytest.approx(
        1e-3 * lle_tolerance(ImpactOscillator(si))
    )
    np.testing.assert_array_equal(scaled_result.period, si_result.period)
    np.testing.assert_array_equal(scaled_result.count, si_result.count)
    unit = np.array([1e3, 1.0, 1e3, 1.0])
    # the exact engine scales to rounding; MuJoCo to its own section error (1e-4 of the scale)
    rtol = 1e-9 if engine == "reference" else 1e-4
    np.testing.assert_allclose(
        scaled_result.poincare / unit / scale_si, si_result.poincare / scale_si, atol=rtol, equal_nan=True
    )
    np.testing.assert_allclose(
        scaled_result.lle * 1e3, si_result.lle, rtol=1e-6 if engine == "reference" else 1e-3
    )


def test_a_stop_of_stiffness_zero_is_off():
    car = load_system("quarter-car")
    assert len(ImpactOscillator(car).surfaces) == 1  # the damper's switch only
    on = ImpactOscillator(car, car.parameters.replace(bump_stiffness=1e6))
    assert [s.name for s in on.surfaces] == ["damper", "bump_stop"]


def test_an_asymmetric_damper_to_the_base_is_refused(tmp_path):
    text = (
        THREE_DOF
        + '[base]\namplitude = 0.01\n[[damper]]\nbetween = ["x1", "base"]\n'
        + "extension = 1.0\ncompression = 2.0\n"
    )
    with pytest.raises(VibroError, match="asymmetric damper to the base"):
        ImpactOscillator(load_system(_write(tmp_path, text))).generators(1.0)


DAMPED_STOP = """
name = "bouncer"
[parameters]
m = 1.0
k_stop = 1.0e6
c_stop = 400.0
[[mass]]
name = "x"
mass = "m"
[[spring]]
between = ["x", "ground"]
stiffness = 1.0e-3
[[force]]
on = "x"
amplitude = 0.0
[[stop]]
on = "x"
gap = 0.01
stiffness = "k_stop"
damping = "c_stop"
"""


@pytest.mark.parametrize("engine", ["reference", "mujoco"])
def test_a_damped_stop_pushes_and_never_pulls(tmp_path, engine):
    """One impact at 1 m/s on a stop of damping ratio 0.2: the rebound speed is the no-tension
    spring-damper's (the contact ends when its force reaches 0, as MuJoCo's does), not the
    Kelvin-Voigt one's (ending at zero penetration, pulling before it)."""
    from vibro.studies.contact import damped_restitution

    system = ImpactOscillator(load_system(_write(tmp_path, DAMPED_STOP)))
    zeta = 400.0 / (2 * np.sqrt(1e6 * 1.0))
    kelvin_voigt, no_tension = damped_restitution(zeta)
    omega = [2 * np.pi / 0.02]  # a "period" of 20 ms: approach, a ~3 ms contact, rebound
    start = np.array([[0.01 - 1e-3, 1.0]])
    if engine == "reference":
        seg = ReferenceEngine(system, omega).advance(start, np.zeros(1, dtype=np.int64), 4, samples=400)
    else:
        mj = MujocoEngine(system, omega, options=ModelOptions(timestep=1e-6), samples_per_period=400)
        seg = mj.advance(start, np.zeros(1, dtype=np.int64), 4, samples=400)
    assert not seg.failed[0]
    v_out = -seg.state[0, -1, 1]
    assert seg.force[0].min() >= 0.0  # no pull
    # measured: reference 0.571740, MuJoCo at 1e-6 s 0.571824; no-tension 0.571740, Kelvin-Voigt 0.5266
    assert v_out == pytest.approx(no_tension, rel=1e-6 if engine == "reference" else 2e-3)
    assert abs(v_out - kelvin_voigt) > 0.02


@pytest.mark.parametrize("obstacle", ["contact", "limit"])
def test_mujoco_resolves_the_force_of_two_opposite_stops(obstacle):
    """The absorber's two end stops act along opposite directions on one pair of masses: MuJoCo's
    constraint force is resolved onto the stop engaged at each step, not split between both (which
    summed to 0)."""
    path = next(p for p in DOCS_SYSTEMS if p.name == "absorber.toml")
    runs = {
        engine: simulate(
            RunConfig(
                system=str(path),
                engine=engine,
                omega=25.0,
                model=ModelOptions(obstacle=obstacle, timestep=1e-4),
                coarse_dt=None,
                transient=20.0,
                periods=3,
                sample_dt=2e-4,
            )
        )
        for engine in ("mujoco", "reference")
    }
    peak = {engine: r.force.max() for engine, r in runs.items()}
    # measured (contact): MuJoCo 48.17 N, exact 48.20 N; both stops are hit every period
    assert peak["mujoco"] == pytest.approx(peak["reference"], rel=0.01)
    assert (runs["mujoco"].force >= 0).all()
