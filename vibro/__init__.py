"""vibro: a MuJoCo toolkit for impact (non-smooth) dynamics.

The public API is this module: a system, a function, keyword options, with the CLI's defaults.

    import vibro
    run = vibro.simulate(omega=6.0)                      # = vibro simulate --omega 6
    diagram = vibro.sweep(omega="0.5:7:0.02", engine="reference", lyapunov=True)
    diagram.plot()                                       # a matplotlib Figure
    again = vibro.load("sweep.npz")                      # any result file, typed

``import vibro`` imports neither matplotlib, nor rerun, nor distributed.
"""

from vibro._api import load, simulate, sweep
from vibro._version import __version__
from vibro.attractors.basins import BasinConfig, BasinResult, run_basins
from vibro.dynamics.simulate import RunConfig, RunResult
from vibro.engines.mujoco.options import ModelOptions
from vibro.errors import VibroError
from vibro.orbits.continuation.problem import Continuation, Family
from vibro.orbits.continuation.switching import continue_orbits
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.result import SweepResult
from vibro.systems.description import Parameters, SystemDescription
from vibro.systems.registry import load_system

basins = run_basins

__all__ = [
    "BasinConfig",
    "BasinResult",
    "Continuation",
    "Family",
    "ModelOptions",
    "Parameters",
    "RunConfig",
    "RunResult",
    "SweepConfig",
    "SweepResult",
    "SystemDescription",
    "VibroError",
    "__version__",
    "basins",
    "continue_orbits",
    "load",
    "load_system",
    "simulate",
    "sweep",
]
