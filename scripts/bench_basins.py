"""Basin map speed, against raw ``mujoco.batch.Batch.step`` measured in the same process.

    python scripts/bench_basins.py                        # 200 x 200 at omega = 6, MuJoCo
    python scripts/bench_basins.py --size 30              # 30 x 30, extrapolated to 200 x 200
    python scripts/bench_basins.py --engine reference     # the exact engine, 200 x 200

Prints:
  1. raw Batch.step on the contact model, impacting: Euler at the basins' dt and RK4 at their
     free-flight step, on the same threads;
  2. the basin map (``vibro.attractors.basins.run_basins``, MuJoCo, worker processes): its wall time, the
     runs' simulated seconds, and the equivalent sim-steps/s at dt (simulated seconds / dt: what
     a uniform-dt engine would have to step; the LLE twins not counted) against raw Euler;
     (a smaller grid is extrapolated to 200 x 200 by its time per run: runs are independent and
     batched 500 at a time either way);
  3. the attractors found and their basin fractions.

Settling: at omega = 6 (and 3.4) every run of the exact engine from the default box settles by
130 s of simulated time (early stop at 1e-6 m), so the default transient is 150 s.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco.batch import Batch

sys.path.insert(0, str(Path(__file__).parent))
from bench_sweep import cpu_name  # noqa: E402

from vibro.attractors.basins import STEPPING, BasinConfig, run_basins  # noqa: E402
from vibro.dynamics.poincare import PERIOD_RTOL  # noqa: E402
from vibro.dynamics.simulate import RunConfig  # noqa: E402
from vibro.engines.mujoco.mjcf import build_model
from vibro.engines.mujoco.options import ModelOptions  # noqa: E402
from vibro.sweeps.config import SweepConfig  # noqa: E402
from vibro.systems.oscillator import ImpactOscillator  # noqa: E402
from vibro.systems.registry import load_system  # noqa: E402

# runs stop early once their last 4k points repeat to the label tolerance (1e-6 m), as ``vibro
# basins`` does, not to the sweeps' vibro.dynamics.settle.EARLY_STOP_RTOL (1e-9 m)
EARLY_STOP_RTOL = PERIOD_RTOL


def raw_batch(
    integrator: int, timestep: float, nthread: int, *, impacting: bool, nsim: int = 512, seconds: float = 2.0
) -> float:
    """sim-steps/s of Batch.step on the contact model: the masses moving into the wall (impacting),
    or swinging clear of it (free flight, where the basin runs use RK4)."""
    model = build_model(ImpactOscillator(load_system("vibro-impact")), ModelOptions(timestep=timestep))
    model.opt.integrator = integrator
    batch = Batch(model, nsim=nsim, nthread=nthread)
    batch.qvel[:, 1] = np.linspace(0.1, 0.5, nsim) if impacting else np.linspace(-0.1, 0.1, nsim)
    batch.step(nstep=10)
    nstep = max(10, round(seconds / timestep))
    start = time.perf_counter()
    batch.step(nstep=nstep)
    return nsim * nstep / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--omega", type=float, default=6.0, help="rad/s (default: 6)")
    parser.add_argument("--engine", default="mujoco", choices=("mujoco", "reference"))
    parser.add_argument("--size", type=int, default=200, help="grid points per axis (default: 200)")
    parser.add_argument("--transient", type=float, default=150.0, help="s (default: 150)")
    parser.add_argument("--periods", type=int, default=30, help="kept at most (default: 30)")
    parser.add_argument("--threads", type=int, default=0, help="worker processes (default: 0, all cores)")
    parser.add_argument("--out", type=Path, help="keep the basins file here")
    args = parser.parse_args()
    threads = args.threads or os.cpu_count() or 1
    dt, coarse = STEPPING
    print(f"machine: {os.cpu_count()} cores, {cpu_name()}; mujoco {mujoco.__version__}")
    euler = raw_batch(int(mujoco.mjtIntegrator.mjINT_EULER), dt, threads, impacting=True)
    rk4 = raw_batch(int(mujoco.mjtIntegrator.mjINT_RK4), coarse, threads, impacting=False, seconds=20.0)
    print(
        f"1. raw Batch.step, 512 sims, {threads} thread(s): Euler dt={dt:g}, impacting, {euler / 1e6:.3f} M "
        f"steps/s; RK4 dt={coarse:g}, free flight, {rk4 / 1e6:.3f} M steps/s ({rk4 * coarse:.0f} sim-s/s)"
    )
    axis = np.linspace(-0.05, 0.03, args.size), np.linspace(-0.5, 0.5, args.size)
    run = RunConfig(
        engine=args.engine,
        model=ModelOptions(timestep=dt),
        coarse_dt=coarse if args.engine == "mujoco" else None,
        transient=args.transient,
        periods=args.periods,
    )
    config = BasinConfig(
        sweep=SweepConfig(
            run=run, omega=(args.omega,), lyapunov=True, tol=EARLY_STOP_RTOL, chunk=500, nthread=args.threads
        ),
        axes=(("x2", tuple(axis[0].tolist())), ("v2", tuple(axis[1].tolist()))),
    )
    start = time.perf_counter()
    # a benchmark: its --out is written over, and its size is its own choice (no estimate refusal)
    result = run_basins(config, out=args.out, force=True, progress=False, yes=True)
    wall = time.perf_counter() - start
    sim = float(result.sim_time.sum())
    rate = result.steps() / wall
    per_run = wall / result.status.size
    print(
        f"2. basin map {args.size} x {args.size} at omega = {args.omega:g} rad/s, {args.engine} "
        f"(transient <= "
        f"{args.transient:g} s, <= {args.periods} periods kept, early stop, LLE), {threads} process(es): "
        f"{wall:.1f} s = {wall / 60:.1f} min ({1e3 * per_run:.1f} ms per run; 200 x 200: "
        f"{40000 * per_run / 60:.1f} min)\n"
        f"   {sim:.3g} simulated s ({sim / result.status.size:.1f} s per run, LLE twins not counted), "
        f"{sim / wall:.0f} sim-s/s"
    )
    if args.engine == "mujoco":
        rate = result.steps() / wall
        print(
            f"   equivalent {rate / 1e6:.2f} M sim-steps/s at dt={dt:g} = {rate / euler:.1f}x raw Euler "
            f"Batch.step; {sim / wall / (rk4 * coarse):.0%} of raw RK4's sim-s/s (the bound: all free flight)"
        )
    print(f"3. {result.identification(0).summary()}")


if __name__ == "__main__":
    main()
