"""Your own system from a file: a sweep of the vibration absorber with end stops, and a 2-D map
of its labels over omega and the force amplitude.

    python examples/own_system.py [--step 0.5] [--forces 10,20,30] [--figure absorber_map.png]
"""

import argparse
from pathlib import Path

import vibro
from vibro.plots.maps import plot_map

SYSTEM = Path(__file__).resolve().parent.parent / "docs" / "systems" / "absorber.toml"


def main(argv: list[str] | None = None) -> vibro.SweepResult:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=float, default=0.5, help="omega step, rad/s")
    parser.add_argument("--forces", default="10:40:5", help="force amplitudes F, N")
    parser.add_argument("--figure", default="absorber_map.png")
    args = parser.parse_args(argv)
    system = vibro.load_system(SYSTEM)
    print(system.title, "parameters:", ", ".join(system.parameters.names))
    swept = vibro.sweep(
        str(SYSTEM),
        omega=f"20:45:{args.step}",
        param="F",
        values=args.forces,
        engine="reference",
        lyapunov=True,
    )
    plot_map(Path(args.figure), swept)  # (a) LLE, (b) labels over omega x F
    return swept


if __name__ == "__main__":
    main()
