"""The dask backend's coordinator: its peak memory against the grid size, and the time per task.

    python scripts/bench_cluster.py             # 10^3, 10^4 and 10^5 points on a 2-worker LocalCluster

Each grid is omega x B of tiny runs (exact engine, 1 s transient, 1 point kept, no LLE), so the
time is the coordinator's and the scheduler's, not the physics'. Each size runs in a fresh
process, so that its peak RSS (``ru_maxrss``) is its own.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

SIZES = (1_000, 10_000, 100_000)


def one(points: int, out: str) -> None:
    import resource

    import numpy as np

    from vibro.cluster import connect
    from vibro.simulate import RunConfig
    from vibro.sweep import SweepConfig, run_sweep

    columns = 1000 if points >= 1000 else points
    rows = points // columns
    run = RunConfig(engine="reference", transient=1.0, periods=1)
    config = SweepConfig(
        run=run,
        omega=tuple(np.linspace(0.5, 7.0, columns)),
        param="B",
        values=tuple(np.linspace(0.01, 0.03, rows)),
        lyapunov=False,
        early_stop=False,
    )
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    with connect(workers=2) as client:
        start = time.perf_counter()
        result = run_sweep(config, out=out, progress=False, client=client)
        wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    tasks = -(-columns // config.chunk) * rows
    print(
        f"{points:>7} points, {tasks:>5} tasks: {wall:6.1f} s ({1e3 * wall / tasks:.1f} ms per task), "
        f"coordinator peak RSS {peak:.0f} MB ({before:.0f} MB before the cluster), "
        f"file {os.path.getsize(out) / 1e6:.1f} MB, {int(result.ok.sum())} ok"
    )


def main() -> None:
    if len(sys.argv) == 3:
        one(int(sys.argv[1]), sys.argv[2])
        return
    print(f"machine: {os.cpu_count()} cores; a LocalCluster of 2 single-threaded worker processes")
    with tempfile.TemporaryDirectory() as tmp:
        for points in SIZES:
            subprocess.run([sys.executable, __file__, str(points), f"{tmp}/{points}.npz"], check=True)


if __name__ == "__main__":
    main()
