"""Periodic orbits: shooting, Floquet multipliers, continuation and bifurcations (``vibro.orbits.shooting``,
``vibro.orbits.continuation``), cross-checked against the sweeps and a closed form."""

import numpy as np
import pytest
from conftest import vibro_impact, vibro_impact_params

from vibro.cli.main import main
from vibro.dynamics.settle import orbit_points
from vibro.engines.base import period
from vibro.engines.reference import ReferenceEngine
from vibro.errors import VibroError
from vibro.orbits.continuation.follow import follow
from vibro.orbits.continuation.io import save_continuation
from vibro.orbits.continuation.problem import Family
from vibro.orbits.continuation.switching import continue_orbits
from vibro.orbits.shooting import shoot
from vibro.systems.scales import state_scale

SYSTEM = vibro_impact()
OMEGA = np.array([1.3, 3.64])
LITERAL = vibro_impact(obstacle_force="literal")  # the stop's force c3 x2: a jump of c3 B at the wall


@pytest.fixture(scope="module")
def sweep_orbits():
    """The sweep's runs (reference engine, its default early stop and LLE) at 1.3 and 3.64 rad/s."""
    engine = ReferenceEngine(SYSTEM, OMEGA)
    return engine, orbit_points(engine, np.zeros(4), transient=100.0, periods=64, lyapunov=True)


def test_floquet_exponent_is_the_sweeps_lle(sweep_orbits):
    engine, runs = sweep_orbits
    assert (runs.period == 1).all()
    orbit = shoot(engine, runs.points[np.arange(2), runs.count - 1])
    assert orbit.stable.all()
    # The sweep averages log |M^j v| over the N - 2 kept periods after the first 2. The leading
    # multipliers are a complex pair r exp(+-i theta) (the others ~1e-7 and below), so
    # |M^j v| / r^j stays between the extreme singular values of the pair's real eigenvector
    # basis [Re w, Im w], in the units the LLE measures in (the state scale): the average is
    # within log(cond) / ((N - 2) T) of log r / T.
    mu, w = np.linalg.eig(orbit.monodromy)
    lead = np.argmax(np.abs(mu), axis=1)
    basis = np.stack([w[np.arange(2), :, lead].real, w[np.arange(2), :, lead].imag], axis=2)
    basis = basis / state_scale(engine.system)[None, :, None]
    spread = np.log(np.linalg.cond(basis)) / ((runs.kept - 2) * period(OMEGA))
    assert np.all(np.abs(orbit.multipliers[:, 1]) == pytest.approx(np.abs(orbit.multipliers[:, 0])))
    assert np.all(np.abs(runs.lle - orbit.floquet_exponent) <= spread + 1e-3)
    assert orbit.floquet_exponent == pytest.approx([-0.4054, -0.3424], abs=1e-4)
    # as the sweeps measure them (tangent vectors in state-scale units): -0.439 and -0.345
    assert runs.lle == pytest.approx([-0.44, -0.345], abs=0.005)


def test_shooting_fixed_point_is_the_sweeps_section_point(sweep_orbits):
    engine, runs = sweep_orbits
    last = runs.points[np.arange(2), runs.count - 1]
    orbit = shoot(engine, last)
    scale = state_scale(SYSTEM)
    assert (orbit.residual < 1e-12).all()
    # the sweep stopped once its points repeated to 3.4e-8 of the state scale (1e-9 m); the
    # orbit contracts by |mu| < 0.6 per period, so the last point is within ~ 3.4e-8 / (1 - 0.6),
    # times the eigenbasis' conditioning (< 10), of the fixed point
    assert np.abs((orbit.state - last) / scale).max() < 1e-6
    assert orbit.impacts.tolist() == [0, 1]  # 1.3: no impact (8e-5 m clear), 3.64: one per period


def test_gaps_are_the_exact_solutions_peaks(sweep_orbits):
    """The gaps at the peaks of the exact solution: 8.1474064e-5 m clear at 1.3 rad/s, and the
    4.5 ms contact at 3.64 rad/s 1.2568213e-4 m deep, as an exact propagation in fixed steps
    (1e-8 s within reach of the wall) gives them to 3e-13 m; a cubic through samples 5 ms apart
    made that contact 8.90e-5 m deep (1.2512e-4 1.8 ms apart, as the samples were next to 1.3)."""
    engine, runs = sweep_orbits
    orbit = shoot(engine, runs.points[np.arange(2), runs.count - 1])
    assert orbit.peak_gap == pytest.approx([8.1474064e-5, -1.25682134e-4], abs=1e-12)
    assert orbit.min_gap == pytest.approx(orbit.peak_gap, abs=1e-15)


def _literal_orbit(omega: float, period: int = 1, state: np.ndarray | None = None):
    """The literal force's period-k orbit at omega, from ``state`` or 100 periods after rest.
    Newton to 1e-10 of the state scale: each contact's time, located to rounding, moves the map
    by the force's jump over the time's last bit, ~1e-11 of the scale."""
    engine = ReferenceEngine(LITERAL, [omega])
    if state is None:
        state = engine.advance(np.zeros((1, 4)), np.zeros(1, dtype=np.int64), 1 + 4 * 100).last
    return shoot(engine, state, period=period, tol=1e-10)


def test_the_literal_forces_bounces_are_counted():
    """With the literal force a contact is a bounce of 1e-5 - 4e-5 s. The period-2 attractor at 5.0
    rad/s bounces three times, 2.666e-6, 2.153e-6 and 3.046e-7 m deep: the exact propagation in
    fixed steps of 1e-9 s within reach of the wall finds the same three to 5e-10 m. Samples 5 ms
    apart saw none, the nearest peak 5.9e-5 m clear."""
    orbit = _literal_orbit(5.0, period=2)
    assert orbit.impacts[0] == 3
    assert orbit.min_gap[0] == pytest.approx(-2.6664e-6, abs=1e-9)
    assert orbit.peak_gap[0] == pytest.approx(-3.0456e-7, abs=1e-9)


def test_the_literal_forces_period_1_orbit_bounces_once_over_3_6_to_3_7():
    """Over 3.6-3.7 rad/s the literal force's period-1 orbit bounces once per period, 3.7e-7 m deep
    at 3.6 to 1.9e-7 at 3.7 (2.627e-7 at 3.65, the fixed-step propagation's to 3e-11 m): no
    grazing. Samples 5 ms apart counted none at 3.65 (min gap 9.1e-5 m), and the continuation
    reported grazings at 3.6414 and 3.6656 rad/s with |mu| unchanged."""
    omega = np.linspace(3.6, 3.7, 11)
    state, impacts, peaks = None, [], []
    for w in omega:
        orbit = _literal_orbit(w, state=state)
        state = orbit.state
        impacts.append(orbit.impacts[0])
        peaks.append(orbit.peak_gap[0])
    assert impacts == [1] * 11
    assert peaks[0] == pytest.approx(-3.7002e-7, abs=1e-11) and peaks[-1] == pytest.approx(
        -1.9394e-7, abs=1e-11
    )
    assert peaks[5] == pytest.approx(-2.6266e-7, abs=1e-11) and (np.diff(peaks) > 0).all()


def test_linear_oscillator_matches_the_closed_form():
    p = vibro_impact_params(B=10.0, a1=50.0)  # the obstacle far away: a linear 2-DOF oscillator
    system = vibro_impact(p)
    omega = np.array([0.9, 2.5, 11.0])
    orbit = shoot(ReferenceEngine(system, omega), np.zeros(4))
    mass = np.diag([p["m1"], p["m2"]])
    stiff = np.array([[p["c1"] + p["c2"], -p["c2"]], [-p["c2"], p["c2"]]])
    damp = np.array([[p["b1"] + p["b2"], -p["b2"]], [-p["b2"], p["b2"]]])
    force = np.array([p["a1"], p["a2"]])
    scale = state_scale(system)
    for w, x, mu in zip(omega, orbit.state, orbit.multipliers, strict=True):
        # x(t) = Im(X exp(i w t)), X = (K - w^2 M + i w C)^-1 F; the section is w t = pi / 2
        amp = np.linalg.solve(stiff - w**2 * mass + 1j * w * damp, force)
        expected = np.array([amp[0].real, -w * amp[0].imag, amp[1].real, -w * amp[1].imag])
        assert np.abs((x - expected) / scale).max() < 1e-10  # Newton's 1e-12, rounding
        # multipliers exp(lambda T) of the free system's eigenvalues lambda
        a = np.zeros((4, 4))
        a[0, 1] = a[2, 3] = 1.0
        minv = np.linalg.inv(mass)
        a[1::2, 0::2], a[1::2, 1::2] = -minv @ stiff, -minv @ damp
        exact = np.exp(np.linalg.eigvals(a) * 2 * np.pi / w)
        exact, mu = (
            np.sort_complex(m)[np.argsort(-np.abs(np.sort_complex(m)), kind="stable")] for m in (exact, mu)
        )
        assert np.abs(mu - exact).max() < 1e-9 * np.abs(exact).max() + 1e-15
    assert (orbit.impacts == 0).all() and (orbit.iterations <= 2).all()


def test_shooting_fails_in_one_line():
    engine = ReferenceEngine(SYSTEM, [3.64])
    with pytest.raises(VibroError, match=r"Newton diverged at omega=3.64") as info:
        shoot(engine, np.array([0.05, 1.0, 0.05, 1.0]), max_iter=1)
    assert "\n" not in str(info.value)
    with pytest.raises(VibroError, match="period: must be an integer"):
        shoot(engine, np.zeros(4), period=0)


@pytest.fixture(scope="module")
def transition():
    """The period-1 branch through 1.37 rad/s followed over 1.36-1.46 rad/s, and the period-2
    branch switched onto."""
    engine = ReferenceEngine(SYSTEM, [1.37])
    # from rest Newton diverges here (its first step lands near grazing); 40 periods settle
    settled = engine.advance(np.zeros((1, 4)), np.zeros(1, dtype=np.int64), 1 + 4 * 40).last
    start = shoot(engine, settled).state[0]
    return continue_orbits(Family(), start, 1.37, bounds=(1.36, 1.46), max_period=2)


def test_the_period_2_window_is_a_grazing_induced_period_doubling(transition):
    """The sweep's period-2 at 1.40-1.42: the period-1 orbit grazes the obstacle at 1.38404 rad/s,
    and a multiplier passes -1 within 1e-6 rad/s after it (the map's Jacobian changes like the
    square root of the penetration); the period-1 orbit is stable again after a second period
    doubling at 1.4311. In between the sweep's attractor is a stable period-2 orbit: the branch
    switched onto at the first doubling, which returns to period 1 exactly at the second."""
    main, doubled_branch = transition.branches
    events = [(b.kind, round(b.value, 4)) for b in main.bifurcations]
    assert events == [("grazing", 1.384), ("period-doubling", 1.384), ("period-doubling", 1.4311)]
    graze, flip, second = main.bifurcations
    assert 0 < flip.value - graze.value < 1e-6
    assert doubled_branch.origin is flip and abs(doubled_branch.returns.value - second.value) < 1e-8
    assert doubled_branch.stable[1:-1].all()
    # one impact every other period in between (the second half's peak clears the obstacle);
    # both halves impact at the second doubling (grazings next to a doubling are not located)
    assert doubled_branch.bifurcations == ()
    assert (doubled_branch.impacts[1:-1] == 1).all() and doubled_branch.impacts[-1] == 2
    inside = (main.values > flip.value) & (main.values < 1.4310)
    assert inside.sum() > 5 and not main.stable[inside].any()
    assert main.stable[main.values < graze.value].all() and main.stable[main.values > 1.4312].all()
    engine = ReferenceEngine(SYSTEM, [1.40, 1.42])
    runs = orbit_points(engine, np.zeros(4), transient=100.0, periods=64, lyapunov=False)
    assert (runs.period == 2).all()
    doubled = shoot(engine, runs.points[np.arange(2), runs.count - 1], period=2)
    assert doubled.stable.all() and (doubled.impacts == 1).all()  # one impact every other period


def test_branch_files(transition, tmp_path):
    paths = save_continuation(transition, tmp_path)
    with np.load(paths[0]) as f:
        assert f["values"].shape == (sum(len(b.values) for b in transition.branches),)
        assert set(f["bif_kind"]) == {"grazing", "period-doubling"}
        assert f["labels"].tolist() == ["x1", "x1'", "x2", "x2'"] and int(f["plotted"]) == 2
        assert f["branch_period"].tolist() == [1, 2]
        assert np.isnan(f["branch_origin"][0]) and f["branch_returns"][1] == pytest.approx(
            1.4310857, abs=1e-7
        )
    assert paths[1].read_text().splitlines()[0].startswith("branch,period,omega,x1,x1',x2,x2',abs_mu1")
    assert paths[2].read_text().splitlines()[0] == "kind,omega,period,branch,x2,abs_mu1,bracket"


def _settled(omega: float, periods: int = 100) -> np.ndarray:
    """(4,) the period-1 fixed point at omega, from the state after ``periods`` from rest."""
    engine = ReferenceEngine(SYSTEM, [omega])
    settled = engine.advance(np.zeros((1, 4)), np.zeros(1, dtype=np.int64), 1 + 4 * periods).last
    return shoot(engine, settled).state[0]


@pytest.fixture(scope="module")
def doubled():
    """The period-1 branch over 2.70-2.90 rad/s and the period-2 branch switched onto."""
    return continue_orbits(Family(), _settled(2.70), 2.70, bounds=(2.70, 2.90), max_period=2)


def test_a_period_doubling_switches_onto_the_period_2_branch(doubled):
    """The sweep's period-2 window near 2.8 rad/s: the period-1 orbit doubles at 2.7841 and again
    at 2.8303; the period-2 branch born at the first is stable throughout and returns to period 1
    exactly at the second (located on it independently: 6e-10 rad/s apart)."""
    one, two = doubled.branches
    flips = [b.value for b in one.bifurcations if b.kind == "period-doubling"]
    assert flips == pytest.approx([2.7841071, 2.8302967], abs=1e-7)
    assert two.period == 2 and two.origin.value == flips[0]
    assert two.returns is not None and abs(two.returns.value - flips[1]) < 1e-8
    assert two.bifurcations == ()  # the pitchforks at its ends are not folds
    assert max(b.bracket for b in one.bifurcations + (two.returns,)) < 1e-8
    assert two.stable[1:-1].all() and (np.diff(two.values[1:-1]) > 0).all()
    # at both ends P^2's leading multiplier is +1 (P's is -1), and its halves coincide
    assert np.abs(two.multipliers[[0, -1], 0] - 1) == pytest.approx([0, 0], abs=1e-5)
    scale = state_scale(SYSTEM)
    spread = np.abs((two.points[:, 0] - two.state) / scale).max(axis=1)
    assert spread[[0, -1]].max() < 1e-6 and spread.max() > 0.05
    # the branch holds the sweep's attractor at 2.80: shooting from the branch's nearest point
    # lands on the sweep's period-2 orbit, in one of its two phases
    engine = ReferenceEngine(SYSTEM, [2.80])
    runs = orbit_points(engine, np.zeros(4), transient=400.0, periods=64, lyapunov=False)
    assert runs.period[0] == 2
    nearest = two.state[np.argmin(np.abs(two.values - 2.80))]
    orbit = shoot(engine, nearest, period=2)
    phases = runs.points[0, runs.count[0] - 2 : runs.count[0]]
    assert np.abs((phases - orbit.state) / scale).max(axis=1).min() < 1e-6


def test_a_non_smooth_fold_at_a_grazing_is_crossed():
    """Past the smooth fold at 2.43525 rad/s the unstable orbit's second impact grazes at 2.43472:
    there the branch turns back (|mu| jumps from 2 to 0.57) as a stable one-impact orbit, which the
    continuation crosses by Newton at fixed omega and reports as a fold and a grazing."""
    branch = follow(Family(), _settled(2.42), 2.42, bounds=(2.40, 2.46), step=0.002)
    assert branch.end == "left the range" and branch.values[-1] > 2.46
    events = [(b.kind, round(b.value, 5)) for b in branch.bifurcations]
    assert events == [("fold", 2.43525), ("fold", 2.43472), ("grazing", 2.43472)]
    # the orbit grazes at 2.4347188: shot at fixed omega, the one-impact orbit's peak gap is linear in
    # omega there, the two-impact one's like a square root, and both reach 0 within 3e-8 of it.
    # The smooth fold is located to 1e-9; the non-smooth one, by the orbits' existence, to 3.1e-7
    # (below that Newton at fixed omega converges for one of the two orbits only)
    fold, graze = branch.bifurcations[1:]
    assert branch.bifurcations[0].bracket < 1e-8 and (fold.value, fold.bracket) == (
        graze.value,
        graze.bracket,
    )
    assert fold.bracket < 1e-6 and abs(fold.value - 2.4347188) < 1e-6
    assert branch.impacts[0] == 2 and branch.impacts[-1] == 1 and branch.stable[-1]


@pytest.fixture(scope="module")
def tip():
    """The non-smooth fold at 6.0557025 rad/s, passed both ways: the one-impact orbit followed down
    from 6.3 turns back at the grazing of its second peak as a two-impact saddle (leaving
    6.0-6.31); that saddle followed down from its last point below 6.1 turns back there as the
    one-impact orbit (leaving 6.0-6.1)."""
    down = follow(Family(), _settled(6.3), 6.3, bounds=(6.0, 6.31), direction=-1.0)
    inside = np.flatnonzero((down.values < 6.1) & (down.impacts == 2))[-1]
    up = follow(Family(), down.state[inside], down.values[inside], bounds=(6.0, 6.1), direction=-1.0)
    return down, up


def _converges(omega: float, state: np.ndarray) -> int | None:
    """The number of impacts of the period-1 orbit Newton converges to from state at omega, or None."""
    try:
        return int(shoot(ReferenceEngine(SYSTEM, [omega]), state, grazing_rtol=0.0).impacts[0])
    except VibroError:
        return None


def test_a_jump_of_the_multipliers_at_a_grazing_is_no_bifurcation(tip):
    """At the non-smooth fold the multipliers jump from 0.61 +- 0.40i (|mu| = 0.73, one impact) to
    (10, 0.12) (two impacts): no pair is on the unit circle, and the Neimark-Sacker test's sign
    change across the grazing is no Neimark-Sacker point: only the fold and the grazing are there."""
    for branch in tip:
        assert [b.kind for b in branch.bifurcations] == ["fold", "grazing"]
        assert branch.impacts[0] != branch.impacts[-1]


def test_a_non_smooth_fold_is_bracketed_by_the_orbits_existence(tip):
    """The tip of the non-smooth fold, from either side, lies in its bracket: both orbits (one and two
    impacts) exist at the reported value (independent shooting from the branch's points either side
    of the grazing) and neither just beyond the bracket (the branch turns back as omega falls)."""
    brackets = []
    for branch in tip:
        i = np.flatnonzero(np.diff(branch.impacts))[0]
        sides = branch.state[i : i + 2]
        for b in branch.bifurcations:
            assert sorted(_converges(b.value, x) for x in sides) == [1, 2]
            assert [_converges(b.value - b.bracket - 1e-9, x) for x in sides] == [None, None]
        fold, graze = branch.bifurcations
        assert (fold.value, fold.bracket) == (graze.value, graze.bracket) and fold.bracket < 1e-8
        brackets.append((fold.value - fold.bracket, fold.value))
    (lo_down, hi_down), (lo_up, hi_up) = brackets
    assert max(lo_down, lo_up) <= min(hi_down, hi_up)  # the same tip from both sides
    assert hi_down == pytest.approx(6.0557025, abs=1e-7)


def test_a_force_amplitude_is_followed_through_zero():
    """A parameter's admissible range is the system file's: a force amplitude may be 0 or negative,
    a damping not negative. a1 (0 N by default) is followed from 0 both ways out of -5..5 N on its
    absolute scale (the other force's 100 N), through the orbit shooting finds at -1 N; b2 (0 N s/m)
    stops at its end of the range, 0, with the system file's reason."""
    family = Family(param="a1")
    start = _settled(family.omega)
    result = continue_orbits(family, start, 0.0, bounds=(-5.0, 5.0), max_period=1)
    assert family.scale == 100.0 and Family(param="b2").scale == 4000.0  # a2, b1
    (branch,) = result.branches
    assert branch.end == "left the range; left the range"
    assert branch.values.min() < -5.0 and branch.values.max() > 5.0
    at = family.params.replace(a1=-1.0)
    orbit = shoot(ReferenceEngine(family._system(at), [family.omega]), start)
    x = np.array([np.interp(-1.0, branch.values, branch.state[:, j]) for j in range(4)])
    assert np.abs((x - orbit.state[0]) / state_scale(SYSTEM)).max() < 1e-2  # the branch passes it
    damping = follow(Family(param="b2"), start, 0.0, bounds=(0.0, 100.0), direction=-1.0)
    assert len(damping.values) == 1 and damping.end.startswith(
        "left the admissible range at b2 = 0 (b2: must be >= 0"
    )


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--omega-bounds", "7:0.5", "--omega", "1.3"], "omega-bounds"),
        (["--omega-bounds", "0.5", "--omega", "1.3"], "omega-bounds"),
        (["--omega-bounds", "0.5:7", "--omega", "9"], "omega"),
        (["--omega-bounds", "0.5:7", "--omega", "1.3", "--initial-state", "1,2"], "initial-state"),
        (["--omega-bounds", "0.5:7", "--omega", "1.3", "--period", "0"], "period"),
        (["--omega-bounds", "0.5:7", "--from-sweep", "/nonexistent.npz"], "from-sweep"),
        (["--omega-bounds", "0.5:7", "--omega", "1.3", "--param", "m1=-1"], "m1"),
    ],
)
def test_continue_bad_input_is_one_line(capsys, tmp_path, argv, field):
    code = main(["continue", *argv, "--out-dir", str(tmp_path / "out")])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and err.startswith("vibro: error:") and field in err


@pytest.mark.slow
def test_every_period_2_branch_of_the_paper_range():
    """0.5-7 rad/s in one continuation from 0.5 (about 8 min): the period-1 branch crosses every
    fold and grazing; each smooth doubling's period-2 branch returns to period 1 at the next
    doubling; a window bounded by a doubling at a grazing (where the multipliers jump) has a
    period-2 branch from its other end. How far that one gets depends on where the period-1
    branch's points fall near the grazing (docs/orbits.md, Limits)."""
    result = continue_orbits(Family(), _settled(0.5, periods=40), 0.5, bounds=(0.5, 7.0), max_period=2)
    main, *doubled = result.branches
    assert main.values.min() < 0.5 and main.values.max() > 7.0
    folds = [round(b.value, 4) for b in main.bifurcations if b.kind == "fold"]
    assert folds == [2.4347, 2.4352, 3.4734, 3.5198, 6.0557, 6.9696]
    flips = np.array([b.value for b in main.bifurcations if b.kind == "period-doubling"])
    assert np.round(flips, 4).tolist() == [
        1.384,
        1.4311,
        2.2698,
        2.4181,
        2.7841,
        2.8303,
        2.9966,
        3.3781,
        4.0986,
        4.2727,
        4.4759,
        5.5881,
    ]
    ends = {(round(b.origin.value, 4), b.returns and round(b.returns.value, 4)) for b in doubled}
    assert {(1.384, 1.4311), (2.7841, 2.8303), (4.0986, 4.2727)} <= ends
    born = {origin for origin, _ in ends}
    assert {2.2698, 2.4181} & born and {2.9966, 3.3781} & born and {4.4759, 5.5881} & born
    # where a branch returns, the doubling is located afresh: it is the main branch's to 1e-8 rad/s
    assert all(np.abs(flips - b.returns.value).min() < 1e-8 for b in doubled if b.returns is not None)
    assert all(b.stable[1:-1].all() for b in doubled if round(b.origin.value, 4) in (1.384, 2.7841))


def test_vibro_continue_in_a_parameter_from_the_cli(tmp_path):
    # a1 (the force on m1) from its default 0 through both signs, at a fixed omega = 3.64: the
    # branch's point at a1 = 0 is the orbit that shooting finds there
    from vibro.cli.main import main

    argv = ["continue", "--param-bounds", "a1=-50:50", "--omega", "3.64", "--max-period", "1"]
    assert main([*argv, "--out-dir", str(tmp_path)]) == 0
    with np.load(tmp_path / "branches.npz") as f:
        assert str(f["param"]) == "a1"
        values, state = f["values"], f["state"]
    assert values.min() < -50 and values.max() > 50
    i = int(np.argmin(np.abs(values)))
    orbit = shoot(Family(param="a1", omega=3.64).engine(values[i]), state[i][None])
    np.testing.assert_allclose(orbit.state[0], state[i], atol=1e-9)


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--param-bounds", "m9=0:1", "--omega", "3.64"], "param-bounds"),
        (["--param-bounds", "a1=1:0", "--omega", "3.64"], "param-bounds"),
        (["--param-bounds", "a1=5:10", "--omega", "3.64"], "param-bounds"),  # a1 = 0 is outside
        (["--param-bounds", "a1=-1:1", "--omega-bounds", "1:2", "--omega", "3.64"], "not allowed"),
    ],
)
def test_vibro_continue_in_a_parameter_bad_input(argv, field, capsys, tmp_path):
    from vibro.cli.main import main

    assert main(["continue", *argv, "--out-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err
