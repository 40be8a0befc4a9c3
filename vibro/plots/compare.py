"""Figures of the contact-vs-penalty study (``vibro.studies.contact``, ``scripts/contact_vs_penalty.py``).

Units on every axis: m, m/s, N, s, rad/s, 1/s.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from vibro.dynamics.simulate import RunResult  # noqa: E402
from vibro.studies.contact import REFERENCE, Impacts, stop_impacts  # noqa: E402
from vibro.sweeps.classify import category, classify  # noqa: E402
from vibro.sweeps.result import SweepResult  # noqa: E402

WINDOW = 0.03  # s of force history drawn after each variant's first kept impact begins


def plot_runs(runs: Mapping[str, RunResult], path: Path | str) -> None:
    """One omega: the attractors (plotted coordinate and its rate) with section points, and the
    first kept impact's force on the first stop.

    runs: variant name -> run; the REFERENCE variant is drawn black and heavy.
    """
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8))
    first = next(iter(runs.values()))
    omega, system = first.config.omega, first.config.make_system()
    j, label = system.plotted, system.state_labels[system.plotted]
    for name, run in runs.items():
        if run.failed:
            continue
        style = dict(lw=1.6, color="black", zorder=5) if name == REFERENCE else dict(lw=0.8)
        (line,) = ax.plot(
            run.trajectory[:, j] * 1e3, run.trajectory[:, j + 1], label=name, alpha=0.8, **style
        )
        ax.plot(run.poincare[:, j] * 1e3, run.poincare[:, j + 1], "o", ms=4, color=line.get_color())
        hits: Impacts = stop_impacts(system, run.t, run.trajectory, run.force)
        if len(hits):
            keep = (run.t >= hits.t_in[0] - 0.002) & (run.t <= hits.t_in[0] + WINDOW)
            bx.plot(
                1e3 * (run.t[keep] - hits.t_in[0]),
                run.force[keep] / 1e3,
                **{**style, "color": line.get_color()},
            )
    for position in system.plotted_stops:
        ax.axvline(position * 1e3, color="grey", ls=":", lw=1)
    title = f"attractor and section, omega = {omega:g} rad/s"
    ax.set(xlabel=f"{label} (mm)", ylabel=f"{label}' (m/s)", title=title)
    bx.set(
        xlabel="time since contact begins (ms)",
        ylabel="obstacle force (kN)",
        title="first kept impact",
        xlim=(-2, 1e3 * WINDOW),
    )
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_single_impacts(shots: Mapping[str, tuple], path: Path | str, *, speed: float, B: float) -> None:
    """The single-impact experiment: penetration and force against time since contact, per variant.

    shots: name -> (Impacts, t (S,), state (S, 4), force (S,)) from ``vibro.studies.contact.single_impact``.
    """
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.5))
    for name, (hit, t, state, force) in shots.items():
        start = hit.t_in[0] if len(hit) else 0.0
        style = dict(lw=2.2, color="black", ls="--", zorder=5) if name == REFERENCE else dict(lw=1)
        ax.plot(1e3 * (t - start), 1e3 * (state[:, 2] - B), label=name, **style)
        bx.plot(1e3 * (t - start), force / 1e3, label=name, **style)
    ax.axhline(0, color="grey", lw=0.8)
    ax.set(xlabel="time since contact begins (ms)", ylabel="x2 - B (mm)", xlim=(-5, 100), ylim=(-3, 8))
    ax.set_title(f"m2 alone hits the wall at {speed:g} m/s")
    bx.set(xlabel="time since contact begins (ms)", ylabel="obstacle force (kN)", xlim=(-1, 40))
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_convergence(curves: Mapping[str, Mapping[str, dict]], path: Path | str) -> None:
    """Section-map error against dt, log-log, one panel per omega.

    curves: omega label -> integrator label -> {"dt": [...], "error": [...], "order": p}.
    """
    fig, axes = plt.subplots(1, len(curves), figsize=(6 * len(curves), 4.6), squeeze=False)
    for ax, (title, by_integrator) in zip(axes[0], curves.items(), strict=True):
        for label, c in by_integrator.items():
            dt, err = np.asarray(c["dt"]), np.asarray(c["error"], dtype=float)
            ax.loglog(dt, err, "o-", label=f"{label} (order {c['order']:.2f})")
        # guides through the largest-dt error of the first and the last curve
        first, last = (next(iter(by_integrator.values())), list(by_integrator.values())[-1])
        dt_max = max(first["dt"])
        ref = np.array([min(first["dt"]), dt_max])
        ax.loglog(ref, max(first["error"]) * ref / dt_max, "k:", lw=0.8, label="slope 1")
        ax.loglog(ref, max(last["error"]) * (ref / dt_max) ** 2, "k--", lw=0.8, label="slope 2")
        ax.set(xlabel="dt (s)", ylabel="|P_mujoco(p) - P(p)|, one period (m, m/s)", title=title)
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_lle_dt(curves: Mapping[str, dict], path: Path | str) -> None:
    """LLE against dt (Euler, contact) per omega, with the reference's LLE as a line.

    curves: omega label -> {"dt": [...], "lle": [...], "reference": value}.
    """
    fig, ax = plt.subplots(figsize=(7, 4.6))
    for label, c in curves.items():
        (line,) = ax.semilogx(c["dt"], c["lle"], "o-", label=label)
        ax.axhline(c["reference"], color=line.get_color(), ls=":", lw=1)
    ax.axhline(0, color="grey", lw=0.8)
    ax.set(xlabel="dt (s)", ylabel="LLE (1/s)", title="LLE against dt (Euler, contact); dotted: reference")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sweeps(sweeps: Mapping[str, SweepResult], path: Path | str) -> None:
    """Bifurcation diagrams (x2 at the section against omega) and LLE, one row per sweep."""
    n = len(sweeps)
    fig, axes = plt.subplots(n, 2, figsize=(13, 2.3 * n), sharex=True, squeeze=False)
    colors = {"periodic": "tab:blue", "chaotic": "tab:red", "quasi-periodic": "tab:orange", "failed": "k"}
    for (ax, bx), (name, sw) in zip(axes, sweeps.items(), strict=True):
        cats = category(classify(sw))
        for cat, color in colors.items():
            sel = np.flatnonzero(cats == cat)
            if sel.size == 0:
                continue
            w = np.repeat(sw.omega[sel], sw.poincare.shape[1])
            x2 = sw.poincare[sel, :, 2].reshape(-1)
            ax.plot(w, 1e3 * x2, ".", ms=1.2, color=color)
            bx.plot(sw.omega[sel], sw.lle[sel], ".", ms=3, color=color, label=cat)
        ax.set_ylabel("x2 (mm)")
        ax.set_title(name, fontsize=9, loc="left")
        bx.axhline(0, color="grey", lw=0.8)
        bx.set_ylabel("LLE (1/s)")
        top = np.nanmax(sw.lle) if np.isfinite(sw.lle).any() else 1.0
        bx.set_ylim(-1.0, max(1.0, 1.1 * top))
        bx.legend(fontsize=6, loc="lower right", ncol=4)
    axes[-1, 0].set_xlabel("omega (rad/s)")
    axes[-1, 1].set_xlabel("omega (rad/s)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def comparison_files(omegas, system: str) -> list[str]:
    """The files ``write_comparison`` writes for runs at ``omegas`` (rad/s) of ``system``."""
    from vibro.studies import contact as compare

    files = ["compare.csv", *(f"compare_omega{omega:g}.png" for omega in omegas)]
    if system == compare.SYSTEM:  # the single-impact experiment is the seed oscillator's (m2 on its wall)
        files += ["single_impact.csv", "single_impact.png"]
    return files


def write_comparison(rows, runs, out: Path, chosen, params) -> list[Path]:
    """``vibro compare --out-dir``'s files into out (``comparison_files``): compare.csv, a figure per
    omega of runs (omega -> variant -> RunResult), and the single-impact experiment of the chosen
    variants (CSV and figure); returns their paths."""
    from vibro.studies import contact as compare

    out.mkdir(exist_ok=True)
    system = next(iter(next(iter(runs.values())).values())).config.system
    files = [out / name for name in comparison_files(runs, system)]
    compare.write_csv(rows, files[0])
    for path, by_name in zip(files[1 : 1 + len(runs)], runs.values(), strict=True):
        plot_runs(by_name, path)
    if system != compare.SYSTEM:
        return files
    shots = {REFERENCE: compare.single_impact(compare.variants()[REFERENCE], params=params)}
    shots.update({name: compare.single_impact(v, params=params) for name, v in chosen.items()})
    compare.write_single_impacts(shots, files[-2])
    plot_single_impacts(shots, files[-1], speed=1.0, B=params["B"])
    return files
