"""The sweep engine's contracts: a point's result depends only on its own configuration, the
Lyapunov twin starts with its run, MuJoCo errors stay in their simulation, early-stopped periods
keep their label, and the engine's own stepping error is never labelled as a period."""

import mujoco
import numpy as np
import pytest
from conftest import vibro_impact, vibro_impact_params

from vibro.dynamics.poincare import detect_period, label_tolerance
from vibro.dynamics.settle import orbit_points
from vibro.dynamics.simulate import RunConfig
from vibro.engines.base import Segment, period
from vibro.engines.mujoco.engine import MujocoEngine
from vibro.engines.mujoco.options import ModelOptions
from vibro.engines.reference import ReferenceEngine
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.run import run_sweep
from vibro.systems.scales import lle_tolerance

FINE_DT, COARSE_DT = 2.5e-5, 3e-3  # the sweeps' impact-refined stepping


def mujoco_sweep(omega, *, chunk, nthread, transient=40.0, periods=20):
    run = RunConfig(
        engine="mujoco",
        model=ModelOptions(timestep=FINE_DT),
        coarse_dt=COARSE_DT,
        transient=transient,
        periods=periods,
    )
    config = SweepConfig(run=run, omega=tuple(omega), lyapunov=True, chunk=chunk, nthread=nthread)
    return run_sweep(config, progress=False)


def test_a_point_is_the_same_alone_in_any_batch_chunk_and_thread_count():
    # 3.0 and 3.64 impact; 6.0 stops early: on today's main, 3.0 alone and batched with 3.64
    # differed by 1.6e-5 m and its LLE went from -0.019 to -0.124 1/s (shared window lengths)
    omega = (3.0, 3.64, 6.0)
    alone = [mujoco_sweep((w,), chunk=1, nthread=1) for w in omega]
    for chunk, nthread in ((3, 2), (2, 1)):
        batched = mujoco_sweep(omega, chunk=chunk, nthread=nthread)
        for i, single in enumerate(alone):
            np.testing.assert_array_equal(batched.poincare[i], single.poincare[0])
            np.testing.assert_array_equal(batched.lle[i], single.lle[0])
            assert batched.period[i] == single.period[0] and batched.count[i] == single.count[0]


def test_the_twin_starts_at_its_runs_time():
    # one kept period: the twin must start d0 away at the same forcing phase as its run. On
    # today's main it started at phase 0: separation 0.18 m after one period, LLE +11 1/s
    engine = MujocoEngine(vibro_impact(), [3.64, 1.3], options=ModelOptions(timestep=1e-4))
    orbits = orbit_points(
        engine, np.zeros(4), transient=30.0, periods=1, lyapunov=True, min_points=1, min_time=0
    )
    # one period of growth from d0 = 1e-9 state scales along (1, 1, 1, 1)/2 on these stable
    # orbits: measured e^+0.17 (3.64: the first period's transient growth) and e^-1.9 (1.3); a
    # mis-phased twin grows by log(0.18 m / 3e-11 m) = +22 per period
    T = period(engine.omega)
    assert (np.abs(orbits.lle * T) < 5).all(), orbits.lle


class SwitchingError:
    """A Batch whose rollout raises MuJoCo's SimulationError for one simulation, as MuJoCo
    does: that one keeps its state, the others run to completion."""

    def __init__(self, batch, bad: int):
        self._batch, self.bad = batch, bad

    def __getattr__(self, name):
        return getattr(self._batch, name)

    def rollout(self, nstep, *, control, record, ids, out):
        ids = np.asarray(ids)
        keep = ids != self.bad
        if keep.all():
            return self._batch.rollout(nstep, control=control, record=record, ids=ids, out=out)
        part = {k: np.empty_like(v[keep]) for k, v in out.items()}
        self._batch.rollout(nstep, control=control[keep], record=record, ids=ids[keep], out=part)
        for k, v in part.items():
            out[k][keep] = v
        raise mujoco.batch.SimulationError(np.array([self.bad]), "injected", len(ids))


def test_a_mujoco_error_in_one_simulation_leaves_the_others_unchanged():
    omega = [1.3, 2.0, 3.64]
    clean = MujocoEngine(vibro_impact(), omega, coarse_dt=COARSE_DT, options=ModelOptions(timestep=FINE_DT))
    faulty = MujocoEngine(vibro_impact(), omega, coarse_dt=COARSE_DT, options=ModelOptions(timestep=FINE_DT))
    faulty.batch = SwitchingError(faulty.batch, bad=1)
    state = np.zeros((3, 4))
    q0 = np.zeros(3, dtype=np.int64)
    a = clean.advance(state, q0, 40, samples=10)
    b = faulty.advance(state, q0, 40, samples=10)
    assert b.failed.tolist() == [False, True, False] and "injected" in b.reason[1]
    np.testing.assert_array_equal(a.state[[0, 2]], b.state[[0, 2]])
    assert np.isnan(b.state[1]).all()


class CycleEngine:
    """An engine whose section map is a known cycle of ``k`` points (a synthetic period-k orbit)."""

    name = "cycle"
    lyapunov_methods = ("benettin",)

    def __init__(self, omega, k: int):
        self.system = vibro_impact()
        self.omega = np.atleast_1d(np.asarray(omega, dtype=float))
        self.k = k
        self.dt = np.full(len(self.omega), np.nan)
        self.section_tolerance = np.zeros((len(self.omega), 4))

    def point(self, q):
        j = (np.asarray(q) // 4) % self.k
        return np.stack([0.01 * j, 0.0 * j, 0.02 + 1e-3 * j, -0.1 * j], axis=-1)

    def advance(self, state, q0, nq, *, samples=1, active=None):
        n = len(self.omega)
        q1 = np.broadcast_to(q0, (n,)) + np.broadcast_to(nq, (n,))
        end = np.where(
            np.ones((n, 1), dtype=bool) if active is None else active[:, None], self.point(q1), state
        )
        return Segment(
            t=q1[:, None] * period(self.omega)[:, None] / 4,
            state=end[:, None],
            force=np.zeros((n, 1)),
            failed=np.zeros(n, dtype=bool),
            reason=np.full(n, ""),
        )

    def with_omega(self, omega):
        return CycleEngine(omega, self.k)

    def twins(self):
        return self.with_omega(np.concatenate([self.omega, self.omega]))


@pytest.mark.parametrize("k", [1, 2, 6, 7, 8])
def test_an_early_stopped_period_keeps_its_label(k):
    # the transient settles on the cycle, so the kept part stops at min_points = 8 points: on
    # today's main, period-6, 7 and 8 were then unlabelled (the label looked for k <= 8 // 2)
    engine = CycleEngine([2.0], k)
    orbits = orbit_points(engine, np.zeros(4), transient=100.0, periods=50, lyapunov=False, min_time=0)
    assert orbits.stopped[0] and orbits.count[0] == 8
    assert orbits.period[0] == k


def test_a_slowly_converging_orbit_runs_until_its_period_shows():
    # omega = 4.10, exact engine: a period-2 orbit just past its period doubling (LLE -0.006
    # 1/s). After 100 kept periods its points still differ by more than the 1e-6 m label
    # tolerance, and without the extension it was labelled quasi-periodic; measured: it repeats
    # with period 2 after 39 periods (60 s) more. 5.4 is chaotic: stopped at 100 points either way.
    ref = ReferenceEngine(vibro_impact(), [4.10, 5.4])
    kw = dict(transient=150.0, periods=100, lyapunov=True)
    short = orbit_points(ref, np.zeros(4), extend=1, **kw)
    long = orbit_points(ref, np.zeros(4), **kw)
    lle_tol = lle_tolerance(ref.system)  # the chaos threshold, 0.02 1/s
    assert short.period[0] == 0 and abs(short.lle[0]) < lle_tol
    assert long.period[0] == 2 and 100 < long.kept[0] < 200 and long.count[0] == 100
    # the kept ring comes back oldest first: its latest points are the ones that repeat
    window = long.points[0]
    assert detect_period(window, tol=label_tolerance(ref)[0]) == 2
    assert long.kept[1] == short.kept[1] == 100 and long.lle[1] > lle_tol
    np.testing.assert_array_equal(long.points[1], short.points[1])
    assert long.sim_time[1] == short.sim_time[1]


def test_an_alternating_convergence_is_not_a_period_doubling():
    # omega = 2.10: a stable period-1 orbit with a multiplier ~ -0.92 (shooting, vibro.orbits.shooting):
    # over 64 kept points the points repeat with period 2 (to 1.3e-8 m) before period 1 (1.2e-7
    # m), and it was labelled period-2. 2.80 lies between the period doublings at 2.784 and 2.830:
    # a real period-2 orbit
    ref = ReferenceEngine(vibro_impact(), [2.10, 2.80])
    orbits = orbit_points(ref, np.zeros(4), transient=100.0, periods=64, lyapunov=True)
    assert orbits.period.tolist() == [1, 2]


def test_stepping_error_is_not_a_period_doubling():
    # omega = 4.0: the exact orbit is period-1 with one shallow impact (penetration 5e-5 m,
    # entry speed 0.037 m/s). MuJoCo's map at the sweep's fine dt has a period-2 orbit whose two
    # points differ by ~2e-6 m: a discretisation artefact, below the engine's section tolerance
    omega = [4.0]
    kw = dict(transient=150.0, periods=40, lyapunov=False, min_time=0)
    mj = MujocoEngine(vibro_impact(), omega, options=ModelOptions(timestep=FINE_DT), coarse_dt=COARSE_DT)
    ref = ReferenceEngine(vibro_impact(), omega)
    mj_orbit, ref_orbit = orbit_points(mj, np.zeros(4), **kw), orbit_points(ref, np.zeros(4), **kw)
    assert ref_orbit.period[0] == 1 and mj_orbit.period[0] == 1
    split = np.abs(np.diff(mj_orbit.points[0, : mj_orbit.count[0], 2])).max()
    assert split < mj.section_tolerance[0, 2], (split, mj.section_tolerance[0, 2])


def test_spring_variant_reports_the_force_of_the_step_start():
    # Segment.force is the force of the step that ends at the sample, evaluated at its start
    p = vibro_impact_params(c2=1e-9, a2=0.0, B=0.03)
    T = 0.04
    engine = MujocoEngine(
        vibro_impact(p),
        [2 * np.pi / T],
        options=ModelOptions(timestep=1e-5, obstacle="spring"),
        samples_per_period=4000,
    )
    seg = engine.advance(np.array([[0.0, 0.0, p["B"] - 0.005, 1.0]]), np.zeros(1, dtype=int), 4, samples=4000)
    x2 = seg.state[0, :, 2]
    c3 = engine.system.stops[0].stiffness
    expected = np.where(x2[:-1] > p["B"], c3 * (x2[:-1] - p["B"]), 0.0)
    np.testing.assert_allclose(seg.force[0, 1:], expected, rtol=1e-9, atol=1e-9)
    assert seg.force[0].max() > 1e3  # the impact happened


def test_simulate_defaults_to_the_sweeps_stepping(capsys):
    # today's main stepped `vibro simulate` at 1e-4, where the LLE at omega ~ 6 flips sign with
    # the step (-0.165 at 9.99e-5, +0.77 at 9.696e-5; exact -0.15): the default is now the sweeps'
    # Euler 2.5e-5 s at the contacts with RK4 3e-3 s free flight (transient and LLE; the sampled
    # part steps its free flight from sample to sample). The step is the largest T / N below 2.5e-5
    # with each quarter period whole windows of 10 coarse steps: the sweeps' own, 2.424e-5 s here
    import json

    from vibro.cli.main import main
    from vibro.dynamics.simulate import RunConfig, make_engine

    assert main(["simulate", "--omega", "6", "--transient", "1", "--periods", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dt"] == make_engine(RunConfig(omega=6.0), [6.0]).dt[0]  # the sweeps' step
    assert 2.4e-5 < out["dt"] <= 2.5e-5
    assert out["config"]["coarse_dt"] == 3e-3


@pytest.mark.slow
def test_simulate_default_lle_at_omega_6_is_negative():
    # measured -0.175 1/s over 200 s (exact: -0.15)
    from vibro.dynamics.simulate import simulate

    cfg = RunConfig(omega=6.0, model=ModelOptions(timestep=FINE_DT), coarse_dt=COARSE_DT, lyapunov_time=200.0)
    assert simulate(cfg).lle < -0.05
