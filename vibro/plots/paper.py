"""The paper's figures 2-7 for the vibro-impact oscillator (matplotlib, PNG).

Fig. 2: x2 at the section against omega; Fig. 3: LLE against omega; Figs. 4-7:
attractor projections on (x2, x2') with their Poincaré sections. Every figure
names the engine, the obstacle, dt and the number of points it shows.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from vibro.plots.results import bifurcation_diagram, engine_color, lle_curve, mark_step_dependent, sweep_label
from vibro.sweeps.labels import chaos_threshold
from vibro.sweeps.result import SweepResult

# the seed's attractor figures: figure number -> frequencies, rad/s
ATTRACTOR_FIGURES = {4: (1.3,), 5: (3.64,), 6: (2.4, 3.14, 3.32), 7: (4.64, 5.36, 6.0)}


def plot_bifurcation(path: Path, results: list[SweepResult]) -> Path:
    """Fig. 2: the plotted coordinate (x2) at the section against omega, one panel per engine; failed
    points marked, the stops on that coordinate dashed."""
    fig = Figure(figsize=(10, 3.4 * len(results)), layout="constrained")
    axes = fig.subplots(len(results), 1, sharex=True, squeeze=False)[:, 0]
    for ax, result in zip(axes, results, strict=True):
        ok = result.ok
        w = np.repeat(result.omega[:, None], result.poincare.shape[1], axis=1)
        system = result.config.run.make_system()
        x2 = result.poincare[..., system.plotted]
        shown = ok[:, None] & np.isfinite(x2)
        color = engine_color(result.config.run.engine)
        ax.plot(w[shown], x2[shown], ",", color=color, alpha=0.9)
        ax.scatter(w[shown], x2[shown], s=0.6, color=color, linewidths=0)
        failed = ~ok
        if failed.any():
            ax.plot(
                result.omega[failed],
                np.full(failed.sum(), np.nanmin(x2)),
                "x",
                color="red",
                label=f"{failed.sum()} diverged (not plotted)",
            )
        mark_step_dependent(ax, result, float(np.nanmax(x2, initial=0.0)))
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
        for position in system.plotted_stops:
            ax.axhline(position, color="0.6", lw=0.6, ls="--")
        ax.set_ylabel(f"{system.state_labels[system.plotted]} at section (m)")
        ax.set_title(
            f"{sweep_label(result)}\n{len(result.omega)} omegas, "
            f"{int(shown.sum())} points (up to {result.poincare.shape[1]} per omega; "
            "periodic orbits stop early)",
            fontsize=9,
        )
    axes[-1].set_xlabel("omega (rad/s)")
    fig.suptitle("Bifurcation diagram (Fig. 2), section at the excitation maximum, dashed: the stop")
    fig.savefig(path, dpi=150)
    return path


def plot_sweep(path: Path, result: SweepResult) -> Path:
    """A 1-D sweep of any system to a PNG: (a) ``bifurcation_diagram``; (b) ``lle_curve``, if the
    LLE was computed."""
    rows = 2 if np.isfinite(result.lle).any() else 1
    fig = Figure(figsize=(10, 3.3 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    bifurcation_diagram(result, ax=axes[0])
    axes[0].set_ylabel(f"(a) {axes[0].get_ylabel()}")
    if rows == 2:
        lle_curve(result, ax=axes[1])
        axes[1].set_ylabel("(b) LLE (1/s)")
        axes[0].set_xlabel("")
    title = result.config.run.make_system().description.title
    fig.suptitle(f"{title}: {sweep_label(result)}", fontsize=10)
    fig.savefig(path, dpi=150)
    return path


def plot_lle(path: Path, results: list[SweepResult]) -> Path:
    """Fig. 3: LLE against omega, engines overlaid."""
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax = fig.subplots()
    for result in results:
        ok = result.ok & np.isfinite(result.lle)
        ax.plot(
            result.omega[ok],
            result.lle[ok],
            ".-",
            ms=3,
            lw=0.7,
            color=engine_color(result.config.run.engine),
            label=f"{sweep_label(result)} ({ok.sum()} points)",
        )
    ax.axhline(0, color="k", lw=0.6)
    tol = chaos_threshold(results[0])
    ax.axhspan(-tol, tol, color="0.85", label=f"|LLE| <= {tol:g} 1/s (spread)")
    ax.set_xlabel("omega (rad/s)")
    ax.set_ylabel("largest Lyapunov exponent (1/s)")
    ax.legend(fontsize=8, loc="upper left")
    fig.suptitle("Fig. 3: largest Lyapunov exponent against omega")
    fig.savefig(path, dpi=150)
    return path


@dataclass(frozen=True)
class AttractorPanel:
    """One engine at one omega: a dense stretch of trajectory and many section points.

    trajectory: (S, 4) states; section: (P, 4) section points; lle in 1/s.
    """

    engine: str
    label: str
    omega: float
    trajectory: np.ndarray
    section: np.ndarray
    lle: float
    periods: int


def plot_attractors(path: Path, number: int, panels: list[AttractorPanel]) -> Path:
    """Figs. 4-7: per omega a row; per engine (a) the attractor on (x2, x2'), (b) its section."""
    omegas = sorted({p.omega for p in panels})
    engines = list(dict.fromkeys(p.engine for p in panels))
    fig = Figure(figsize=(4.2 * 2 * len(engines), 3.4 * len(omegas)), layout="constrained")
    axes = fig.subplots(len(omegas), 2 * len(engines), squeeze=False)
    for row, omega in enumerate(omegas):
        for col, engine in enumerate(engines):
            panel = next(p for p in panels if p.omega == omega and p.engine == engine)
            color = engine_color(engine)
            ax_a, ax_b = axes[row, 2 * col], axes[row, 2 * col + 1]
            traj = panel.trajectory
            ax_a.plot(traj[:, 2], traj[:, 3], lw=0.4, color=color)
            ax_a.set_title(f"(a) {panel.label}\nomega = {omega:g}: {panel.periods} periods", fontsize=8)
            sec = panel.section[np.isfinite(panel.section[:, 2])]
            ax_b.plot(sec[:, 2], sec[:, 3], ".", ms=2.5, color=color)
            ax_b.set_title(f"(b) Poincaré section: {len(sec)} points", fontsize=8)
            for ax in (ax_a, ax_b):
                ax.set_xlabel("x2 (m)")
                ax.set_ylabel("x2' (m/s)")
                ax.text(
                    0.03,
                    0.95,
                    f"LLE = {panel.lle:+.3f} 1/s",
                    transform=ax.transAxes,
                    va="top",
                    fontsize=8,
                    bbox=dict(fc="white", ec="0.7", alpha=0.8),
                )
    fig.suptitle(f"Fig. {number}: attractor projections and Poincaré sections")
    fig.savefig(path, dpi=130)
    return path
