"""A continuation of the period-1 orbit in omega, with its Floquet multipliers and the
bifurcation points found on the way.

    python examples/continuation.py [--range 3.4:3.9]
"""

import argparse

import numpy as np

import vibro
from vibro.orbits.shooting import shoot


def main(argv: list[str] | None = None) -> vibro.Continuation:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--range", default="3.4:3.9", help="omega LO:HI, rad/s")
    args = parser.parse_args(argv)
    lo, hi = (float(v) for v in args.range.split(":"))
    start = (lo + hi) / 2
    family = vibro.Family()  # omega, on the paper's oscillator
    # a first orbit: the state after the transient from rest, polished by shooting
    run = vibro.simulate(omega=start, engine="reference", periods=1)
    orbit = shoot(family.engine(start), run.poincare[-1][None])
    result = vibro.continue_orbits(family, orbit.state[0], start, bounds=(lo, hi), max_period=2)
    for branch in result.branches:
        mu = np.abs(branch.multipliers).max(axis=1)
        print(
            f"period-{branch.period}: omega {branch.values.min():.4f}-{branch.values.max():.4f}, "
            f"|mu| {mu.min():.3f}-{mu.max():.3f}"
        )
        for bif in branch.bifurcations:
            print(f"  {bif.kind} at omega = {bif.value:.7f} (bracket {bif.bracket:.1e})")
    return result


if __name__ == "__main__":
    main()
