"""Basin figures, matplotlib, PNG: a basin map coloured by attractor, and basin fractions
against omega as a stacked area. Attractors keep one colour across omega (their global id,
``vibro.attractors.basins.global_ids``); unsettled runs are grey, diverged runs black."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import ListedColormap, to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from vibro.attractors.basins import BasinResult, global_ids
from vibro.attractors.identify import UNSETTLED, Attractor
from vibro.engines.registry import ENGINE_KINDS
from vibro.systems.oscillator import component, component_unit

UNSETTLED_COLOR, DIVERGED_COLOR = "0.8", "black"


def attractor_color(i: int) -> tuple[float, float, float]:
    """The colour of the attractor of global id i."""
    return to_rgb(colormaps["tab10"](i % 10))


def describe(att: Attractor, fraction: float) -> str:
    """Legend text: type, fraction, LLE."""
    return f"{att.name}: {100 * fraction:.1f} % (LLE {att.lle:+.3f} 1/s)"


def run_title(result: BasinResult) -> str:
    """Engine, stepping, transient and periods of the runs."""
    run = result.config.sweep.run
    kind = ENGINE_KINDS[run.engine]
    stepping = (
        "exact"
        if kind.exact
        else f"dt {run.model.timestep:g} s" + (f", free flight {run.coarse_dt:g} s" if run.coarse_dt else "")
    )
    return f"{kind.title} ({stepping}); transient <= {run.transient:g} s, <= {run.periods} periods kept"


def basin_classes(result: BasinResult) -> tuple[np.ndarray, list[tuple[str, tuple[float, float, float]]]]:
    """Classes of a basin map: each run's class id (N,) and the classes' (legend text, RGB 0-1):
    0 diverged, 1 unsettled, then the attractors in order, coloured by global id."""
    found = result.identification(0)
    colors = [attractor_color(i) for i in global_ids(result, [found])[0]]
    classes = [
        (f"diverged: {100 * found.diverged:.1f} %", to_rgb(DIVERGED_COLOR)),
        (f"unsettled: {100 * found.unsettled:.1f} %", to_rgb(UNSETTLED_COLOR)),
    ]
    classes += [
        (describe(a, fr), c) for a, fr, c in zip(found.attractors, found.fractions, colors, strict=True)
    ]
    labels = found.labels
    ids = np.where(labels >= 0, labels + 2, np.where(labels == UNSETTLED, 1, 0))
    return ids, classes


def plot_basin_map(path: Path | str, result: BasinResult) -> None:
    """The basin map of a map-mode result: each grid point coloured by its run's attractor."""
    cfg = result.config
    (a, xs), (b, ys) = cfg.axes
    ids, classes = basin_classes(result)
    fig = Figure(figsize=(7.5, 6.2), layout="constrained")
    ax = fig.add_subplot()
    ax.pcolormesh(
        np.asarray(xs),
        np.asarray(ys),
        ids.reshape(len(ys), len(xs)),
        cmap=ListedColormap([c for _, c in classes]),
        vmin=-0.5,
        vmax=len(classes) - 0.5,
        shading="nearest",
        rasterized=True,
    )
    shown = set(ids.tolist())
    handles = [Patch(color=c, label=name) for j, (name, c) in enumerate(classes) if j in shown]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0, -0.1), ncols=2, fontsize=8, frameon=False)
    system = cfg.system
    labels = system.state_labels
    ia, ib = component(system, a), component(system, b)
    ax.set_xlabel(f"{labels[ia]}(0) ({component_unit(ia)})")
    ax.set_ylabel(f"{labels[ib]}(0) ({component_unit(ib)})")
    fixed = [
        f"{label}(0) = {v:g}"
        for i, (label, v) in enumerate(zip(labels, cfg.sweep.run.initial_state, strict=True))
        if i not in (ia, ib)
    ]
    ax.set_title(
        f"Basins at omega = {cfg.omega[0]:g} rad/s, {len(xs)} x {len(ys)} initial states "
        f"({', '.join(fixed)})\n{run_title(result)}",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)


def plot_fractions(path: Path | str, result: BasinResult) -> None:
    """Each attractor's basin fraction against omega, stacked, with the unsettled and diverged
    fractions on top."""
    cfg = result.config
    found = result.identifications()
    ids = global_ids(result, found)
    n_ids = 1 + max((int(i.max()) for i in ids if i.size), default=-1)
    frac = np.zeros((n_ids, len(cfg.omega)))
    names: dict[int, set[str]] = {}
    for w, (f, ids_w) in enumerate(zip(found, ids, strict=True)):
        for att, i, fr in zip(f.attractors, ids_w, f.fractions, strict=True):
            frac[i, w] += fr
            names.setdefault(int(i), set()).add(att.name)
    rest = np.array([[f.unsettled for f in found], [f.diverged for f in found]])
    fig = Figure(figsize=(8, 4.8), layout="constrained")
    ax = fig.add_subplot()
    colors = [attractor_color(i) for i in range(n_ids)] + [UNSETTLED_COLOR, DIVERGED_COLOR]
    labels = [f"#{i} {'/'.join(sorted(names[i]))}" for i in range(n_ids)] + ["unsettled", "diverged"]
    ax.stackplot(cfg.omega, np.vstack([frac, rest]), colors=colors, labels=labels, step=None)
    ax.set_xlim(cfg.omega[0], cfg.omega[-1])
    ax.set_ylim(0, 1)
    ax.set_xlabel("omega (rad/s)")
    ax.set_ylabel("basin fraction")
    system = cfg.system
    box = ", ".join(
        f"{system.state_labels[component(system, n)]}(0) in [{lo:g}, {hi:g}]" for n, lo, hi in cfg.box
    )
    ax.set_title(
        f"Basin fractions of {cfg.samples} initial states ({box}; seed {cfg.seed})\n{run_title(result)}",
        fontsize=9,
    )
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1), fontsize=8, frameon=False)
    fig.savefig(path, dpi=110)
