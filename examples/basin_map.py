"""A basin map: which attractor each initial state (x2, x2') settles on at one omega.

python examples/basin_map.py [--omega 6.0] [--step 0.004] [--figure basins.png]
"""

import argparse

import numpy as np

import vibro
from vibro.plots.basins import plot_basin_map


def main(argv: list[str] | None = None) -> vibro.BasinResult:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--omega", type=float, default=6.0, help="rad/s")
    parser.add_argument("--step", type=float, default=0.004, help="grid step of x2, m (x2' 25x as coarse)")
    parser.add_argument("--figure", default="basins.png")
    args = parser.parse_args(argv)
    run = vibro.RunConfig(engine="reference")
    sweep = vibro.SweepConfig(run=run, omega=(args.omega,), lyapunov=True)
    x2 = tuple(np.arange(-0.05, 0.03 + 1e-12, args.step))
    v2 = tuple(np.arange(-0.5, 0.5 + 1e-12, 25 * args.step))
    result = vibro.basins(vibro.BasinConfig(sweep=sweep, axes=(("x2", x2), ("v2", v2))))
    plot_basin_map(args.figure, result)
    return result


if __name__ == "__main__":
    main()
