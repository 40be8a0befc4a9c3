"""Benchmark: the exact engine's trajectory samples (``vibro simulate``'s 1 ms samples of the kept
part), read off each step's exact solution at once, against a baseline in the same run that
steps to every sample in turn, one call per sample (before 0.2.0 the engine took one planned step
per sample within a call, a little less overhead: `vibro simulate --omega 1.3 --engine reference`
took 31 s, now 0.2 s).

    python scripts/bench_samples.py [--omega 1.3] [--periods 20]

Prints both wall times, the speed-up, and the largest difference of the samples in units of the
state scale. Run it alone: on a 2-core machine a benchmark timed beside another job means little.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from vibro.dynamics.poincare import first_section
from vibro.dynamics.simulate import RunConfig
from vibro.engines.base import period
from vibro.engines.reference import ReferenceEngine
from vibro.systems.scales import state_scale


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--omega", type=float, default=1.3)
    parser.add_argument("--periods", type=int, default=20)
    parser.add_argument("--sample-dt", type=float, default=1e-3)
    args = parser.parse_args()
    system = RunConfig(engine="reference").make_system()
    engine = ReferenceEngine(system, [args.omega])
    T = float(period(engine.omega)[0])
    q = first_section(engine.omega, 150.0)
    state = engine.advance(np.zeros((1, 4)), np.zeros(1, dtype=np.int64), q).last
    spp = 4 * math.ceil(T / (4 * args.sample_dt))  # samples per period, as ``simulate`` takes them
    total = spp * args.periods

    start = time.perf_counter()
    fast = engine.advance(state, q, 4 * args.periods, samples=total).state[0]
    new = time.perf_counter() - start

    start = time.perf_counter()  # baseline: one call, so one planned step at least, per sample
    x, rows = state.copy(), []
    for k in range(total):  # each advances 4 / spp quarter periods from the sample before
        x = engine.advance(x, q + 4 * k / spp, 4 / spp, samples=1).last
        rows.append(x[0])
    old = time.perf_counter() - start
    slow = np.array(rows)

    scale = state_scale(system)
    err = np.abs(fast - slow).max(axis=0) / scale
    print(f"omega = {args.omega:g} rad/s, {args.periods} periods of T = {T:.3f} s, {total} samples")
    print(f"  baseline, one call per sample: {old:8.2f} s")
    print(f"  samples read off the steps:    {new:8.2f} s   ({old / new:.0f}x)")
    print(f"  largest difference: {err.max():.1e} of the state scale")


if __name__ == "__main__":
    main()
