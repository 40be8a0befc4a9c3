"""Two-parameter maps of a 2-D sweep (omega x one parameter), matplotlib, PNG.

Panel (a): the LLE (1/s) as a diverging colour map centred at 0, NaN (failed or not computed)
grey. Panel (b): the label of ``vibro.sweeps.classify.classify`` as categories (period 1, 2, ..., the
higher periods grouped when there are many; periodic-slow, quasi-periodic, chaotic, step-dependent,
aperiodic, diverged / failed, not computed), with the uncertain points (``vibro.sweeps.classify.uncertain``)
hatched. Each grid cell is one point, drawn between the midpoints to its neighbours.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.collections import PatchCollection
from matplotlib.colors import BoundaryNorm, ListedColormap, TwoSlopeNorm, to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle
from matplotlib.ticker import MaxNLocator

from vibro.errors import VibroError
from vibro.plots.results import STEP_COLOR, sweep_label
from vibro.sweeps.classify import UNCERTAIN_RULE, classify, uncertain
from vibro.sweeps.labels import chaos_threshold
from vibro.sweeps.result import SweepResult

# period 1, 2, 3, ... in order of the periods found; the last colour is "period >= k" when more occur
PERIOD_COLORS = ("tab:blue", "tab:green", "tab:purple", "tab:cyan", "tab:olive", "tab:pink", "tab:brown")
# the other labels, in legend order: label (or status "pending") -> (legend name, colour)
OTHER_CLASSES = {
    "periodic-slow": ("periodic-slow", "#b5cfe8"),
    "quasi-periodic": ("quasi-periodic", "tab:orange"),
    "chaotic": ("chaotic", "tab:red"),
    "step-dependent": ("step-dependent (label changes at dt/2)", STEP_COLOR),
    "aperiodic": ("aperiodic (no LLE)", "0.8"),
    "failed": ("diverged / failed", "black"),
    "not computed": ("not computed", "white"),
}
LLE_CMAP = "RdBu_r"
NAN_COLOR = "0.6"  # LLE NaN: failed or not computed
HATCH = "////"


@dataclass(frozen=True)
class MapGrid:
    """A 2-D sweep as a map, G = (m, n): m values of ``param`` by n omegas, both increasing.

    omega: (n,) rad/s; values: (m,) in ``unit``; lle: G, 1/s (NaN: failed or not computed);
    period: G, the detected period (0: none); index: G, the category of each point in
    ``names`` / ``colors`` (RGB, 0-1); uncertain: G bool (``vibro.sweeps.classify.uncertain``).
    title: the engine, obstacle, dt, transient and periods; lyapunov: whether the LLE was computed.
    unit: the parameter's; lle_tol: the system's chaos threshold, 1/s.
    categories: a categorical axis's names (``SweepConfig.categories``), values their indices.
    """

    param: str
    unit: str
    lle_tol: float
    omega: np.ndarray
    values: np.ndarray
    lle: np.ndarray
    period: np.ndarray
    index: np.ndarray
    uncertain: np.ndarray
    names: tuple[str, ...]
    colors: tuple[tuple[float, float, float], ...]
    title: str
    lyapunov: bool
    categories: tuple[str, ...] = ()

    @property
    def param_title(self) -> str:
        """The parameter axis title, e.g. 'B (m)'."""
        return f"{self.param} ({self.unit})" if self.unit else self.param

    @property
    def counts(self) -> np.ndarray:
        """(len(names),) points per category."""
        return np.bincount(self.index.ravel(), minlength=len(self.names))

    def lle_norm(self) -> TwoSlopeNorm:
        """Diverging norm centred at 0 over the finite LLEs (at least +-2 lle_tol)."""
        finite = self.lle[np.isfinite(self.lle)]
        tol = self.lle_tol
        low = min(float(finite.min()), -2 * tol) if finite.size else -2 * tol
        high = max(float(finite.max()), 2 * tol) if finite.size else 2 * tol
        return TwoSlopeNorm(vcenter=0.0, vmin=low, vmax=high)

    def lle_rgb(self) -> np.ndarray:
        """G + (3,) colours (0-1) of panel (a): the LLE colour map, NaN grey."""
        cmap = colormaps[LLE_CMAP].with_extremes(bad=NAN_COLOR)
        return cmap(self.lle_norm()(np.ma.masked_invalid(self.lle)))[..., :3]


def require_2d(result: SweepResult, name: str = "the sweep") -> None:
    """Raise a one-line VibroError if ``result`` (called ``name``) is a 1-D sweep."""
    if result.config.param is None:
        raise VibroError(f"map: {name} is a 1-D sweep; run vibro sweep with --param NAME=START:STOP:STEP")


def map_grid(result: SweepResult) -> MapGrid:
    """The map of a 2-D sweep: its arrays sorted by omega and parameter value, categorised."""
    require_2d(result)
    rows, cols = np.argsort(result.values, kind="stable"), np.argsort(result.omega, kind="stable")
    grid = np.ix_(rows, cols)
    keys = np.where(result.status == "pending", "not computed", classify(result))[grid]
    index, names, colors = _categories(keys)
    cfg = result.config
    run = cfg.run
    defaults = run.description.parameters.to_dict()
    changed = [
        f"{k} = {v:g} {run.description.unit(k)}".rstrip()
        for k, v in run.params.to_dict().items()
        if k != cfg.param and v != defaults[k]
    ]
    notes = ["periodic runs stop early"] if cfg.early_stop else []
    if cfg.early_stop and cfg.lyapunov and cfg.extend > 1:  # the extension of ``vibro.sweeps.run``
        notes.append(f"undecided ones go on to {cfg.extend * run.periods} periods")
    if cfg.confirm:
        notes.append(f"uncertain points re-run at dt/2: {int(result.confirmed.sum())}")
    title = (
        f"{run.system}: LLE and label over omega x {cfg.param}, {result.values.size} x "
        f"{result.omega.size} points; "
        + (", ".join(changed) if changed else "the other parameters at their defaults")
        + f"\n{sweep_label(result)}; transient <= {run.transient:g} s, {run.periods} section points kept"
        + (f" ({', '.join(notes)})" if notes else "")
    )
    return MapGrid(
        param=cfg.param,
        unit=cfg.param_unit,
        lle_tol=chaos_threshold(result),
        omega=result.omega[cols],
        values=result.values[rows],
        lle=result.lle[grid],
        period=result.period[grid],
        index=index,
        uncertain=uncertain(result)[grid],
        names=names,
        colors=tuple(to_rgb(c) for c in colors),
        title=title,
        lyapunov=cfg.lyapunov,
        categories=cfg.categories,
    )


def _categories(keys: np.ndarray) -> tuple[np.ndarray, tuple[str, ...], list[str]]:
    """(index G, names, colours) of the labels ``keys`` G, only the categories that occur."""
    present = set(np.unique(keys))
    periods = sorted(int(k.removeprefix("period-")) for k in present if k.startswith("period-"))
    own = periods if len(periods) <= len(PERIOD_COLORS) else periods[: len(PERIOD_COLORS) - 1]
    names = [f"period {k}" for k in own]
    colors = list(PERIOD_COLORS[: len(own)])
    lookup = {f"period-{k}": i for i, k in enumerate(own)}
    if len(own) < len(periods):
        lookup.update({f"period-{k}": len(names) for k in periods[len(own) :]})
        names.append(f"period >= {periods[len(own)]}")
        colors.append(PERIOD_COLORS[-1])
    for key, (name, color) in OTHER_CLASSES.items():
        if key in present:
            lookup[key] = len(names)
            names.append(name)
            colors.append(color)
    index = np.array([lookup[k] for k in keys.flat], dtype=np.int64).reshape(keys.shape)
    return index, tuple(names), colors


def cell_edges(centres: np.ndarray) -> np.ndarray:
    """(n + 1,) edges of the cells around increasing centres (n,): midpoints, the ends mirrored."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        half = 0.05 * abs(c[0]) or 0.5
        return np.array([c[0] - half, c[0] + half])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def plot_map(path: Path, result: SweepResult) -> Path:
    """The map of a 2-D sweep: (a) LLE, (b) label with the uncertain points hatched; written to
    ``path`` (PNG, or the format of its suffix)."""
    grid = map_grid(result)
    x, y = cell_edges(grid.omega), cell_edges(grid.values)
    fig = Figure(figsize=(14, 5.4), layout="constrained")
    ax_lle, ax_label = fig.subplots(1, 2, sharey=True)

    norm = grid.lle_norm()
    mesh = ax_lle.pcolormesh(x, y, np.ma.masked_invalid(grid.lle), cmap=LLE_CMAP, norm=norm)
    ax_lle.set_facecolor(NAN_COLOR)
    missing = int((~np.isfinite(grid.lle)).sum())
    if missing < grid.lle.size:
        bar = fig.colorbar(mesh, ax=ax_lle, label="LLE (1/s); > 0: chaos", pad=0.02)
        bar.set_ticks(_ticks(norm))
        for level in (-grid.lle_tol, grid.lle_tol):
            bar.ax.axhline(level, color="k", lw=0.6, ls="--")
    ax_lle.set_title(
        f"(a) largest Lyapunov exponent; dashed on the bar: +-{grid.lle_tol:g} 1/s\n"
        + (f"grey: failed or not computed ({missing} points)" if grid.lyapunov else "not computed"),
        fontsize=9,
    )

    k = len(grid.names)
    cmap = ListedColormap(grid.colors)
    ax_label.pcolormesh(x, y, grid.index, cmap=cmap, norm=BoundaryNorm(np.arange(k + 1) - 0.5, k))
    cells = [
        Rectangle((x[j], y[i]), x[j + 1] - x[j], y[i + 1] - y[i]) for i, j in np.argwhere(grid.uncertain)
    ]
    hatch = dict(hatch=HATCH, facecolor="none", hatchcolor="k", linewidth=0)
    ax_label.add_collection(PatchCollection(cells, **hatch))
    handles = [
        Patch(facecolor=color, edgecolor="0.5", label=f"{name} ({count})")
        for name, color, count in zip(grid.names, grid.colors, grid.counts, strict=True)
    ]
    rule = f"uncertain ({int(grid.uncertain.sum())}): {UNCERTAIN_RULE}"
    handles.append(Patch(**hatch, edgecolor="0.5", label=textwrap.fill(rule, 42, break_on_hyphens=False)))
    ax_label.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    ax_label.set_title("(b) period / chaos label (vibro.sweeps.classify), uncertain hatched", fontsize=9)

    for ax in (ax_lle, ax_label):
        ax.set_xlabel("omega (rad/s)")
    ax_lle.set_ylabel(grid.param_title)
    if grid.categories:  # a categorical axis: one row per name
        ax_lle.set_yticks(grid.values, labels=[grid.categories[int(v)] for v in grid.values])
    ax_label.tick_params(labelleft=True)
    fig.suptitle(grid.title, fontsize=10)
    fig.savefig(path, dpi=150)
    return path


def _ticks(norm: TwoSlopeNorm) -> np.ndarray:
    """Round colour-bar ticks on both sides of 0 (each side is half the bar, however short)."""
    locator = MaxNLocator(4)
    ticks = np.union1d(locator.tick_values(norm.vmin, 0.0), locator.tick_values(0.0, norm.vmax))
    return ticks[(ticks >= norm.vmin) & (ticks <= norm.vmax)]
