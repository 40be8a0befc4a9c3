"""Drawings of one result into a given matplotlib ``ax``, each returning its Figure
(``RunResult.plot``, ``SweepResult.plot``), and the engine labels every figure uses.

Imports no result module: the result types are only annotations here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from vibro.engines.registry import ENGINE_KINDS
from vibro.systems.scales import lle_tolerance

if TYPE_CHECKING:
    from vibro.dynamics.simulate import RunConfig, RunResult
    from vibro.sweeps.result import SweepResult

EXACT_COLOR, STEPPED_COLOR = "tab:orange", "tab:blue"  # the exact engine (the reference), the others
STEP_COLOR = "gold"  # the points whose label changes at dt / 2


def engine_label(run: RunConfig) -> str:
    """'MuJoCo contact, Euler, dt = 1e-04 s' or 'reference (exact, offset force)'."""
    kind = ENGINE_KINDS[run.engine]
    if not kind.mujoco_model:
        return f"{kind.title} (exact, {run.obstacle_force} force)"
    return f"{kind.title} {run.model.obstacle}, {run.model.integrator}, dt = {run.model.timestep:g} s"


def engine_color(engine: str) -> str:
    """The colour of an engine's results: the exact engine's (the reference), or the others'."""
    return EXACT_COLOR if ENGINE_KINDS[engine].exact else STEPPED_COLOR


def sweep_label(result: SweepResult) -> str:
    """``engine_label`` with MuJoCo's impact-refined stepping: '... dt = 2.5e-05 s around impacts,
    free flight RK4 at 0.003 s'."""
    run = result.config.run
    if ENGINE_KINDS[run.engine].mujoco_model and run.coarse_dt:
        return f"{engine_label(run)} around impacts, free flight RK4 at {run.coarse_dt:g} s"
    return engine_label(run)


def _axes(ax: Axes | None, size: tuple[float, float] = (10, 3.6)) -> Axes:
    """``ax``, or the axes of a new Figure of ``size`` inches."""
    return Figure(figsize=size, layout="constrained").subplots() if ax is None else ax


def bifurcation_diagram(result: SweepResult, *, ax: Axes | None = None) -> Figure:
    """A 1-D sweep's plotted coordinate at the section against omega, into ``ax`` (None: a new
    Figure): the stops on it dashed, failed points marked. Returns the Figure."""
    ax = _axes(ax)
    system = result.config.run.make_system()
    j, label = system.plotted, system.state_labels[system.plotted]
    ok = result.ok
    points = result.poincare[..., j]
    shown = ok[:, None] & np.isfinite(points)
    w = np.broadcast_to(result.omega[:, None], points.shape)
    ax.scatter(w[shown], points[shown], s=0.8, color=engine_color(result.config.run.engine), linewidths=0)
    for position in system.plotted_stops:
        ax.axhline(position, color="0.6", lw=0.6, ls="--")
    if (~ok).any():
        ax.plot(
            result.omega[~ok],
            np.full((~ok).sum(), np.nanmin(points)),
            "x",
            color="red",
            label=f"{(~ok).sum()} failed (not plotted)",
        )
    mark_step_dependent(ax, result, float(np.nanmax(points, initial=0.0)))
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("omega (rad/s)")
    ax.set_ylabel(f"{label} at the section (m)")
    return ax.figure


def mark_step_dependent(ax: Axes, result: SweepResult, y: float) -> None:
    """Mark at height y (m) the omegas of a 1-D sweep whose label changes at dt / 2
    (``vibro.sweeps.labels.step_dependent``), labelled for the legend."""
    from vibro.sweeps.labels import step_dependent

    changed = step_dependent(result)
    if changed.any():
        label = f"{changed.sum()} step-dependent (the label changes at dt/2)"
        ax.plot(result.omega[changed], np.full(changed.sum(), y), "v", color=STEP_COLOR, mec="k", label=label)


def lle_curve(result: SweepResult, *, ax: Axes | None = None) -> Figure:
    """A 1-D sweep's LLE (1/s) against omega, its chaos threshold shaded, into ``ax`` (None: a new
    Figure). Returns the Figure."""
    ax = _axes(ax)
    tol = lle_tolerance(result.config.run.make_system())  # the chaos threshold
    finite = result.ok & np.isfinite(result.lle)
    color = engine_color(result.config.run.engine)
    ax.plot(result.omega[finite], result.lle[finite], ".-", ms=3, lw=0.7, color=color)
    ax.axhline(0, color="k", lw=0.6)
    ax.axhspan(-tol, tol, color="0.85", label=f"|LLE| <= {tol:g} 1/s: the chaos threshold")
    ax.set_xlabel("omega (rad/s)")
    ax.set_ylabel("LLE (1/s)")
    ax.legend(loc="upper left", fontsize=8)
    return ax.figure


def section_plot(result: RunResult, *, ax: Axes | None = None) -> Figure:
    """A run's trajectory projected on the plotted coordinate's plane (q, q'), with its section
    points, into ``ax`` (None: a new Figure). Returns the Figure."""
    ax = _axes(ax, (6, 5))
    system = result.config.make_system()
    j = system.plotted
    labels = system.state_labels
    color = engine_color(result.config.engine)
    ax.plot(result.trajectory[:, j], result.trajectory[:, j + 1], lw=0.5, color=color, alpha=0.6)
    ax.plot(result.poincare[:, j], result.poincare[:, j + 1], "o", ms=4, color="k", label="section points")
    for position in system.plotted_stops:
        ax.axvline(position, color="0.6", lw=0.6, ls="--")
    ax.set_xlabel(f"{labels[j]} (m)")
    ax.set_ylabel(f"{labels[j + 1]} (m/s)")
    kind = f"period-{result.period}" if result.period else "no period found"
    ax.set_title(f"{engine_label(result.config)}, omega = {result.config.omega:g} rad/s: {kind}", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    return ax.figure
