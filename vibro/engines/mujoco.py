"""MuJoCo engine: a system's MJCF model stepped in one ``mujoco.batch.Batch`` on all cores.

Each simulation has its own excitation frequency and its own timestep
dt = T / N, with N a multiple of 4 (and of the samples per period), so that the
stroboscopic section t_k = (1 + 4k) T / 4 falls exactly on a step. The forcing
a sin(wt) enters as ctrl = sin(w t_j) of the system's forcing actuators at the
start of step j (their gears are the amplitudes), held over the step, and is passed to ``Batch.rollout`` in
chunks, so that no Python code runs per step.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
from mujoco.batch import Batch

from vibro.engines.base import Segment, failure_mask, period
from vibro.errors import VibroError
from vibro.models import ModelOptions
from vibro.systems.base import System

CHUNK = 2048  # steps per rollout call: bounds the recording buffers


class MujocoEngine:
    """n MuJoCo simulations of a system's model, one omega each.

    Args:
      system: the system; its parameters are written into the MJCF through MjSpec.
      omega: (n,) excitation frequencies, rad/s.
      options: obstacle variant, target timestep (s) and integrator. The timestep
        used is the largest T / N <= options.timestep with N a multiple of
        4 * samples_per_period / gcd.
      samples_per_period: the finest sampling ``advance`` will be asked for.
      model_path: an MJCF file to use instead of the bundled model.
      nthread: threads for the batch, 0 for all cores.
    """

    name = "mujoco"

    def __init__(
        self,
        system: System,
        omega: np.ndarray,
        *,
        options: ModelOptions | None = None,
        samples_per_period: int = 4,
        model_path: Path | str | None = None,
        nthread: int = 0,
    ) -> None:
        options = options or ModelOptions()
        self.system = system
        self.options = options
        self._settings = dict(
            options=options,
            samples_per_period=samples_per_period,
            model_path=model_path,
            nthread=nthread,
        )
        self.omega = np.atleast_1d(np.asarray(omega, dtype=float))
        self.model = system.build_model(options, model_path)
        self.forcing = np.zeros(self.model.nu)
        self.forcing[[self.model.actuator(a).id for a in system.forcing_actuators]] = 1.0
        self.limits = system.runaway_limits()
        grain = math.lcm(4, samples_per_period)
        T = period(self.omega)
        self.steps_per_period = grain * np.ceil(T / (grain * options.timestep)).astype(np.int64)
        self.dt = T / self.steps_per_period
        self.batch = Batch(self.model, nsim=len(self.omega), nthread=nthread)
        self.batch.expand("opt.timestep")[:] = self.dt

    @property
    def nthread(self) -> int:
        return self.batch.nthread

    def with_omega(self, omega: np.ndarray) -> MujocoEngine:
        """The same engine and settings for other frequencies (n',)."""
        return MujocoEngine(self.system, omega, **self._settings)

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

        ``force`` is the obstacle force MuJoCo applied over the step that ends at
        each sample (computed at its start, as mj_step does).
        """
        n = len(self.omega)
        state = np.asarray(state, dtype=float).reshape(n, 4)
        q0 = np.broadcast_to(np.asarray(q0, dtype=np.int64), (n,))
        quarter_steps = self.steps_per_period // 4
        steps = np.asarray(nq, dtype=np.int64) * quarter_steps
        if np.any(steps % samples):
            raise VibroError(f"samples={samples}: must divide the {int(steps.min())} steps of the advance")
        stride = steps // samples
        step0 = q0 * quarter_steps  # integer step count at the start

        batch = self.batch
        batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        batch.time[:] = step0 * self.dt
        batch.qpos[:] = state[:, 0::2]
        batch.qvel[:] = state[:, 1::2]
        batch.forward()

        out = np.full((n, samples, 4), np.nan)
        force = np.full((n, samples), np.nan)
        failed = ~np.isfinite(state).all(axis=1)
        reason = np.where(failed, "non-finite initial state", "").astype(object)
        done = np.zeros(n, dtype=np.int64)  # steps taken
        rows = np.arange(n)
        idle = np.zeros(n, dtype=bool) if active is None else ~np.asarray(active, dtype=bool)
        out[idle] = state[idle, None]
        while True:
            act = rows[(done < steps) & ~failed & ~idle]
            if act.size == 0:
                break
            nstep = int(min(CHUNK, (steps[act] - done[act]).min()))
            j = (step0[act] + done[act])[:, None] + np.arange(nstep)
            ctrl = np.sin(self.omega[act, None] * j * self.dt[act, None])
            try:
                rec = batch.rollout(
                    nstep,
                    control=ctrl[:, :, None] * self.forcing,
                    record=("qpos", "qvel", "qfrc_constraint"),
                    ids=act,
                )
            except mujoco.batch.SimulationError as exc:
                bad = np.isin(act, exc.ids)
                failed[act[bad]] = True
                reason[act[bad]] = "MuJoCo error: " + " ".join(str(exc).split())
                continue
            traj = np.empty((act.size, nstep, 4))
            traj[..., 0::2], traj[..., 1::2] = rec["qpos"], rec["qvel"]
            # samples falling in this chunk: steps k (1-based) with k % stride == 0
            k = done[act, None] + np.arange(1, nstep + 1)
            take = k % stride[act, None] == 0
            sim, col = np.nonzero(take)
            slot = k[sim, col] // stride[act][sim] - 1
            out[act[sim], slot] = traj[sim, col]
            impact = self.system.mujoco_impact_force(self.options, traj, rec["qfrc_constraint"])
            force[act[sim], slot] = impact[sim, col]
            done[act] += nstep

            warned = batch.warning[act, :, 1].any(axis=1)
            runaway = failure_mask(traj, position_limit=self.limits[0], velocity_limit=self.limits[1])
            for i in act[warned | runaway]:
                failed[i] = True
                reason[i] = self._warning_text(i) or "diverged: non-finite or runaway state"
        out[failed] = np.nan
        force[failed] = np.nan
        t = (step0[:, None] + stride[:, None] * np.arange(1, samples + 1)) * self.dt[:, None]
        return Segment(t=t, state=out, force=force, failed=failed, reason=reason.astype(str))

    def _warning_text(self, sim: int) -> str:
        counts = self.batch.warning[sim, :, 1]
        names = [mujoco.mjtWarning(w).name for w in np.flatnonzero(counts)]
        return f"MuJoCo warning: {', '.join(names)}" if names else ""
