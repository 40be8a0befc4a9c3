"""The up and down hysteresis sweeps on one bifurcation diagram, multistable windows shaded."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from vibro.plots.results import sweep_label
from vibro.sweeps.hysteresis import multistable_windows
from vibro.sweeps.result import SweepResult

COLORS = {"up": "tab:blue", "down": "tab:orange"}


def plot_hysteresis(path: Path, up: SweepResult, down: SweepResult) -> Path:
    """x2 at the section against omega (rad/s) for both sweeps; where they end on different
    attractors (``multistable_windows``) the band is shaded. Failed points are left out."""
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax = fig.subplots()
    step = float(np.median(np.diff(np.sort(up.omega)))) if len(up.omega) > 1 else 0.01
    found = multistable_windows(up, down)
    for i, (start, stop, _) in enumerate(found):
        ax.axvspan(
            start - step / 2, stop + step / 2, color="0.85", label="multistable" if i == 0 else None, lw=0
        )
    system = up.config.run.make_system()
    j = system.plotted
    for name, result, marker in (("up", up, "o"), ("down", down, "x")):
        shown = result.ok[:, None] & np.isfinite(result.poincare[..., j])
        w = np.broadcast_to(result.omega[:, None], shown.shape)
        ax.scatter(
            w[shown],
            result.poincare[..., j][shown],
            s=2 if marker == "o" else 4,
            marker=marker,
            color=COLORS[name],
            linewidths=0.4,
            label=f"{name} sweep",
            alpha=0.8,
        )
    for position in system.plotted_stops:
        ax.axhline(position, color="0.6", lw=0.6, ls="--")
    ax.set_xlabel("omega (rad/s)")
    ax.set_ylabel(f"{system.state_labels[j]} at section (m)")
    ax.legend(loc="upper left", fontsize=8, markerscale=3)
    windows = ", ".join(f"{a:g}-{b:g}" if a != b else f"{a:g}" for a, b, _ in found) or "none"
    ax.set_title(
        f"Hysteresis: each omega starts from the previous one's final state; dashed: the stop\n"
        f"{sweep_label(up)}; multistable at omega = {windows}",
        fontsize=9,
    )
    fig.savefig(path, dpi=150)
    return path
