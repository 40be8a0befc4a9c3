"""Attractor identification (synthetic runs with known attractors, and real runs), basin maps,
basin fractions across omega and the ``vibro basins`` command."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import vibro_impact

from vibro.attractors.identify import DIVERGED, UNSETTLED, Attractor, continue_attractors, identify
from vibro.dynamics.poincare import detect_period
from vibro.systems.scales import lle_tolerance

SCALE = np.array([0.03, 1.0, 0.03, 1.0])  # m, m/s
TOL = 1e-6 * SCALE
P = 24  # kept points per run, one per second
NOISE = 0.3  # the synthetic engine's error of a section point, in label tolerances
LLE_TOL = lle_tolerance(vibro_impact())  # the seed oscillator's chaos threshold, 0.02 1/s


class Runs:
    """Synthetic runs: each a list of section points with a period label and an LLE."""

    def __init__(self, error=NOISE * TOL) -> None:
        self.points, self.period, self.lle, self.failed, self.kept, self.truth = [], [], [], [], [], []
        self.error = error  # the engine's error of a section point, m and m/s

    def add(self, pts, *, period=0, lle=-0.3, failed=False, kept=float(P), truth):
        pts = np.asarray(pts, dtype=float)
        self.points.append(np.vstack([pts, np.full((P - len(pts), 4), np.nan)]))
        self.period.append(period)
        self.lle.append(lle)
        self.failed.append(failed)
        self.kept.append(kept)
        self.truth.append(truth)

    def orbit(self, orbit, *, shift, noise, rng, truth):
        k = len(orbit)
        pts = np.array([orbit[(j + shift) % k] for j in range(P)])
        self.add(pts + noise * rng.uniform(-1, 1, pts.shape) * TOL, period=k, truth=truth)

    def identify(self):
        return identify(
            np.array(self.points),
            np.array([np.isfinite(p[:, 0]).sum() for p in self.points]),
            np.array(self.period),
            np.array(self.lle),
            np.array(self.failed),
            tol=TOL,
            error=self.error,
            scale=SCALE,
            T=1.0,
            lle_tol=LLE_TOL,
            kept=np.array(self.kept),
            min_time=float(P),
        )


def _state(x2, v2):
    return np.array([0.5 * x2, 0.5 * v2, x2, v2])


def synthetic(rng):
    """Two period-1 orbits, two period-2 orbits (one 1e-5 m from the other's points: distinct),
    each entered at both phases, two chaotic clouds, a quasi-periodic curve, diverged and unsettled
    runs."""
    runs = Runs()
    p1a, p1b = [_state(0.02, 0.1)], [_state(-0.01, -0.2)]
    p2a = [_state(0.01, 0.3), _state(0.025, -0.1)]
    p2b = [p + np.array([0, 0, 1e-5, 0]) for p in p2a]  # 10 tol away from p2a: another orbit
    for truth, orbit in (("p1a", p1a), ("p1b", p1b), ("p2a", p2a), ("p2b", p2b)):
        for r in range(4):
            runs.orbit(orbit, shift=r, noise=NOISE, rng=rng, truth=truth)
    runs.orbit(p1a * 3, shift=0, noise=NOISE, rng=rng, truth="p1a")  # labelled period 3: p1a yet
    for truth, centre in (("chaos-a", (0.0, 0.0)), ("chaos-b", (0.02, 0.4))):
        for _ in range(6):  # clouds of 6 runs, each 24 points, about 4 x 4 cells wide
            pts = [_state(centre[0] + 0.006 * u, centre[1] + 0.2 * v) for u, v in rng.random((P, 2))]
            runs.add(pts, lle=0.3 + 0.05 * rng.random(), truth=truth)
    for _ in range(3):
        phase = rng.random(P) * 2 * np.pi
        runs.add(
            [_state(-0.02 + 0.005 * np.cos(a), -0.4 + 0.05 * np.sin(a)) for a in phase], lle=0.001, truth="qp"
        )
    runs.add(np.full((P, 4), np.nan), failed=True, truth="diverged")
    runs.add(np.full((P, 4), np.nan), failed=True, truth="diverged")
    # contracting without a period: not settled, even with points on chaos-a's cloud
    runs.add([_state(0.001 * j / P, 0.0) for j in range(P)], lle=-0.2, truth="unsettled")
    runs.add([_state(0.001, 0.01)] * P, lle=np.nan, truth="unsettled")  # no LLE, no period
    # a weakly chaotic set: its runs' LLEs scatter about LLE_TOL, their mean is above it
    for lle in (0.01, 0.05, 0.03, 0.04):
        pts = [_state(0.02 + 0.004 * u, -0.3 + 0.1 * v) for u, v in rng.random((P, 2))]
        runs.add(pts, lle=lle, truth="weak-chaos")
    return runs


def test_identify_recovers_known_attractors():
    runs = synthetic(np.random.default_rng(1))
    found = runs.identify()
    truth = np.array(runs.truth)
    assert (found.labels[truth == "diverged"] == DIVERGED).all()
    assert (found.labels[truth == "unsettled"] == UNSETTLED).all()
    for name in set(runs.truth) - {"diverged", "unsettled"}:
        labels = found.labels[truth == name]
        assert len(set(labels)) == 1 and labels[0] >= 0, name  # one attractor, phases merged
        others = found.labels[(truth != name)]
        assert labels[0] not in others, name  # and no other run on it
    kinds = sorted(a.name for a in found.attractors)
    assert kinds == [
        "chaotic",
        "chaotic",
        "chaotic",
        "period-1",
        "period-1",
        "period-2",
        "period-2",
        "quasi-periodic",
    ]
    assert found.fractions.sum() + found.diverged + found.unsettled == pytest.approx(1.0)
    assert found.diverged == pytest.approx(2 / len(truth))
    chaos = [a for a in found.attractors if a.kind == "chaotic"]
    assert sorted(a.runs for a in chaos) == [4, 6, 6]
    assert all(0.3 <= a.lle <= 0.35 for a in chaos if a.runs == 6)


def test_runs_off_the_orbit_by_more_than_the_tolerance_are_another_orbit():
    runs = Runs()
    rng = np.random.default_rng(2)
    orbit = [_state(0.02, 0.1)]
    runs.orbit(orbit, shift=0, noise=0.0, rng=rng, truth="a")
    runs.orbit([orbit[0] + 0.5 * TOL], shift=0, noise=0.0, rng=rng, truth="a")
    runs.orbit([orbit[0] + 2.0 * TOL], shift=0, noise=0.0, rng=rng, truth="b")
    labels = runs.identify().labels
    assert labels[0] == labels[1] != labels[2]


def _approach(limit, distance, mu):
    """P points converging to ``limit`` along x2 by a factor mu per period, the latest ``distance``
    (m) from it."""
    return [limit + np.array([0, 0, distance * mu ** (j - P + 1), 0]) for j in range(P)]


def test_a_period1_orbit_approached_alternating_is_period1():
    # an exact engine, T = 1 s: a period-1 orbit with a multiplier of -0.9 (omega = 2.76: -0.896)
    # is approached alternating; its latest points repeat with period 2 to the tolerance, not
    # with period 1, and on main it was a period-2 attractor beside the period-1 one
    runs = Runs(error=0.0)
    orbit = _state(0.02, 0.1)
    runs.add([orbit + np.array([0, 0, 0.6 * TOL[2] * (-1) ** j, 0]) for j in range(P)], period=2, truth="p1")
    runs.add(_approach(orbit, 0.6 * TOL[2], -0.9), period=2, lle=np.log(0.9), truth="p1")
    runs.add([orbit] * P, period=1, truth="p1")
    far = _state(-0.01, 0.2)  # a genuine period-2 orbit, its two points 3 tolerances apart
    runs.add([far + np.array([0, 0, 1.5 * TOL[2] * (-1) ** j, 0]) for j in range(P)], period=2, truth="p2")
    assert detect_period(np.array(runs.points[1]), tol=TOL, repeats=3) == 2
    found = runs.identify()
    assert found.labels.tolist() == [0, 0, 0, 1]
    assert [a.name for a in found.attractors] == ["period-1", "period-2"]
    assert found.attractors[0].points == pytest.approx(np.array([orbit]), abs=TOL[2])


def test_runs_not_yet_settled_are_unsettled():
    # a run whose points repeat to the tolerance while still 3 tolerances from its orbit (LLE
    # -0.05 1/s), and an LLE above the chaos threshold over 10 s, less than min_time: on main a
    # period-1 attractor and a chaotic set
    runs = Runs(error=0.0)
    orbit = _state(0.02, 0.1)
    runs.add([orbit] * P, period=1, truth="p1")
    runs.add(_approach(orbit, 3 * TOL[2], 0.95), period=1, lle=np.log(0.95), truth="unsettled")
    cloud = [_state(0.006 * u, 0.2 * v) for u, v in np.random.default_rng(3).random((P, 2))]
    runs.add(cloud, lle=0.1, kept=10.0, truth="unsettled")
    found = runs.identify()
    assert found.labels.tolist() == [0, UNSETTLED, UNSETTLED]
    assert [a.name for a in found.attractors] == ["period-1"]


def test_continuation_matches_attractors_across_omega():
    def orbit(x2, k=1):
        return Attractor(
            kind="periodic",
            period=k,
            points=np.array([_state(x2 + 0.001 * j, 0) for j in range(k)]),
            lle=-0.3,
            runs=1,
        )

    cloud = Attractor(kind="chaotic", period=0, points=np.array([_state(0.0, 0.1)] * 3), lle=0.2, runs=1)
    found = [[orbit(0.02), orbit(-0.01)], [orbit(-0.0105), cloud, orbit(0.0201)], [orbit(0.02, k=2), cloud]]
    ids = continue_attractors(found, scale=SCALE)
    assert ids[0].tolist() == [0, 1]
    assert ids[1].tolist() == [1, 2, 0]  # matched by nearest points, the new cloud gets a new id
    assert ids[2].tolist() == [3, 2]  # a period-2 orbit is not the period-1 orbit it replaced


# --- real runs (the exact reference engine: fast, and the truth MuJoCo is checked against) ---

from vibro.attractors.basins import BasinConfig, load_basins, run_basins  # noqa: E402
from vibro.cli.basins import EARLY_STOP_RTOL as BASINS_RTOL  # noqa: E402
from vibro.cli.main import main  # noqa: E402
from vibro.dynamics.settle import EARLY_STOP_RTOL  # noqa: E402
from vibro.dynamics.simulate import RunConfig  # noqa: E402
from vibro.sweeps.config import SweepConfig  # noqa: E402

PERIOD1_446 = (0.01594, -0.01722)  # x2, x2' of the period-1 orbit at omega = 4.46 (reference)
PERIOD1_276 = (0.0292318842, -0.0175311307)  # ... at 2.76, by shooting (vibro.orbits.shooting)
PERIOD1_6 = (-0.0221846534, -0.0992119602)  # ... at 6
LABEL_TOL = np.array([1e-6, 3.1e-5])  # the reference's label tolerance of x2, x2', m and m/s


def _config(omega=(4.46,), *, axes=(), box=(), samples=0, transient=60.0, periods=30, tol=EARLY_STOP_RTOL):
    run = RunConfig(engine="reference", transient=transient, periods=periods)
    sweep = SweepConfig(run=run, omega=omega, lyapunov=True, tol=tol, settle=True, chunk=16, nthread=1)
    return BasinConfig(sweep=sweep, axes=axes, box=box, samples=samples)


@pytest.fixture(scope="module")
def map446():
    axes = (("x2", (-0.025, -0.0225, 0.0, 0.01)), ("v2", (-0.1, 0.0, 0.3)))
    return run_basins(_config(axes=axes), progress=False)


def test_real_runs_at_446_are_a_period1_orbit_and_a_chaotic_set(map446):
    found = map446.identification(0)
    names = sorted(a.name for a in found.attractors)
    assert names == ["chaotic", "period-1"]
    orbit = next(a for a in found.attractors if a.kind == "periodic")
    assert orbit.points[0, 2:] == pytest.approx(PERIOD1_446, abs=2e-5)
    assert orbit.lle < -0.1
    chaos = next(a for a in found.attractors if a.kind == "chaotic")
    assert chaos.lle > 0.1 and chaos.runs >= 1
    assert found.fractions.sum() == pytest.approx(1.0)  # none diverged or unsettled here
    # each periodic run's latest point is on the orbit it was put on
    for i in np.flatnonzero(found.labels == found.attractors.index(orbit)):
        assert map446.poincare[0, i, map446.count[0, i] - 1, 2:] == pytest.approx(PERIOD1_446, abs=2e-5)


def test_real_runs_approaching_alternating_at_276_are_one_period1_orbit():
    # omega = 2.76: one stable period-1 orbit, multiplier -0.896 (vibro.orbits.shooting); with the CLI's
    # options (1e-6 m early stop, 150 s transient) main labelled the runs from the first two
    # states period-2 and called them a second attractor, their points alternating about it
    axes = (("x2", (-0.05, -0.046, -0.022)), ("v2", (-0.5, 0.0)))
    found = run_basins(_config((2.76,), axes=axes, transient=150.0, tol=BASINS_RTOL), progress=False)
    found = found.identification(0)
    assert [a.name for a in found.attractors] == ["period-1"] and found.fractions[0] == 1.0
    assert (np.abs(found.attractors[0].points[0, 2:] - PERIOD1_276) < LABEL_TOL).all()


def test_runs_still_converging_after_a_short_budget_are_not_attractors():
    # omega = 6, 20 s transient, 10 kept periods: on main, runs spiralling onto the period-1 orbit
    # (multipliers -0.11 +- 0.845i) were period-4 and period-2 attractors on its point, and
    # transients with an LLE of +0.024 - +0.028 1/s over 10 s a chaotic set; with a 150 s
    # transient the grid has a period-1 and a period-4 orbit only
    axes = (("x2", (-0.042, -0.018, -0.01, 0.006, 0.01)), ("v2", (-0.5, -0.4, -0.35)))
    config = _config((6.0,), axes=axes, transient=20.0, periods=10, tol=BASINS_RTOL)
    found = run_basins(config, progress=False).identification(0)
    assert sorted(a.name for a in found.attractors) == ["period-1", "period-4"]
    orbit = next(a for a in found.attractors if a.period == 1)
    assert (np.abs(orbit.points[0, 2:] - PERIOD1_6) < LABEL_TOL).all()
    assert found.fractions.sum() + found.unsettled == pytest.approx(1.0)


def test_a_run_is_the_same_alone_or_in_a_map(map446):
    alone = run_basins(_config(axes=(("x2", (-0.025, 0.01)), ("v2", (-0.1, 0.3)))), progress=False)
    big = {(x, v): j for j, (x, v) in enumerate(map446.config.initial_states()[:, 2:].tolist())}
    for j, (x, v) in enumerate(alone.config.initial_states()[:, 2:].tolist()):
        k = big[(x, v)]
        assert alone.period[0, j] == map446.period[0, k]
        assert alone.lle[0, j] == map446.lle[0, k]


def test_fractions_sample_the_box_with_the_saved_seed(tmp_path):
    box = (("x2", -0.05, 0.03), ("v2", -0.5, 0.5))
    config = _config(omega=(1.3, 1.32), box=box, samples=6, transient=30.0, periods=12)
    states = config.initial_states()
    assert states.shape == (6, 4) and (states[:, [0, 1]] == 0).all()
    assert (states[:, 2] >= -0.05).all() and (states[:, 2] <= 0.03).all()
    result = run_basins(config, out=tmp_path / "f.npz", progress=False)
    for found in result.identifications():  # periodic below 1.41 from every state: one orbit
        assert [a.name for a in found.attractors] == ["period-1"] and found.fractions[0] == 1.0
    with np.load(tmp_path / "f.npz") as f:
        assert f["attractor_id"].tolist() == [0, 0]  # the same orbit, continued across omega
        assert f["attractor_fraction"].tolist() == [1.0, 1.0]
        assert (f["initial_states"] == states).all()
    assert load_basins(tmp_path / "f.npz").config.fingerprint() == config.fingerprint()


GRID = [
    "basins",
    "--omega",
    "4.46",
    "--grid",
    "x2=-0.025:0.01:0.035,v2=-0.1:0.3:0.4",
    "--engine",
    "reference",
]


def test_cli_map_with_figure_rrd_and_resume(tmp_path, capsys):
    out, fig, rrd = tmp_path / "b.npz", tmp_path / "b.png", tmp_path / "b.rrd"
    files = ["--out", str(out), "--figure", str(fig), "--rrd", str(rrd), "--quiet", "--chunk", "2"]
    assert main([*GRID, *files, "--threads", "1"]) == 0
    assert fig.stat().st_size > 10_000 and rrd.stat().st_size > 1000
    with np.load(out) as f:
        grid, kinds, fractions = f["label_grid"], list(f["attractor_kind"]), f["attractor_fraction"]
        assert grid.shape == (2, 2) and f["x2"] == pytest.approx([-0.025, 0.01])
        assert fractions.sum() == pytest.approx(1.0) and set(kinds) <= {"periodic", "chaotic"}
    before = load_basins(out)
    assert main([*GRID, *files, "--resume"]) == 0  # complete: nothing to run, the same results
    after = load_basins(out)
    assert (after.period == before.period).all() and after.wall_time == pytest.approx(before.wall_time, abs=1)
    code = main(
        [*GRID[:4], "x2=-0.025:0.01:0.035,v2=-0.1:0.3:0.2", "--engine", "reference", *files, "--resume"]
    )
    assert code == 2 and "different basins configuration" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--omega", "4.46"], "grid"),  # neither --grid nor --samples: argparse's one line
        (["--omega", "4.3:4.5:0.1", "--grid", "x2=0:0.01:0.005,v2=0:1:0.5"], "omega"),
        (["--omega", "4.46", "--grid", "x3=0:0.01:0.005,v2=0:1:0.5"], "grid"),
        (["--omega", "4.46", "--grid", "x2=0:0.01,v2=0:1:0.5"], "grid x2"),
        (["--omega", "4.46", "--grid", "x2=0:0.01:0.005"], "grid"),
        (["--omega", "4.46", "--grid", "x2=0:0.01:0.005,x2=0:1:0.5"], "grid"),
        (["--omega", "4.46", "--grid", "x2=0.01:0:0.005,v2=0:1:0.5"], "grid x2"),
        (
            ["--omega", "4.46", "--grid", "x2=0:0.01:0.005,v2=0:1:0.5", "--initial-state", "x2=0"],
            "initial-state",
        ),
        (
            ["--omega", "4.46", "--grid", "x2=0:0.01:0.005,v2=0:1:0.5", "--initial-state", "v1=abc"],
            "initial-state v1",
        ),
        (["--omega", "4.46", "--grid", "x2=0:0.01:0.005,v2=0:1:0.5", "--figure", "b.txt"], "figure"),
        (
            ["--omega", "4.46", "--grid", "x2=0:0.01:0.005,v2=0:1:0.5", "--resume", "--out", "none.npz"],
            "resume",
        ),
        (["--omega", "4.46", "--samples", "0"], "samples"),
        (["--omega", "4.46", "--samples", "4", "--box", "x2=0.03:-0.05"], "box"),
        (["--omega", "4.46", "--samples", "4", "--box", "x2=0"], "box x2"),
        (["--omega", "0", "--samples", "4"], "omega"),
        (["--omega", "4.46", "--samples", "4", "--periods", "0"], "periods"),
        (["--omega", "4.46", "--samples", "4", "--param", "m2=-1"], "m2"),
    ],
)
def test_bad_input_is_one_line_naming_the_field(tmp_path, monkeypatch, capsys, argv, field):
    monkeypatch.chdir(tmp_path)
    code = main(["basins", *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("vibro: error:")
    assert field in err


@pytest.mark.parametrize(
    "system, omega, grid",
    [
        ("quarter-car", "25", "z1=-0.02:0.02:0.01,z2'=-0.2:0.2:0.1"),
        (
            str(Path(__file__).parent.parent / "docs" / "systems" / "absorber.toml"),
            "31",
            "x2=-0.005:0.005:0.01,v2=-0.3:0.3:0.6",
        ),
    ],
)
def test_basins_on_any_system_by_its_state_names(system, omega, grid, tmp_path):
    out, figure = tmp_path / "b.npz", tmp_path / "b.png"
    argv = ["basins", "--system", system, "--engine", "reference", "--omega", omega, "--grid", grid]
    assert main([*argv, "--out", str(out), "--figure", str(figure), "--quiet"]) == 0
    result = load_basins(out)
    (a, xs), (b, ys) = result.config.axes
    assert (a, b) == tuple(part.split("=")[0] for part in grid.split(","))
    assert result.poincare.shape[-1] == 4 and figure.stat().st_size > 0
    with np.load(out) as f:
        assert f["label_grid"].shape == (len(ys), len(xs)) and a in f.files and b in f.files
    found = result.identification(0)
    # the quarter car has one period-1 orbit; the absorber at 31 rad/s one chaotic set, not one per
    # run (its 30 points span the 0.004 m stroke, many cells of 5 % of its 0.002 m scale)
    assert [att.name for att in found.attractors] == (["period-1"] if "quarter" in system else ["chaotic"])


def test_a_state_name_the_system_lacks_is_one_line(capsys):
    code = main(["basins", "--system", "quarter-car", "--omega", "25", "--grid", "x2=0:1:0.5,v2=0:1:0.5"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "no state component 'x2'" in err and "z2'" in err
