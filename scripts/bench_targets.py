"""The speed targets of issue #21, each job run as a user runs it (the CLI at its defaults, in a
subprocess), against the issue's measurements and raw MuJoCo stepping measured in the same run.

    python scripts/bench_targets.py                 # every job (about 40 min on 2 cores)
    python scripts/bench_targets.py --skip figures  # leave out jobs by name (repeatable)

Prints the machine, the raw ``Batch.step`` throughput (Euler and RK4 on the contact model, 2
threads: the same-run baseline that says how fast this machine steps MuJoCo today) and the exact
engine's (its compiled loop on the paper's grid from rest, one core), then one row per job: the
issue's "today" (quiet, 2026-12-16, MuJoCo 4.1.0), the target, and the time measured now. The
MuJoCo basin map is timed at SMALL x SMALL and extrapolated to 100 x 100 by its time per run
(its runs are independent and batched 500 at a time either way), as the issue did. Run it alone:
on a 2-core machine a benchmark timed beside another job means little.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_sweep import cpu_name, oscillator, raw_engine  # noqa: E402

from vibro.engines.reference import ReferenceEngine  # noqa: E402
from vibro.studies.figures import PAPER_OMEGA  # noqa: E402
from vibro.sweeps.config import parse_range  # noqa: E402

SMALL = 41  # the MuJoCo basin map's side (4 batches of runs), timed and extrapolated to 100 x 100


@dataclass(frozen=True)
class Job:
    """One row of the issue's table: name, what it runs (the interpreter's arguments, ``cli``; {tmp}
    is a fresh folder), the issue's time today and its target (s), and the factor its time is
    scaled by."""

    name: str
    title: str
    argv: tuple[str, ...]
    today: float
    target: float
    scale: float = 1.0


def cli(*args: str) -> tuple[str, ...]:
    """The interpreter's arguments of ``vibro ARGS --quiet``."""
    return ("-m", "vibro", *args, "--quiet")


# the quarter car's Fig. 9 and Fig. 10 (both engines, 79 speeds), as ``vibro figures`` draws them
QUARTER_CAR = (
    "from pathlib import Path; import sys; from vibro.plots.quarter_car import quarter_car_figures; "
    "quarter_car_figures(Path(sys.argv[1]))"
)

JOBS = (
    Job(
        "simulate-mujoco",
        "vibro simulate --omega 1.3, MuJoCo",
        cli("simulate", "--omega", "1.3", "--engine", "mujoco", "--out", "{tmp}/sim-mujoco.npz"),
        16.6,
        2.0,
    ),
    Job(
        "simulate-reference",
        "vibro simulate --omega 1.3, exact",
        cli("simulate", "--omega", "1.3", "--engine", "reference", "--out", "{tmp}/sim-reference.npz"),
        33.6,
        2.0,
    ),
    Job(
        "sweep-mujoco",
        f"MuJoCo vibro sweep --omega {PAPER_OMEGA} --lyapunov",
        cli("sweep", "--omega", PAPER_OMEGA, "--lyapunov", "--engine", "mujoco", "--out", "{tmp}/mj.npz"),
        298.0,
        90.0,
    ),
    Job(
        "sweep-reference",
        "exact sweep, same grid",
        cli("sweep", "--omega", PAPER_OMEGA, "--lyapunov", "--engine", "reference", "--out", "{tmp}/ref.npz"),
        7.0,
        3.0,
    ),
    Job(
        "continue",
        "vibro continue --omega-bounds 0.5:7 (from the exact sweep)",
        cli(
            "continue", "--omega-bounds", "0.5:7",
            "--from-sweep", "{tmp}/ref.npz", "--out-dir", "{tmp}/orbits",
        ),
        658.0,
        180.0,
    ),
    Job(
        "basins-reference",
        "exact 201 x 201 basin map at omega = 6",
        cli(
            "basins", "--omega", "6", "--engine", "reference",
            "--grid", "x2=-0.05:0.03:0.0004,v2=-0.5:0.5:0.005",
            "--out", "{tmp}/bref.npz", "--figure", "{tmp}/bref.png",
        ),
        190.0,
        60.0,
    ),
    Job(
        "basins-mujoco",
        f"MuJoCo 100 x 100 basin map at omega = 6 ({SMALL} x {SMALL}, extrapolated)",
        cli(
            "basins", "--omega", "6", "--engine", "mujoco",
            "--grid", f"x2=-0.05:0.03:{0.08 / (SMALL - 1):g},v2=-0.5:0.5:{1 / (SMALL - 1):g}",
            "--out", "{tmp}/bmj.npz", "--figure", "{tmp}/bmj.png",
        ),
        1800.0,
        600.0,
        scale=100**2 / SMALL**2,
    ),
    Job(
        "quarter-car",
        "quarter car, Fig. 9 and 10 (79 speeds, both engines)",
        ("-c", QUARTER_CAR, "{tmp}/car"),
        120.0,
        20.0,
    ),
    Job("figures", "vibro figures from scratch", cli("figures", "--out-dir", "{tmp}/figures"), 495.0, 180.0),
)  # fmt: skip


def raw_exact(periods: int = 100) -> float:
    """Forcing periods per second of the exact engine: every omega of the paper's grid advanced
    ``periods`` periods from rest in one call, on one core (its compiled loop compiled first)."""
    engine = ReferenceEngine(oscillator(), parse_range(PAPER_OMEGA, name="omega"))
    n = len(engine.omega)
    engine.with_omega(engine.omega[:1]).advance(np.zeros((1, 4)), np.zeros(1, dtype=int), 4)
    start = time.perf_counter()
    engine.advance(np.zeros((n, 4)), np.zeros(n, dtype=int), 4 * periods)
    return n * periods / (time.perf_counter() - start)


def run_job(job: Job, tmp: Path) -> float:
    """The job's wall time (s), scaled by job.scale; raises if the command fails."""
    argv = [a.replace("{tmp}", str(tmp)) for a in job.argv]
    start = time.perf_counter()
    subprocess.run([sys.executable, *argv], check=True)
    return (time.perf_counter() - start) * job.scale


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip", action="append", default=[], choices=[j.name for j in JOBS])
    args = parser.parse_args()
    if "continue" not in args.skip and "sweep-reference" in args.skip:
        parser.error("continue starts from the sweep-reference job's sweep: skip both or neither")
    print(f"machine: {os.cpu_count()} cores, {cpu_name()}; mujoco {mujoco.__version__}")
    euler = raw_engine(2)
    rk4 = raw_engine(2, integrator=mujoco.mjtIntegrator.mjINT_RK4, timestep=3e-3)
    print(f"raw Batch.step, 64 sims, 2 threads: Euler {euler / 1e6:.2f} M steps/s, RK4 {rk4 / 1e6:.2f} M/s")
    print(f"exact engine, the paper's grid from rest, 1 core: {raw_exact() / 1e3:.1f} k periods/s")
    print(f"{'job':<66} {'today s':>8} {'target s':>9} {'now s':>8}  met")
    with tempfile.TemporaryDirectory() as tmp:
        for job in JOBS:
            if job.name in args.skip:
                continue
            now = run_job(job, Path(tmp))
            met = "yes" if now <= job.target else "no"
            print(f"{job.title:<66} {job.today:8.1f} {job.target:9.1f} {now:8.1f}  {met}", flush=True)


if __name__ == "__main__":
    main()
