"""MuJoCo engine: a system's MJCF model stepped in one ``mujoco.batch.Batch`` on all cores.

Each simulation has its own excitation frequency and its own timestep
dt = T / N, with N a multiple of 4 (and of the samples per period), so that the
stroboscopic section t_k = (1 + 4k) T / 4 falls exactly on a step. The forcing
a w**p sin(wt + phase) enters as ctrl = w**p sin(w t_j + phase) of the system's forcing
actuators (``vibro.engines.mujoco.mjcf.forcing_actuators``; their gears are the amplitudes) at
the start of step j, held over the step, and is passed to ``Batch.rollout`` in chunks, so that
no Python code runs per step.

Impact-refined stepping (``coarse_dt``): free flight is stepped with RK4 at a
coarse step K dt, every contact at dt. Every quarter period is a whole number of GRAIN_STEPS
coarse steps, and time is cut into passes that end at the quarter periods and at every MAX_PASS
coarse steps, both counted from t = 0 (a system without stops, which never steps at dt, needs
no quarter periods: its passes end at the advance's end). At each pass a simulation:

- steps units (UNIT_STEPS fine steps) at dt if, moving on at its present speed and
  acceleration, it would come within the slack of the impact surface (``System.impact_gap``)
  in one coarse step: one unit, then on while that holds at a unit's end. The units go into
  rollouts as long as the simulation's last impact window (at most FINE_UNITS units), and those
  past the first end where it fails are undone, so the steps kept are those of a check after
  every unit;
- else, off the coarse grid (after a contact), takes one shorter RK4 step back
  onto it;
- else steps to the pass's end at K dt, and keeps the leading coarse
  steps that stayed clear of the surface: each step's start clear at the step's
  closing speed, and the gap's cubic Hermite interpolant over the step (gap and
  rate at both ends) above the slack. The rest is undone from the recorded state
  rows; a simulation that kept no step steps at dt, as one near the surface.

The acceleration of a check is the one MuJoCo computed at the start of the latest kept step
(at the start of an ``advance``, mj_forward's with the forcing at that time), never one of an
undone step. A simulation's steps so depend on nothing but its own trajectory: not on the
other simulations of the batch, nor on how its time is split into ``advance`` calls or
rollouts. Twins (``twins``) take the shorter of their two choices, so they step alike.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from mujoco.batch import Batch

from vibro.engines.base import Segment, failure_mask, period
from vibro.engines.mujoco.mjcf import (
    SECTION_ERROR,
    build_model,
    forcing_actuators,
    stop_force,
    system_stepping,
)
from vibro.engines.mujoco.options import ModelOptions
from vibro.errors import VibroError
from vibro.systems.base import System
from vibro.systems.scales import free_rate, state_scale

CHUNK = 2048  # steps per rollout call without a coarse timestep: bounds the recording buffers
MAX_PASS = 1024  # coarse steps of one pass at most: bounds the recorded rows (a quarter period is less)
# a quarter period is a whole number of GRAIN_STEPS coarse steps: this sets dt = T / N, the sweeps'
# validated stepping (the long-period windows at omega = 4.70 and 5.16 keep their labels only at it)
GRAIN_STEPS = 10
UNIT_STEPS = 40  # fine steps between impact checks while near the surface
# units one fine rollout takes over all its simulations, about: a pass of a small batch costs
# more in Python than a few units of fine steps, in a large one a pass serves many simulations
FINE_BUDGET = 64
FINE_UNITS = 16  # units of one rollout near the surface at most (those past the impact window are undone)
HERMITE_SAMPLES = 9  # points per coarse step at which its gap to the surface is checked
_S = np.linspace(0.0, 1.0, HERMITE_SAMPLES)
# the cubic Hermite basis at the samples: the gap's path over a step from its ends' gaps and rates
H00, H10, H01, H11 = 2 * _S**3 - 3 * _S**2 + 1, _S**3 - 2 * _S**2 + _S, -2 * _S**3 + 3 * _S**2, _S**3 - _S**2
GAP_SLACK = 3e-4  # the clearance the impact-gap checks demand, in units of the state scale
RK4 = int(mujoco.mjtIntegrator.mjINT_RK4)
STATE_ROW = mujoco.mjtState.mjSTATE_INTEGRATION  # the batch's state row of a simulation
COARSE_INTEGRATOR = RK4


def sampled_stepping(T: float, dt: float, stride: int, coarse_dt: float | None) -> tuple[int, float | None]:
    """(samples per period, coarse dt s or None) of a trajectory of period T (s) sampled every
    ``stride`` steps of about dt (s), for an engine of impact-refined stepping at coarse_dt.

    Free flight then steps with RK4 from sample to sample, or in the largest steps of at most
    coarse_dt that divide the samples' spacing, and every contact at dt: the samples are those of
    the fine stepping wherever it is used. Without coarse_dt, or when no such step exists, the
    samples come from steps of dt throughout (coarse dt None). The samples per period make the
    period a whole number of windows (``MujocoEngine``), so their spacing stays ``stride`` steps.
    """
    uniform = 4 * math.ceil(T / (4 * stride * dt))
    if coarse_dt is None:
        return uniform, None
    factor = max(
        (c for c in range(2, stride + 1) if stride % c == 0 and c * dt <= coarse_dt * (1 + 1e-12)),
        default=0,
    )
    if factor == 0 or (factor > UNIT_STEPS and factor % UNIT_STEPS):
        return uniform, None
    grain = 4 * GRAIN_STEPS * factor  # fine steps of which a period is a multiple (``MujocoEngine``)
    every = grain // math.gcd(grain, stride)  # samples per period: a multiple of this
    return every * math.ceil(T / (every * stride * dt)), factor * dt


@dataclass
class StepTally:
    """Steps and rollout wall time of an engine (and its ``with_omega``/``twins``), by kind:
    fine steps of dt and coarse steps of up to K dt; seconds inside ``Batch.rollout``."""

    fine_steps: int = 0
    coarse_steps: int = 0
    fine_seconds: float = 0.0
    coarse_seconds: float = 0.0
    calls: int = 0


@dataclass
class _Run:
    """Book-keeping of one ``advance``: (n,) step counts (fine steps from t = 0: step0, steps of the
    advance, done so far, sample stride), (n, samples, ...) outputs, and (n, nv) the accelerations
    MuJoCo computed at the start of each simulation's latest kept step (``_near``)."""

    step0: np.ndarray
    steps: np.ndarray
    stride: np.ndarray
    out: np.ndarray
    force: np.ndarray
    failed: np.ndarray
    reason: np.ndarray
    done: np.ndarray
    accel: np.ndarray


@dataclass
class _Steps:
    """One rollout of m simulations, nstep steps: (m, nstep, d) states after each step, (m, nstep)
    stop forces over each, (m, nstep, nv) accelerations at each one's start, (m, nstep, nstate)
    batch state rows after each (or None), and per simulation (m,) whether MuJoCo raised in it
    (errored), whether its warning counters rose (warned), and the first step whose state ran away
    (``failure_mask``; nstep if none)."""

    state: np.ndarray
    force: np.ndarray
    accel: np.ndarray
    rows: np.ndarray | None
    errored: np.ndarray
    warned: np.ndarray
    runaway: np.ndarray

    def failed_within(self, count: int | np.ndarray) -> np.ndarray:
        """(m,) whether MuJoCo raised or warned, or a state ran away in the first count (m,) steps."""
        return self.errored | self.warned | (self.runaway < count)


class MujocoEngine:
    """n MuJoCo simulations of a system's model, one omega each.

    Args:
      system: the system; its parameters are written into the MJCF through MjSpec.
      omega: (n,) excitation frequencies, rad/s.
      options: obstacle variant, target timestep (s) and integrator. The timestep
        used is the largest T / N <= options.timestep with N a multiple of
        4 * samples_per_period / gcd, divided by options.refine.
      samples_per_period: the finest sampling ``advance`` will be asked for.
      coarse_dt: free-flight timestep, s, for impact-refined stepping (module
        docstring); None steps at dt throughout.
      model_path: an MJCF file to use instead of the bundled model.
      nthread: threads for the batch, 0 for all cores.
      tally: counts the steps and the time spent stepping (``StepTally``), for benchmarks.
      ctrl_phase: where in each step of dt the held forcing is evaluated, as a fraction
        of the step: 0 at its start (first order in dt whatever the integrator), 0.5 at
        its midpoint (second order: what RK4 needs to gain over Euler). Coarse steps
        always use the midpoint.
    """

    name = "mujoco"
    lyapunov_methods = ("benettin",)

    def __init__(
        self,
        system: System,
        omega: np.ndarray,
        *,
        options: ModelOptions | None = None,
        samples_per_period: int = 4,
        coarse_dt: float | None = None,
        model_path: Path | str | None = None,
        nthread: int = 0,
        ctrl_phase: float = 0.0,
        tally: StepTally | None = None,
    ) -> None:
        options = options or ModelOptions()
        if options.timestep is None:  # the system's
            options = dataclasses.replace(options, timestep=system_stepping(system)[0])
        self.system = system
        self.dim = system.dim
        self.options = options
        self._settings = dict(
            options=options,
            samples_per_period=samples_per_period,
            coarse_dt=coarse_dt,
            model_path=model_path,
            nthread=nthread,
            ctrl_phase=ctrl_phase,
            tally=tally,
        )
        self.tally = tally
        if not 0.0 <= ctrl_phase <= 1.0:
            raise VibroError(f"ctrl-phase: must be in [0, 1] (a fraction of the step), got {ctrl_phase}")
        self.ctrl_phase = ctrl_phase
        self.omega = np.atleast_1d(np.asarray(omega, dtype=float))
        self.model = build_model(system, options, model_path)
        # control of each actuator: omega**power * sin(wt + phase) for the forcing, 0 for the others
        self.forcing = np.zeros((len(self.omega), self.model.nu))
        self.phase = np.zeros(self.model.nu)
        for name, phase, power in forcing_actuators(system):
            self.forcing[:, self.model.actuator(name).id] = self.omega**power
            self.phase[self.model.actuator(name).id] = phase
        self.limits = system.runaway_limits()
        if coarse_dt is not None and not (math.isfinite(coarse_dt) and coarse_dt >= options.timestep):
            raise VibroError(f"coarse-dt: must be >= dt = {options.timestep:g} s, got {coarse_dt}")
        coarse_factor = 1 if coarse_dt is None else max(1, round(coarse_dt / options.timestep))
        self.unit = min(UNIT_STEPS, coarse_factor)  # fine steps between impact checks
        self.coarse_factor = self.unit * max(1, round(coarse_factor / self.unit))
        # impact-refined steps follow each trajectory (``Engine``)
        self.uniform_steps = self.coarse_factor == 1
        self.scale = state_scale(system)
        # fine steps of one pass at most (of one rollout call without a coarse step)
        self.window = MAX_PASS * self.coarse_factor if self.coarse_factor > 1 else CHUNK
        grain = math.lcm(
            4 * GRAIN_STEPS * self.coarse_factor if self.coarse_factor > 1 else 4, samples_per_period
        )
        T = period(self.omega)
        self.steps_per_period = (
            options.refine * grain * np.ceil(T / (grain * options.timestep)).astype(np.int64)
        )
        self.dt = T / self.steps_per_period
        self.batch = Batch(self.model, nsim=len(self.omega), nthread=nthread)
        self.batch.bind("qacc")  # bound before any call, so that every call refreshes it
        self._timestep = self.batch.expand("opt.timestep")
        self._timestep[:] = self.dt
        self._integrator = self.batch.expand("opt.integrator")
        self.partner: np.ndarray | None = None  # (n,) twin of each simulation (``twins``)
        # (n,) units of each one's next rollout near the surface, and of its impact window so far
        self._fine_units = np.ones(len(self.omega), dtype=np.int64)
        self._impact_units = np.zeros(len(self.omega), dtype=np.int64)

    @property
    def nthread(self) -> int:
        return self.batch.nthread

    @property
    def section_tolerance(self) -> np.ndarray:
        """(n, d) error bound of a section point from the stepping, m and m/s (``Engine``)."""
        return SECTION_ERROR * free_rate(self.system) * self.dt[:, None] * self.scale

    def with_omega(self, omega: np.ndarray) -> MujocoEngine:
        """The same engine and settings for other frequencies (n',)."""
        return MujocoEngine(self.system, omega, **self._settings)

    def twins(self) -> MujocoEngine:
        """Each frequency twice, (2n,): simulations i and n + i always take the same steps,
        so that their separation measures the dynamics, not a difference in timestep."""
        pair = self.with_omega(np.concatenate([self.omega, self.omega]))
        n = len(self.omega)
        pair.partner = np.concatenate([np.arange(n, 2 * n), np.arange(n)])
        return pair

    def advance(
        self,
        state: np.ndarray,
        q0: np.ndarray,
        nq: int | np.ndarray,
        *,
        samples: int = 1,
        active: np.ndarray | None = None,
    ) -> Segment:
        """Advance from t = q0 T/4 by nq quarter periods; see ``Engine.advance``.

        With a coarse factor K > 1, samples must fall on coarse steps (every K steps).
        """
        n = len(self.omega)
        state = np.asarray(state, dtype=float).reshape(n, self.dim)
        q0 = np.broadcast_to(np.asarray(q0, dtype=np.int64), (n,))
        quarter_steps = self.steps_per_period // 4
        steps = np.broadcast_to(np.asarray(nq, dtype=np.int64) * quarter_steps, (n,))
        if np.any(steps % samples):
            raise VibroError(f"samples={samples}: must divide the {int(steps.min())} steps of the advance")
        stride = steps // samples
        if np.any(stride % self.coarse_factor):
            raise VibroError(f"samples={samples}: with a coarse timestep, samples must be whole coarse steps")

        batch = self.batch
        rows = np.arange(n)
        step0 = q0 * quarter_steps
        batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        batch.time[:] = step0 * self.dt
        batch.qpos[:] = state[:, 0::2]
        batch.qvel[:] = state[:, 1::2]
        # the forcing at t: the acceleration of the first impact check is the state's own
        batch.ctrl[:] = self._controls(rows, step0[:, None].astype(float))[:, 0]
        batch.forward()
        finite = np.isfinite(state).all(axis=1)
        run = _Run(
            step0=step0,
            steps=steps,
            stride=stride,
            out=np.full((n, samples, self.dim), np.nan),
            force=np.full((n, samples), np.nan),
            failed=~finite,
            reason=np.where(finite, "", "non-finite initial state").astype(object),
            done=np.zeros(n, dtype=np.int64),
            accel=batch.qacc.copy(),
        )
        idle = np.zeros(n, dtype=bool) if active is None else ~np.asarray(active, dtype=bool)
        run.out[idle] = state[idle, None]
        while True:
            act = rows[(run.done < steps) & ~run.failed & ~idle]
            if act.size == 0:
                break
            if self.coarse_factor > 1:
                self._refined_pass(run, act)
                continue
            length = np.minimum(CHUNK, steps[act] - run.done[act])
            for nstep in np.unique(length):
                self._step(run, act[length == nstep], int(nstep))
        run.out[run.failed] = np.nan
        run.force[run.failed] = np.nan
        t = (step0[:, None] + stride[:, None] * np.arange(1, samples + 1)) * self.dt[:, None]
        return Segment(t=t, state=run.out, force=run.force, failed=run.failed, reason=run.reason.astype(str))

    def _refined_pass(self, run: _Run, ids: np.ndarray) -> None:
        """One pass of impact-refined stepping (module docstring) over ids."""
        near = self._near(ids, self._states(ids), run.accel[ids])
        free = ids[~near]
        lag = -(run.step0[free] + run.done[free]) % self.coarse_factor  # fine steps to a coarse step
        stalled = [self._coarse(run, free[lag > 0], 1, lag[lag > 0])]
        aligned = free[lag == 0]
        at = run.step0[aligned] + run.done[aligned]
        # to the pass's end: the next multiple of the window, counted from t = 0, and the next
        # quarter period (where an advance may end) if the system has stops; else the advance's end
        end = self.window - at % self.window
        if self.system.stops:
            quarter = self.steps_per_period[aligned] // 4
            end = np.minimum(end, quarter - at % quarter)
        else:
            end = np.minimum(end, run.steps[aligned] - run.done[aligned])
        length = end // self.coarse_factor
        # one rollout per octave of lengths, each simulation cut at its own pass's end
        octave = np.ceil(np.log2(length)).astype(np.int64)
        for o in np.unique(octave):
            group = octave == o
            limit = length[group]
            stalled.append(
                self._coarse(run, aligned[group], int(limit.max()), self.coarse_factor, limit=limit)
            )
        # near the surface, or unable to take one coarse step: units at dt
        self._fine(run, np.sort(np.concatenate([ids[near], *stalled])), ids.size)

    def _states(self, ids: np.ndarray) -> np.ndarray:
        """(m, d) the batch's states of ids."""
        state = np.empty((ids.size, self.dim))
        state[:, 0::2], state[:, 1::2] = self.batch.qpos[ids], self.batch.qvel[ids]
        return state

    def _near(self, ids: np.ndarray, state: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """(m, ...) whether each of ids, from states (m, ..., d) at accelerations (m, ..., nv) that
        MuJoCo computed at the start of the step into them, comes within the slack of the impact
        surface in one coarse step at its present speed and acceleration."""
        gap, rate = self._gap(state)
        # the gap's curvature from the acceleration
        moved = state.copy()
        moved[..., 1::2] = accel
        curve = self._gap(moved)[1]
        h = (self.coarse_factor * self.dt[ids]).reshape((-1,) + (1,) * (gap.ndim - 1))
        closing = np.minimum(rate, 0.0) * h - 0.5 * np.abs(curve) * h**2
        near = gap + closing < GAP_SLACK * self.scale[0]
        return self._with_twins(ids, near, np.logical_or)

    def _gap(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Impact gap (...), m, and its rate of change (...), m/s, of states (..., d); the gap is
        affine in the positions (``System.impact_gap``)."""
        gap = self.system.impact_gap(state)
        moved = state.copy()
        moved[..., 0::2] += state[..., 1::2]
        with np.errstate(invalid="ignore"):
            rate = self.system.impact_gap(moved) - gap
        return gap, np.nan_to_num(rate, nan=0.0)

    def _clear_steps(self, start: np.ndarray, traj: np.ndarray, h: np.ndarray) -> np.ndarray:
        """(m,) how many leading steps of traj (m, nstep, d) from start (m, d), each h (m,) s long,
        stay clear of the impact surface by the slack: the gap's cubic Hermite interpolant between
        each step's ends (gap and rate at both) is sampled HERMITE_SAMPLES times."""
        gap, rate = self._gap(np.concatenate([start[:, None], traj], axis=1))
        hr = h[:, None, None]
        with np.errstate(invalid="ignore"):  # no surface: inf gaps
            path = (
                gap[:, :-1, None] * H00
                + hr * rate[:, :-1, None] * H10
                + gap[:, 1:, None] * H01
                + hr * rate[:, 1:, None] * H11
            )
        slack = GAP_SLACK * self.scale[0]
        clear = np.where(np.isnan(path), True, path > slack).all(axis=2)
        # and each step's start is clear of the surface at the step's own closing speed and change
        # of it (a step through a contact, which the interpolant can miss, changes it abruptly)
        with np.errstate(invalid="ignore"):
            closing = np.minimum(rate[:, :-1], 0.0) - 0.5 * np.abs(rate[:, 1:] - rate[:, :-1])
            clear &= np.where(np.isnan(gap[:, :-1]), True, gap[:, :-1] + closing * h[:, None] > slack)
        return np.where(clear.all(axis=1), clear.shape[1], clear.argmin(axis=1))

    def _coarse(self, run: _Run, ids: np.ndarray, nstep: int, every, *, limit=None) -> np.ndarray:
        """Step ids nstep steps of every (int or (m,)) dt each with the coarse integrator, keeping
        each one's steps while they stay clear of the surface (all free flight), and at most limit
        (m,) of them (default nstep); the rest is undone. Returns the ids that kept no step."""
        if ids.size == 0:
            return ids
        saved = self.batch.state[ids].copy()
        start = self._states(ids)
        every = np.broadcast_to(every, ids.shape)
        steps = self._rollout(run, ids, nstep, every, rows=True)
        keep = self._clear_steps(start, steps.state, every * self.dt[ids])
        if limit is not None:
            keep = np.minimum(keep, limit)
        # a coarse failure is redone at dt, where it is reported
        keep[steps.failed_within(nstep)] = 0
        keep = self._with_twins(ids, keep, np.minimum)
        self._undo(ids, keep, steps.rows, saved)
        run.failed[ids] = False
        run.reason[ids] = ""
        self._commit(run, ids, steps, every, keep)
        return ids[keep == 0]

    def _fine(self, run: _Run, ids: np.ndarray, active: int) -> None:
        """Step ids at dt in units of ``self.unit`` steps: one unit, then more while the end of the
        latest is near the surface (``_near``). The units go into rollouts of a length that follows
        each simulation's impact windows (``_fine_rollout``), at most FINE_BUDGET / active units
        (active: the simulations of the pass), and the units past the first end that is not near
        are undone: the units kept are those of a check after every unit, whatever the rollouts'
        lengths."""
        if ids.size == 0:
            return
        units = self._with_twins(ids, self._fine_units[ids], np.minimum)
        units = np.minimum(units, max(1, FINE_BUDGET // active))
        for length in np.unique(units):
            self._fine_rollout(run, ids[units == length], int(length))

    def _fine_rollout(self, run: _Run, ids: np.ndarray, units: int) -> None:
        """One rollout of ``units`` units of ids near the surface (``_fine``). A simulation that
        failed in the units it would keep (MuJoCo raised or warned, or a state ran away), and its
        twin, is rolled back and steps one unit instead, so that its failure is found in the unit
        it happened in.

        The next rollout of a simulation (its speed only) is twice as long while its impact window
        goes on, else as long as the window that ended (to FINE_UNITS units), so that a window like
        the last one takes one rollout."""
        saved = self.batch.state[ids].copy()
        steps = self._rollout(run, ids, units * self.unit, 1, rows=True)
        ends = np.arange(1, units + 1) * self.unit - 1  # each unit's last step
        far = ~self._near(ids, steps.state[:, ends], steps.accel[:, ends])  # (m, units)
        near_for = np.where(far.any(axis=1), far.argmax(axis=1) + 1, units)
        kept = np.minimum(near_for, (run.steps[ids] - run.done[ids]) // self.unit)
        bad = self._with_twins(ids, steps.failed_within(kept * self.unit), np.logical_or)
        kept[bad] = 0
        keep = kept * self.unit
        self._undo(ids, keep, steps.rows, saved)
        run.failed[ids] = False
        run.reason[ids] = ""
        self._commit(run, ids, steps, 1, keep)
        going = ~far.any(axis=1) & ~bad
        impact = self._impact_units[ids] + kept
        self._impact_units[ids] = np.where(going | bad, impact, 0)
        fit = np.minimum(FINE_UNITS, 2 ** np.ceil(np.log2(np.maximum(impact, 1))).astype(np.int64))
        self._fine_units[ids] = np.where(bad, units, np.where(going, min(2 * units, FINE_UNITS), fit))
        self._step(run, ids[bad], self.unit)

    def _undo(self, ids: np.ndarray, keep: np.ndarray, rows: np.ndarray, saved: np.ndarray) -> None:
        """Put each of ids back to its state after its first keep (m,) steps of a rollout that
        recorded the state rows (m, nstep, nstate), from saved (m, nstate) before it."""
        cut = keep < rows.shape[1]
        self.batch.state[ids[cut]] = np.where(
            keep[cut, None] > 0, rows[cut, np.maximum(keep[cut] - 1, 0)], saved[cut]
        )

    def _with_twins(self, ids: np.ndarray, values: np.ndarray, combine) -> np.ndarray:
        """values (m, ...) of ids, each combined (np.logical_or, np.minimum) with its twin's where
        the twin is among ids, so that twins choose alike."""
        if self.partner is None:
            return values
        pos = np.full(len(self.omega), -1)
        pos[ids] = np.arange(ids.size)
        twin = pos[self.partner[ids]]
        mask = (twin >= 0).reshape((-1,) + (1,) * (values.ndim - 1))
        return np.where(mask, combine(values, values[np.maximum(twin, 0)]), values)

    def _step(self, run: _Run, ids: np.ndarray, nstep: int) -> None:
        """Step ids nstep steps of dt, keeping them all; record samples and failures."""
        if ids.size == 0:
            return
        steps = self._rollout(run, ids, nstep, 1)
        self._commit(run, ids, steps, 1, np.where(steps.errored, 0, nstep))  # a raise keeps its state

    def _controls(self, ids: np.ndarray, j: np.ndarray) -> np.ndarray:
        """(m, s, nu) the forcing of ids at fine-step indices j (m, s) from t = 0 (fractional)."""
        wt = self.omega[ids, None] * j * self.dt[ids, None]
        return np.sin(wt[:, :, None] + self.phase) * self.forcing[ids, None]

    def _rollout(self, run: _Run, ids: np.ndarray, nstep: int, every, *, rows: bool = False) -> _Steps:
        """Roll ids out nstep steps of every (int or (m,)) dt each, from where each one is, and
        mark the ones that failed (MuJoCo raised or warned, or a state ran away) in run. Steps
        longer than dt use the coarse integrator."""
        length = np.broadcast_to(every, ids.shape)[:, None]  # (m, 1) fine steps per step
        coarse = length > 1
        j = (run.step0[ids] + run.done[ids])[:, None] + length * np.arange(nstep)
        # RK4 holds ctrl over its stages: the midpoint value makes the forcing second order
        j = j + np.where(coarse, 0.5 * length if COARSE_INTEGRATOR == RK4 else 0.0, self.ctrl_phase)
        ctrl = self._controls(ids, j)
        start = self._states(ids)
        rec = {
            "qpos": np.empty((ids.size, nstep, self.model.nq)),
            "qvel": np.empty((ids.size, nstep, self.model.nv)),
            "qacc": np.empty((ids.size, nstep, self.model.nv)),
            "qfrc_constraint": np.empty((ids.size, nstep, self.model.nv)),
        }
        if rows:
            rec[STATE_ROW] = np.empty((ids.size, nstep, self.batch.nstate))
        # a simulation that MuJoCo raises in keeps its state; the others ran their steps, and count
        errored = np.zeros(ids.size, dtype=bool)
        warnings = self.batch.warning[ids, :, 1].copy()
        self._timestep[ids] = length[:, 0] * self.dt[ids]
        self._integrator[ids] = np.where(coarse[:, 0], COARSE_INTEGRATOR, self.model.opt.integrator)
        start_time = time.perf_counter()
        try:
            self.batch.rollout(nstep, control=ctrl, record=tuple(rec), ids=ids, out=rec)
        except mujoco.batch.SimulationError as exc:
            errored = np.isin(ids, exc.ids)
            for i in ids[errored]:
                run.failed[i] = True
                run.reason[i] = "MuJoCo error: " + " ".join((self.batch.error(int(i)) or str(exc)).split())
        finally:
            self._timestep[ids] = self.dt[ids]
            self._integrator[ids] = self.model.opt.integrator
            if self.tally is not None:
                self.tally.calls += 1
                if coarse.any():
                    self.tally.coarse_steps += ids.size * nstep
                    self.tally.coarse_seconds += time.perf_counter() - start_time
                else:
                    self.tally.fine_steps += ids.size * nstep
                    self.tally.fine_seconds += time.perf_counter() - start_time
        traj = np.empty((ids.size, nstep, self.dim))
        traj[..., 0::2], traj[..., 1::2] = rec["qpos"], rec["qvel"]
        step_start = np.concatenate([start[:, None], traj[:, :-1]], axis=1)
        force = stop_force(self.system, self.options, step_start, rec["qfrc_constraint"])
        warned = (self.batch.warning[ids, :, 1] > warnings).any(axis=1)
        bad = failure_mask(
            traj.reshape(-1, 1, self.dim), position_limit=self.limits[0], velocity_limit=self.limits[1]
        ).reshape(ids.size, nstep)
        runaway = np.where(bad.any(axis=1), bad.argmax(axis=1), nstep)
        for i in ids[(warned | (runaway < nstep)) & ~errored]:
            run.failed[i] = True
            run.reason[i] = self._warning_text(i) or "diverged: non-finite or runaway state"
        traj[errored] = np.nan
        return _Steps(traj, force, rec["qacc"], rec.get(STATE_ROW), errored, warned, runaway)

    def _commit(self, run: _Run, ids: np.ndarray, steps: _Steps, every, count=None) -> None:
        """Keep the samples of ids' first count (m,) steps (default all) of every (int or (m,)) dt
        in steps, and count them."""
        if ids.size == 0:
            return
        done = run.done[ids]
        nstep = steps.state.shape[1]
        count = np.full(ids.size, nstep) if count is None else count
        k = done[:, None] + np.broadcast_to(every, ids.shape)[:, None] * np.arange(1, nstep + 1)
        take = (k % run.stride[ids, None] == 0) & (np.arange(nstep) < count[:, None])
        sim, col = np.nonzero(take)
        slot = k[sim, col] // run.stride[ids][sim] - 1
        run.out[ids[sim], slot] = steps.state[sim, col]
        run.force[ids[sim], slot] = steps.force[sim, col]
        run.done[ids] = done + every * count
        moved = count > 0
        run.accel[ids[moved]] = steps.accel[moved, count[moved] - 1]

    def _warning_text(self, sim: int) -> str:
        counts = self.batch.warning[sim, :, 1]
        names = [mujoco.mjtWarning(w).name for w in np.flatnonzero(counts)]
        return f"MuJoCo warning: {', '.join(names)}" if names else ""
