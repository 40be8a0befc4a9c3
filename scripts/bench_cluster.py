"""The dask backend: a map's time in-process and on a LocalCluster, and the coordinator's peak
memory against the grid size.

    python scripts/bench_cluster.py             # both parts (about 10 min on 2 cores)
    python scripts/bench_cluster.py --memory    # the memory part only

1. The example map's sweep (``vibro.studies.figures.map_sweep("reference")``, every other omega: 33 x 11
   points) in-process on 1 and on 2 cores (worker processes), and on a LocalCluster of 1 and of
   2 workers; the results must be bit-identical.
2. omega x B grids of 10^3, 10^4 and 10^5 tiny runs (exact engine, 1 s transient, 1 point kept,
   no LLE) on a 2-worker LocalCluster, so that the time is the coordinator's and the
   scheduler's, not the physics'. Each size runs in a fresh process, so that its peak RSS
   (``ru_maxrss``) is its own.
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

    from vibro.dynamics.simulate import RunConfig
    from vibro.jobs.cluster import connect
    from vibro.sweeps.config import SweepConfig
    from vibro.sweeps.run import run_sweep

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
        f"2. {points:>7} points, {tasks:>5} tasks: {wall:6.1f} s ({1e3 * wall / tasks:.1f} ms per task), "
        f"coordinator peak RSS {peak:.0f} MB ({before:.0f} MB before the cluster), "
        f"file {os.path.getsize(out) / 1e6:.1f} MB, {int(result.ok.sum())} ok"
    )


def map_times() -> None:
    import dataclasses

    import numpy as np

    from vibro.jobs.cluster import connect
    from vibro.studies.figures import map_sweep
    from vibro.sweeps.run import run_sweep

    config = map_sweep("reference")
    config = dataclasses.replace(config, omega=config.omega[::2])
    points = int(np.prod(config.shape))
    results = {}
    for cores in (1, 2):
        start = time.perf_counter()
        results[f"in-process, {cores} core(s)"] = run_sweep(
            dataclasses.replace(config, nthread=cores), progress=False
        )
        print(f"1. map {points} points, in-process on {cores} core(s): {time.perf_counter() - start:6.1f} s")
    for workers in (1, 2):
        with connect(workers=workers) as client:
            start = time.perf_counter()
            results[f"LocalCluster {workers}"] = run_sweep(config, progress=False, client=client)
            wall = time.perf_counter() - start
        print(f"1. map {points} points, LocalCluster of {workers} worker(s): {wall:6.1f} s")
    first = next(iter(results.values()))
    same = all(np.array_equal(first.lle, r.lle, equal_nan=True) for r in results.values())
    print(f"   bit-identical LLE across the four: {same}")


def main() -> None:
    if len(sys.argv) == 3:
        one(int(sys.argv[1]), sys.argv[2])
        return
    print(f"machine: {os.cpu_count()} cores; LocalClusters of single-threaded worker processes")
    if "--memory" not in sys.argv:
        map_times()
    with tempfile.TemporaryDirectory() as tmp:
        for points in SIZES:
            subprocess.run([sys.executable, __file__, str(points), f"{tmp}/{points}.npz"], check=True)


if __name__ == "__main__":
    main()
