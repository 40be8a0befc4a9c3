"""Branches of periodic orbits (``vibro.orbits.continuation``) over the bifurcation diagram, and the
leading Floquet multiplier along them (matplotlib, PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from vibro.orbits.continuation.problem import Continuation
from vibro.plots.results import sweep_label
from vibro.sweeps.result import SweepResult

# bifurcation kind -> (marker, colour)
MARKERS = {
    "fold": ("s", "tab:purple"),
    "branch-point": ("X", "tab:brown"),
    "period-doubling": ("o", "tab:red"),
    "neimark-sacker": ("D", "tab:green"),
    "grazing": ("v", "black"),
}
PERIOD_COLORS = {1: "tab:blue", 2: "tab:orange", 4: "tab:cyan", 8: "tab:pink"}


def _runs(stable: np.ndarray) -> list[slice]:
    """Slices of consecutive points of equal stability, each overlapping the next by one point."""
    cuts = np.flatnonzero(np.diff(stable.astype(int))) + 1
    edges = [0, *cuts, len(stable)]
    return [slice(max(a - 1, 0), b) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def _draw(ax, values, y, stable, color, label) -> None:
    for run in _runs(stable):
        style = "-" if stable[run][-1] else "--"
        ax.plot(values[run], y[run], style, color=color, lw=1.1, label=label)
        label = None


def _legend_markers(ax, result: Continuation) -> None:
    kinds = {b.kind for _, b in result.bifurcations}
    for kind in MARKERS:
        if kind in kinds:
            marker, color = MARKERS[kind]
            count = sum(b.kind == kind for _, b in result.bifurcations)
            ax.plot([], [], marker, color=color, mfc="none", ls="", label=f"{kind} ({count})")


def plot_branches(path: Path, result: Continuation, *, sweep: SweepResult | None = None) -> Path:
    """The plotted coordinate at the section against the parameter: the sweep's points in grey,
    each branch's k points (stable solid, unstable dashed, colour by period) and its bifurcation
    points by kind."""
    fig = Figure(figsize=(11, 5.2), layout="constrained")
    ax = fig.subplots()
    if sweep is not None:
        section = sweep.poincare[..., result.plotted]
        w = np.repeat(sweep.omega[:, None], section.shape[1], axis=1)
        shown = sweep.ok[:, None] & np.isfinite(section)
        label = f"sweep: {sweep_label(sweep)}"
        ax.scatter(w[shown], section[shown], s=0.8, color="0.65", linewidths=0, label=label)
        for position in sweep.config.run.make_system().plotted_stops:
            ax.axhline(position, color="0.6", lw=0.6, ls=":")
    seen = set()
    for branch in result.branches:
        color = PERIOD_COLORS.get(branch.period, "tab:olive")
        for j in range(branch.period):
            label = None if branch.period in seen else f"period-{branch.period} orbits"
            seen.add(branch.period)
            _draw(ax, branch.values, branch.points[:, j, result.plotted], branch.stable, color, label)
    for _, b in result.bifurcations:
        marker, color = MARKERS[b.kind]
        ax.plot(b.value, b.state[result.plotted], marker, color=color, mfc="none", ms=7, mew=1.3)
    _legend_markers(ax, result)
    ax.plot([], [], "k--", lw=1.1, label="unstable (dashed)")
    ax.set_xlabel(f"{result.param} (rad/s)" if result.param == "omega" else result.param)
    ax.set_ylabel(f"{result.labels[result.plotted]} at the section (m)")
    ax.legend(loc="lower left", fontsize=8, ncols=2)
    ax.set_title(
        f"Periodic orbits by shooting and pseudo-arclength continuation: {len(result.branches)} branches, "
        f"{len(result.bifurcations)} bifurcation points (stable solid, unstable dashed)",
        fontsize=10,
    )
    fig.savefig(path, dpi=130)
    return path


def plot_multipliers(path: Path, result: Continuation) -> Path:
    """|mu| of the leading Floquet multiplier against the parameter, per branch (log scale)."""
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax = fig.subplots()
    seen = set()
    for branch in result.branches:
        color = PERIOD_COLORS.get(branch.period, "tab:olive")
        label = None if branch.period in seen else f"period-{branch.period}"
        seen.add(branch.period)
        _draw(ax, branch.values, np.abs(branch.multipliers[:, 0]), branch.stable, color, label)
    for _, b in result.bifurcations:
        marker, color = MARKERS[b.kind]
        ax.plot(b.value, abs(b.multipliers[0]), marker, color=color, mfc="none", ms=7, mew=1.3)
    _legend_markers(ax, result)
    ax.axhline(1.0, color="0.3", lw=0.7)
    ax.set_yscale("log")
    ax.set_xlabel(f"{result.param} (rad/s)" if result.param == "omega" else result.param)
    ax.set_ylabel("|mu_1|, leading Floquet multiplier")
    ax.legend(loc="upper left", fontsize=8, ncols=3)
    ax.set_title("Leading Floquet multiplier along the branches (stable: |mu| < 1, solid; unstable dashed)")
    fig.savefig(path, dpi=130)
    return path
