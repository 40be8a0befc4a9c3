"""Sweep speed, measured against the raw engine and a naive loop in the same process.

    python scripts/bench_sweep.py            # everything, including the full paper sweeps
    python scripts/bench_sweep.py --quick    # engine figures and a 32-omega sweep only

Prints, for the vibro-impact contact model:
  1. raw engine throughput: Batch.step(nstep) on 64 simulations, 1 and 2 threads;
  2. a naive Python loop of mj_step per omega (one MjData, ctrl set every step);
  3. the sweep driver (batched rollouts, forcing, section sampling) at uniform dt, 1 and 2
     threads, and impact-refined, split into fine steps, coarse steps and the Python driver;
  4. ``vibro simulate --omega 1.3`` at its defaults (150 s transient, 20 periods sampled every
     1 ms), both engines, against the same run without its samples (a one-point sweep);
  5. the paper's sweep as a user runs it, ``vibro sweep --omega 0.5:7:0.02 --lyapunov`` at its
     defaults (MuJoCo: Euler 2.5e-5 around impacts, RK4 3e-3 in free flight; and the exact
     reference, in 2 worker processes and in 1), and where their labels differ.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco.batch import Batch

import vibro
from vibro.dynamics.settle import orbit_points
from vibro.engines.mujoco.engine import MujocoEngine, StepTally
from vibro.engines.mujoco.mjcf import build_model, system_stepping
from vibro.engines.mujoco.options import ModelOptions
from vibro.studies.figures import PAPER_OMEGA
from vibro.sweeps.classify import agreement, classify
from vibro.sweeps.result import SweepResult, load_sweep
from vibro.systems.oscillator import ImpactOscillator
from vibro.systems.registry import load_system


def oscillator() -> ImpactOscillator:
    """The seed's vibro-impact oscillator at its file's parameters."""
    return ImpactOscillator(load_system("vibro-impact"))


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def raw_engine(
    nthread: int,
    *,
    nsim: int = 64,
    nstep: int = 20000,
    integrator=mujoco.mjtIntegrator.mjINT_EULER,
    timestep=1e-4,
) -> float:
    """sim-steps/s of Batch.step on the contact model, impacting (Euler, dt = 1e-4 by default)."""
    model = build_model(oscillator(), ModelOptions(timestep=timestep))
    model.opt.integrator = integrator
    batch = Batch(model, nsim=nsim, nthread=nthread)
    batch.qvel[:, 1] = np.linspace(0.1, 1.0, nsim)  # m2 towards the wall: impacts in the run
    batch.ctrl[:] = 1.0
    batch.step(nstep=100)
    start = time.perf_counter()
    batch.step(nstep=nstep)
    return nsim * nstep / (time.perf_counter() - start)


def naive_loop(omega: np.ndarray, *, seconds: float = 5.0) -> float:
    """sim-steps/s of a Python mj_step loop, one omega after another."""
    model = build_model(oscillator(), ModelOptions(timestep=1e-4))
    data = mujoco.MjData(model)
    steps = int(seconds / model.opt.timestep)
    start = time.perf_counter()
    for w in omega:
        mujoco.mj_resetData(model, data)
        for _ in range(steps):
            data.ctrl[:] = np.sin(w * data.time)
            mujoco.mj_step(model, data)
    return len(omega) * steps / (time.perf_counter() - start)


def sweep_driver(
    omega: np.ndarray, *, nthread: int, coarse_dt: float | None, dt: float
) -> tuple[float, float, StepTally]:
    """(wall s, equivalent uniform-dt sim-steps/s, steps taken) of orbit_points with LLE."""
    tally = StepTally()
    engine = MujocoEngine(
        oscillator(),
        omega,
        options=ModelOptions(timestep=dt),
        coarse_dt=coarse_dt,
        nthread=nthread,
        tally=tally,
    )
    start = time.perf_counter()
    orbits = orbit_points(engine, np.zeros(4), transient=30.0, periods=20, lyapunov=True, early_stop=False)
    wall = time.perf_counter() - start
    kept = orbits.count * 2 * np.pi / omega  # the twin runs over the kept part
    steps = (orbits.sim_time + kept).sum() / dt
    return wall, steps / wall, tally


def cli_sweep(engine: str, out: Path, *options: str) -> tuple[float, SweepResult]:
    """(wall s, result) of ``vibro sweep --omega 0.5:7:0.02 --lyapunov`` at its defaults."""
    command = [sys.executable, "-m", "vibro", "sweep", "--omega", PAPER_OMEGA, "--lyapunov", *options]
    start = time.perf_counter()
    subprocess.run([*command, "--engine", engine, "--out", str(out), "--quiet"], check=True)
    return time.perf_counter() - start, load_sweep(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the full paper sweeps")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, {cpu_name()}; mujoco {mujoco.__version__}")

    raw = {t: raw_engine(t) for t in (1, 2)}
    print(
        f"1. raw Batch.step, 64 sims:   1 thread {raw[1] / 1e6:.2f} M steps/s, "
        f"2 threads {raw[2] / 1e6:.2f} M steps/s, speed-up {raw[2] / raw[1]:.2f}x"
    )
    naive = naive_loop(np.array([1.3, 4.64]))
    print(
        f"2. naive mj_step loop:        {naive / 1e6:.2f} M steps/s "
        f"({raw[2] / naive:.1f}x slower than the 2-thread batch)"
    )

    omega = np.linspace(4.0, 4.96, 32)
    for t in (1, 2):
        wall, rate, _ = sweep_driver(omega, nthread=t, coarse_dt=None, dt=1e-4)
        print(
            f"3. sweep driver, uniform dt=1e-4, {len(omega)} omegas, {t} thread(s): {wall:.1f} s, "
            f"{rate / 1e6:.2f} M steps/s ({rate / raw[t]:.0%} of raw)"
        )
        if t == 1:
            single = wall
    print(f"   driver thread speed-up: {single / wall:.2f}x")
    fine_dt, coarse_dt = system_stepping(oscillator())
    wall, rate, tally = sweep_driver(omega, nthread=0, coarse_dt=coarse_dt, dt=fine_dt)
    rk4 = raw_engine(2, integrator=mujoco.mjtIntegrator.mjINT_RK4, timestep=coarse_dt)
    stepping = tally.fine_seconds + tally.coarse_seconds
    print(
        f"   impact-refined (Euler {fine_dt:g} at impacts, RK4 {coarse_dt:g} free): {wall:.1f} s, "
        f"{rate / 1e6:.2f} M equivalent dt={fine_dt:g} steps/s ({rate / raw[2]:.1f}x raw)\n"
        f"     fine   {tally.fine_steps / 1e6:6.2f} M steps in {tally.fine_seconds:5.1f} s "
        f"({tally.fine_steps / tally.fine_seconds / raw[2]:.0%} of raw Euler)\n"
        f"     coarse {tally.coarse_steps / 1e6:6.2f} M steps in {tally.coarse_seconds:5.1f} s "
        f"({tally.coarse_steps / tally.coarse_seconds / rk4:.0%} of raw RK4, {rk4 / 1e6:.2f} M steps/s)\n"
        f"     driver and checks (Python) {wall - stepping:5.1f} s, {tally.calls} rollout calls"
    )

    for engine in ("mujoco", "reference"):
        start = time.perf_counter()
        run = vibro.simulate(omega=1.3, engine=engine)
        wall = time.perf_counter() - start
        start = time.perf_counter()
        vibro.sweep(omega=[1.3], engine=engine, periods=20, early_stop=False, progress=False, nthread=1)
        bare = time.perf_counter() - start
        print(
            f"4. vibro simulate --omega 1.3 --engine {engine}: {wall:.2f} s for {run.t.size} samples; "
            f"the same run's section points alone {bare:.2f} s"
        )

    if args.quick:
        return
    with tempfile.TemporaryDirectory() as tmp:
        runs = {engine: cli_sweep(engine, Path(tmp) / f"{engine}.npz") for engine in ("mujoco", "reference")}
        one_core, _ = cli_sweep("reference", Path(tmp) / "one.npz", "--threads", "1")
    for engine, (wall, result) in runs.items():
        stopped = (result.count < result.config.run.periods).sum()
        print(
            f"5. vibro sweep --omega {PAPER_OMEGA} --lyapunov --engine {engine}: {len(result.omega)} omegas, "
            f"{wall:.1f} s ({stopped} stopped early as periodic, {(result.status != 'ok').sum()} failed)"
        )
    speedup = one_core / runs["reference"][0]
    print(f"   reference on 1 core (--threads 1): {one_core:.1f} s, 1 -> 2 processes {speedup:.2f}x")
    mj, ref = runs["mujoco"][1], runs["reference"][1]
    agree = agreement(mj, ref)
    raw = classify(mj) == classify(ref)
    print(
        f"   labels: MuJoCo = reference at {agree.same.sum()}/{raw.size} omegas at their common "
        f"resolution ({raw.sum()} as labelled), same category at {agree.same_category.sum()}/{raw.size}"
    )
    for i in np.flatnonzero(~agree.same):
        print(f"     omega {mj.omega[i]:.2f}: MuJoCo {agree.labels[0][i]}, reference {agree.labels[1][i]}")


if __name__ == "__main__":
    main()
