"""The paper's Fig. 2 from Python: the exact engine's bifurcation diagram and LLE over omega.

python examples/paper_fig2.py [--step 0.02] [--figure fig2.png]      (about 10 s on 2 cores)
"""

import argparse

from matplotlib.figure import Figure

import vibro
from vibro.plots.results import lle_curve


def main(argv: list[str] | None = None) -> Figure:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=float, default=0.02, help="omega step, rad/s")
    parser.add_argument("--figure", default="fig2.png")
    args = parser.parse_args(argv)
    diagram = vibro.sweep(omega=f"0.5:7:{args.step}", engine="reference", lyapunov=True)
    fig = Figure(figsize=(10, 6), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    diagram.plot(ax=top)  # x2 at the section against omega
    lle_curve(diagram, ax=bottom)  # the LLE with its chaos threshold
    fig.savefig(args.figure, dpi=120)
    return fig


if __name__ == "__main__":
    main()
