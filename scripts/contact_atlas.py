"""The contact atlas: which MuJoCo contact settings give the exact impact dynamics, and at what cost.

For the paper's oscillator and docs/systems/absorber.toml, every cell of the atlas is one MuJoCo
sweep (``vibro.sweep``, LLE on, the CLI's defaults otherwise) over a fixed omega grid, with the stops
as MuJoCo's own contact (obstacle "mujoco-default": what a user writes) at one standard-format
solref (timeconst, dampratio), MuJoCo's default solimp, one timestep and one integrator. Each is
measured against the exact engine's sweep of the same grid:

- label agreement: the share of omegas whose label (``vibro.sweeps.classify``) is the exact one's;
- the RMS section error on the points periodic in both with the same period, in state scales;
- the cost: CPU seconds of the cell's sweep on one core, and the simulated time;
- the contact itself: restitution and contact time of one impact at 1 m/s (``single_impact``).

Writes docs/figures/contact-atlas/*.png, docs/figures/contact_atlas.json and the generated
section of docs/contact-atlas.md. Stages, each cached in --cache (default runs/contact-atlas/,
git-ignored; an interrupted stage resumes where it stopped):

  reference  the exact sweeps of the grids
  cells      the MuJoCo sweeps, most telling cells first (--workers processes, one core each)
  impacts    one impact per (timeconst, dampratio) on the oscillator
  locate     the exact period doublings located on the best cells' maps (``vibro.orbits.locate``)
  report     the JSON, the figures and the section, from whatever the cache holds

    .venv/bin/python scripts/contact_atlas.py [--stage NAME ...] [--cache DIR] [--workers N]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from doc_sections import markers, write_section  # noqa: E402

import vibro  # noqa: E402
from vibro.engines.mujoco.engine import MujocoEngine  # noqa: E402
from vibro.engines.mujoco.options import DEFAULT_SOLREF, ModelOptions  # noqa: E402
from vibro.engines.reference import ReferenceEngine  # noqa: E402
from vibro.orbits.locate import locate  # noqa: E402
from vibro.orbits.shooting import shoot  # noqa: E402
from vibro.studies import contact as cv  # noqa: E402
from vibro.sweeps.classify import category, classify  # noqa: E402
from vibro.systems.oscillator import ImpactOscillator  # noqa: E402
from vibro.systems.registry import load_system  # noqa: E402
from vibro.systems.scales import state_scale  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
FIGURES = DOCS / "figures" / "contact-atlas"
SECTION = "contact-atlas"
BEGIN, END = markers(SECTION)
IMPACT_DT = 2.5e-5  # s, the oscillator's fine step
AGREEING = 0.99  # the share of the grid a setting must label as the exact engine does
LOCATED = 3  # cells whose period doublings are located
LOCATE_APART = 0.5  # rad/s: of the exact period doublings, those this far apart are located
BASELINE = "baseline"  # the locate stage's name of vibro's own contact (``tuned_path``)
NEAR = 4.0  # the cells within this factor of the matched timeconst x dampratio are computed first
NEAR_OTHER = 2.0  # and within this factor in the other planes (dt, integrators), next


@dataclass(frozen=True)
class Atlas:
    """One system's atlas: its omega grid (rad/s, "start:stop:step"), the solref axes and the
    (integrator, dt s) planes, in the order they are computed (None: the system's fine dt)."""

    key: str
    system: str
    omega: str
    timeconsts: tuple[float, ...]
    dampratios: tuple[float, ...]
    planes: tuple[tuple[str, float | None, tuple[float, ...]], ...]  # (integrator, dt, dampratios)
    mapped: bool  # the first plane in full; else, like the other planes, only its band (``cells``)


TIMECONSTS = (0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5)  # s
DAMPRATIOS = (0.003, 0.01, 0.03, 0.1, 1.0)
ATLASES = (
    Atlas(
        key="oscillator",
        system="vibro-impact",
        omega="0.5:7:0.25",
        timeconsts=TIMECONSTS,
        dampratios=DAMPRATIOS,
        planes=(
            ("Euler", None, DAMPRATIOS),
            ("Euler", 1e-4, DAMPRATIOS[:4]),
            ("Euler", 4e-4, DAMPRATIOS[:3]),
            ("Euler", 1e-3, DAMPRATIOS[:3]),
            ("implicitfast", None, DAMPRATIOS[:3]),
            ("discrete", None, DAMPRATIOS[:3]),
        ),
        mapped=True,
    ),
    Atlas(
        key="absorber",
        system=str(DOCS / "systems" / "absorber.toml"),
        omega="20:45:1",
        timeconsts=TIMECONSTS[1:],
        dampratios=DAMPRATIOS,
        planes=(("Euler", None, DAMPRATIOS), ("Euler", 4e-4, DAMPRATIOS[:3])),
        mapped=False,
    ),
)


def _name(value: float | None) -> str:
    return "default" if value is None else f"{value:g}"


def cell_path(cache: Path, atlas: Atlas, integrator: str, dt: float | None, tc: float, zeta: float) -> Path:
    return cache / atlas.key / f"{integrator}-dt{_name(dt)}" / f"T{tc:g}-z{zeta:g}.npz"


def reference_path(cache: Path, atlas: Atlas) -> Path:
    return cache / atlas.key / "reference.npz"


def tuned_path(cache: Path, atlas: Atlas, dt: float | None = None) -> Path:
    """The baseline at dt (s; None: the system's fine step): vibro's own MuJoCo contact (obstacle
    "contact", the CLI's default: direct-format solref (-stiffness / mass, 0) at the minimal
    impedance, the penalty spring itself)."""
    return cache / atlas.key / ("tuned-contact.npz" if dt is None else f"tuned-contact-dt{dt:g}.npz")


def euler_steps(atlas: Atlas) -> list[float | None]:
    """The dt (s; None: the system's fine step) of the atlas's Euler planes, in their order."""
    return [dt for integrator, dt, _ in atlas.planes if integrator == "Euler"]


def cells() -> list[tuple[Atlas, str, float | None, float, float]]:
    """The planned cells, in the order they are computed: each atlas's band, nearest the matched
    contact (``matched_product``) first: its first plane's cells within NEAR of it (and the
    oscillator's at MuJoCo's default solref), then the other planes' within NEAR_OTHER; then the
    rest of a mapped atlas's first plane, which shows where the agreeing settings lie. The other
    planes and the absorber (whose default solref, a contact of 80 ms in a forcing period of
    0.2 s, costs more than 20 min of CPU) are computed only within the band."""
    ranked = []
    for atlas in ATLASES:
        for rank, (integrator, dt, zetas) in enumerate(atlas.planes):
            for zeta in zetas:
                for tc in atlas.timeconsts:
                    distance = abs(math.log(tc * zeta / matched_product(atlas)))
                    if (tc, zeta) == DEFAULT_SOLREF and atlas is ATLASES[0]:  # MuJoCo's default: first
                        distance = 0.0
                    near = distance <= math.log(NEAR if rank == 0 else NEAR_OTHER)
                    group = 0 if near and rank == 0 else 1 if near else 2
                    if group < 2 or (rank == 0 and atlas.mapped):
                        ranked.append((group, rank, distance, (atlas, integrator, dt, tc, zeta)))
    return [cell for *_, cell in sorted(ranked, key=lambda r: r[:3])]


def matched_product(atlas: Atlas) -> float:
    """timeconst x dampratio (s) at which a standard-format solref contact lasts as long as the
    exact stop's: MuJoCo's effective stiffness d k = d^2 / (dmax^2 timeconst^2 dampratio^2) is
    1 / (timeconst dampratio)^2 where the impedance d is near dmax, so at low damping the contact
    lasts pi timeconst dampratio = pi sqrt(m / k) (the stop's mass and stiffness): the
    oscillator's 4.51 ms gives 1.44e-3 s, the absorber's (its reduced mass) 2.12e-3 s."""
    contact = {"oscillator": 4.5145e-3, "absorber": math.pi * math.sqrt((10 / 11) / 2e5)}[atlas.key]
    return contact / math.pi


def run_reference(atlas: Atlas, cache: Path) -> None:
    path = reference_path(cache, atlas)
    path.parent.mkdir(parents=True, exist_ok=True)
    vibro.sweep(
        atlas.system, omega=atlas.omega, engine="reference", lyapunov=True, out=path, resume=path.exists()
    )


def run_cell(args: tuple[Atlas, str, float | None, float, float, Path]) -> tuple[str, float | None]:
    """One cell's sweep, cached with its CPU time (s) beside it; None: another process holds it."""
    atlas, integrator, dt, tc, zeta, cache = args
    path = cell_path(cache, atlas, integrator, dt, tc, zeta)
    timing = path.with_suffix(".json")
    if timing.exists():
        return str(path), json.loads(timing.read_text())["cpu_s"]
    path.parent.mkdir(parents=True, exist_ok=True)
    if not claim(path.with_suffix(".claim")):
        return str(path), None
    cpu, wall = time.process_time(), time.perf_counter()
    # labels at the cell's own step: no confirmation pass (the atlas measures what each step gives)
    options = dict(
        obstacle="mujoco-default", solref=(tc, zeta), integrator=integrator, nthread=1, confirm=False
    )
    if dt is not None:
        options["dt"] = dt
    resume = path.exists()
    vibro.sweep(
        atlas.system, omega=atlas.omega, lyapunov=True, progress=False, out=path, resume=resume, **options
    )
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    # a resumed cell's time is its last run's alone: a lower bound of its cost
    timing.write_text(json.dumps({"cpu_s": cpu, "wall_s": wall, "resumed": resume}))
    path.with_suffix(".claim").unlink()
    return str(path), cpu


def claim(path: Path) -> bool:
    """Whether this process may compute the cell whose claim file is ``path``: it creates the file
    (with its pid), or takes it over from a process that is gone. Several runs of the script share
    one cache this way."""
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        try:
            os.kill(int(path.read_text()), 0)
            return False  # held by a live process
        except (ProcessLookupError, ValueError):
            path.write_text(str(os.getpid()))
            return True
    with os.fdopen(fd, "w") as file:
        file.write(str(os.getpid()))
    return True


def stage_reference(cache: Path, workers: int) -> None:
    """The exact sweeps, then the baselines (``tuned_path``) at every Euler plane's dt, timed like a
    cell."""
    for atlas in ATLASES:
        run_reference(atlas, cache)
    for atlas in ATLASES:
        for dt in euler_steps(atlas):
            path = tuned_path(cache, atlas, dt)
            if path.with_suffix(".json").exists():
                continue
            cpu = time.process_time()
            options = dict(lyapunov=True, progress=False, nthread=1, confirm=False)
            if dt is not None:
                options["dt"] = dt
            vibro.sweep(atlas.system, omega=atlas.omega, out=path, resume=path.exists(), **options)
            path.with_suffix(".json").write_text(json.dumps({"cpu_s": time.process_time() - cpu}))


def stage_cells(cache: Path, workers: int) -> None:
    todo = [(*c, cache) for c in cells()]
    with ProcessPoolExecutor(workers) as pool:
        for i, (path, cpu) in enumerate(pool.map(run_cell, todo), 1):
            held = "held by another process" if cpu is None else f"{cpu:.0f} s CPU"
            print(f"[{i}/{len(todo)}] {Path(path).relative_to(cache)}: {held}", flush=True)


def stage_impacts(cache: Path, workers: int) -> None:
    path = cache / "impacts.json"
    out = json.loads(path.read_text()) if path.exists() else {}
    atlas = ATLASES[0]
    for tc in atlas.timeconsts:
        for zeta in atlas.dampratios:
            key = f"{tc:g},{zeta:g}"
            if key in out:
                continue
            try:
                hit = cv.single_impact(cv.solver_variant(f"std-{tc:g}-{zeta:g}", IMPACT_DT))[0]
            except vibro.VibroError as exc:  # diverged
                out[key] = {"restitution": None, "contact_ms": None, "why": str(exc)}
            else:  # no complete contact: it did not leave the wall in the experiment's time
                done = len(hit) == 1
                out[key] = {
                    "restitution": float(hit.restitution[0]) if done else None,
                    "contact_ms": 1e3 * float(hit.duration[0]) if done else None,
                }
            path.write_text(json.dumps(out, indent=1))
            print(key, out[key], flush=True)


def period_doublings() -> list[float]:
    """The exact period-1 branch's smooth period doublings (rad/s), as ``contact_bifurcations.py``
    located them (docs/figures/contact_bifurcations.json), at least LOCATE_APART apart."""
    rows = json.loads((DOCS / "figures" / "contact_bifurcations.json").read_text())["rows"]
    out: list[float] = []
    for omega in sorted(r["omega_exact"] for r in rows if r["kind"] == "period-doubling"):
        if not out or omega - out[-1] >= LOCATE_APART:
            out.append(omega)
    return out


def located_cells(cache: Path) -> list[tuple[float, float]]:
    """(timeconst, dampratio) of the LOCATED cells of the oscillator's default plane with the most
    labels right (the fewest CPU seconds first among equals)."""
    atlas = ATLASES[0]
    reference = vibro.load(reference_path(cache, atlas))
    found = []
    for zeta in atlas.dampratios:
        for tc in atlas.timeconsts:
            path = cell_path(cache, atlas, "Euler", None, tc, zeta)
            if path.with_suffix(".json").exists():
                found.append(measure_cell(path, reference, "Euler", tc, zeta))
    found.sort(key=lambda c: (-c.agreement, c.cpu_s))
    return [(c.timeconst, c.dampratio) for c in found[:LOCATED]]


def stage_locate(cache: Path, workers: int) -> None:
    """Each period doubling located on the MuJoCo map of the best cells (``located_cells``) and of
    the baseline (vibro's own contact, the CLI's default), from the exact orbit there; resumable."""
    path = cache / "locate.json"
    done = json.loads(path.read_text()) if path.exists() else {}
    system = ImpactOscillator(load_system(ATLASES[0].system))
    for omega in period_doublings():
        reference = ReferenceEngine(system, [omega])
        start = reference.advance(np.zeros((1, 4)), np.ones(1, dtype=np.int64), 160).last
        state = shoot(reference, start).state[0]
        settings = {BASELINE: ModelOptions()} | {
            f"{tc:g},{zeta:g}": ModelOptions(obstacle="mujoco-default", solref=(tc, zeta))
            for tc, zeta in located_cells(cache)
        }
        for setting, model in settings.items():
            key = f"{setting} {omega:.9f}"
            if key in done:
                continue
            cpu = time.process_time()
            try:
                found = locate(MujocoEngine(system, [omega], options=model), "period-doubling", omega, state)
            except vibro.VibroError as exc:
                done[key] = {"error": str(exc)}
            else:
                done[key] = {"omega": found.omega, "bracket": found.bracket.tolist()}
            done[key]["cpu_s"] = time.process_time() - cpu
            path.write_text(json.dumps(done, indent=1))
            print(key, done[key], flush=True)


STAGES = {
    "reference": stage_reference,
    "cells": stage_cells,
    "impacts": stage_impacts,
    "locate": stage_locate,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stage", action="append", choices=[*STAGES, "report"])
    parser.add_argument("--cache", type=Path, default=ROOT / "runs" / "contact-atlas")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    for stage in args.stage or [*STAGES, "report"]:
        if stage == "report":
            report(args.cache)
        else:
            STAGES[stage](args.cache, args.workers)


# -- measures ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Cell:
    """One computed cell's measures against the exact sweep of its grid (n omegas)."""

    integrator: str
    dt: float  # s, the fine step used
    timeconst: float  # s
    dampratio: float
    agreement: float  # share of the n omegas with the exact label
    categories: float  # share with the exact category (periodic, chaotic, quasi-periodic, failed)
    section_rms: float  # state scales, over the omegas periodic in both with one period; NaN: none
    section_median: float  # state scales, the same points' median
    section_worst: float  # rad/s, the omega of the largest of them
    periodic_both: int
    differ: tuple[float, ...]  # rad/s, the omegas whose label differs
    labels: tuple[str, ...]
    cpu_s: float  # of its last run: a lower bound where it was resumed
    resumed: bool
    sim_time_s: float


def section_error(result, reference, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n,) the largest distance (max norm in state scales) from each of the last k section points
    of ``result`` to the nearest of ``reference``'s, where both are period-k with the same k
    (else NaN), and (n,) bool where they are."""
    both = (result.period == reference.period) & (result.period > 0)
    both &= (result.status == "ok") & (reference.status == "ok")
    error = np.full(result.omega.shape, np.nan)
    for i in np.flatnonzero(both):
        k = int(result.period[i])
        mine = result.poincare[i, result.count[i] - k : result.count[i]] / scale
        exact = reference.poincare[i, reference.count[i] - k : reference.count[i]] / scale
        error[i] = np.abs(mine[:, None, :] - exact[None, :, :]).max(axis=2).min(axis=1).max()
    return error, both


def measure_cell(path: Path, reference, integrator: str, tc: float, zeta: float) -> Cell:
    result = vibro.load(path)
    labels, exact = classify(result), classify(reference)
    error, both = section_error(result, reference, state_scale(reference.config.run.make_system()))
    timing = json.loads(path.with_suffix(".json").read_text())
    return Cell(
        integrator=integrator,
        dt=float(np.nanmax(result.dt)),
        timeconst=tc,
        dampratio=zeta,
        agreement=float((labels == exact).mean()),
        categories=float((category(labels) == category(exact)).mean()),
        section_rms=float(np.sqrt(np.mean(error[both] ** 2))) if both.any() else math.nan,
        section_median=float(np.median(error[both])) if both.any() else math.nan,
        section_worst=float(result.omega[both][np.argmax(error[both])]) if both.any() else math.nan,
        periodic_both=int(both.sum()),
        differ=tuple(float(w) for w in result.omega[labels != exact]),
        labels=tuple(str(x) for x in labels),
        cpu_s=float(timing["cpu_s"]),
        resumed=bool(timing.get("resumed", False)),
        sim_time_s=float(result.sim_time.sum()),
    )


def measured(cache: Path) -> dict[str, dict]:
    """Per atlas key: the reference's labels and omegas, and its computed cells by plane."""
    out = {}
    for atlas in ATLASES:
        reference = vibro.load(reference_path(cache, atlas))
        planes = {}
        for integrator, dt, zetas in atlas.planes:
            found = []
            for zeta in zetas:
                for tc in atlas.timeconsts:
                    path = cell_path(cache, atlas, integrator, dt, tc, zeta)
                    if path.with_suffix(".json").exists():
                        found.append(measure_cell(path, reference, integrator, tc, zeta))
            planes[plane_name(integrator, dt)] = found
        out[atlas.key] = {
            "omega": [float(w) for w in reference.omega],
            "labels": [str(x) for x in classify(reference)],
            "planes": planes,
        }
    return out


def plane_name(integrator: str, dt: float | None) -> str:
    return f"{integrator}, dt {'= the system fine step' if dt is None else f'= {dt:g} s'}"


def plane_stem(name: str) -> str:
    """A file name's stem for the plane ``name`` (``plane_name``): "Euler_fine", "Euler_0.0001"."""
    integrator, dt = name.split(", dt = ")
    return f"{integrator}_{'fine' if dt.endswith('fine step') else dt.removesuffix(' s')}"


# -- figures -------------------------------------------------------------------------------
def plot_plane(path: Path, atlas: Atlas, plane: str, found: list[Cell]) -> Path:
    """Three maps over (timeconst, dampratio): label agreement, the median section error (the RMS
    is the largest point's where one dominates: the tables give both), CPU time."""
    tcs, zetas = atlas.timeconsts, atlas.dampratios
    grids = {k: np.full((len(zetas), len(tcs)), np.nan) for k in ("agreement", "section_median", "cpu_s")}
    for c in found:
        for k, grid in grids.items():
            grid[zetas.index(c.dampratio), tcs.index(c.timeconst)] = getattr(c, k)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4), constrained_layout=True)
    specs = (
        ("agreement", "label agreement with the exact engine", "RdYlGn", dict(vmin=0, vmax=1), "{:.0%}"),
        ("section_median", "median section error (state scales)", "viridis_r", dict(norm="log"), "{:.0e}"),
        ("cpu_s", "CPU time of the sweep, s (one core)", "magma_r", dict(), "{:.0f}"),
    )
    for ax, (key, title, cmap, scale, fmt) in zip(axes, specs, strict=True):
        grid = grids[key]
        finite = grid[np.isfinite(grid) & (grid > 0)]
        kw = dict(scale)
        if kw.get("norm") == "log":
            kw["norm"] = matplotlib.colors.LogNorm(finite.min(), finite.max()) if finite.size else None
        image = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, origin="lower", aspect="auto", **kw)
        fig.colorbar(image, ax=ax)
        for (i, j), value in np.ndenumerate(grid):
            if np.isfinite(value):
                r, g, b, _ = image.cmap(image.norm(value))
                ink = "k" if 0.3 * r + 0.6 * g + 0.1 * b > 0.5 else "w"  # readable on the cell
                ax.text(j, i, fmt.format(value), ha="center", va="center", fontsize=7, color=ink)
            else:
                ax.text(j, i, "-", ha="center", va="center", fontsize=7, color="grey")
        if key == "agreement":
            for (i, j), value in np.ndenumerate(grid):
                if value >= AGREEING:
                    ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, lw=2, ec="k"))
        matched = [
            np.interp(math.log(matched_product(atlas) / z), np.log(tcs), np.arange(len(tcs))) for z in zetas
        ]
        ax.plot(matched, np.arange(len(zetas)), "k--", lw=1.2, label="contact time = the exact stop's")
        if DEFAULT_SOLREF[1] in zetas and DEFAULT_SOLREF[0] in tcs:
            ax.plot(
                tcs.index(DEFAULT_SOLREF[0]), zetas.index(DEFAULT_SOLREF[1]), "s", mfc="none", mec="b", ms=18
            )
        ax.set_xticks(range(len(tcs)), [f"{t:g}" for t in tcs])
        ax.set_yticks(range(len(zetas)), [f"{z:g}" for z in zetas])
        ax.set_xlabel("solref timeconst (s)")
        ax.set_ylabel("solref dampratio")
        ax.set_title(title, fontsize=10)
    axes[0].legend(loc="upper right", fontsize=7)
    fig.suptitle(
        f"{atlas.key}: MuJoCo contact, default solimp, {plane} (blue square: MuJoCo's default solref)"
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


LABEL_COLORS = {
    "chaotic": "tab:red",
    "quasi-periodic": "tab:orange",
    "periodic-slow": "tab:olive",
    "aperiodic": "tab:pink",
    "failed": "black",
}


def label_color(label: str) -> str:
    if label.startswith("period-"):
        k = int(label.split("-")[1])
        return plt.get_cmap("Blues")(min(0.3 + 0.12 * k, 1.0))
    return LABEL_COLORS[label]


def plot_strips(path: Path, atlas: Atlas, data: dict, rows: list[Cell], title: str) -> Path:
    """The labels over omega of the exact engine (top) and of each cell of ``rows``."""
    omega = np.asarray(data["omega"])
    fig, ax = plt.subplots(figsize=(12, 0.45 * (len(rows) + 1) + 1.4), constrained_layout=True)
    names = ["exact"] + [f"T={c.timeconst:g}, z={c.dampratio:g}" for c in rows]
    step = omega[1] - omega[0]
    for r, labels in enumerate([data["labels"], *[c.labels for c in rows]]):
        for w, label in zip(omega, labels, strict=True):
            ax.add_patch(plt.Rectangle((w - step / 2, r - 0.4), step, 0.8, color=label_color(label)))
            if label.startswith("period-") and label != "period-1":
                ax.text(w, r, label.split("-")[1], ha="center", va="center", fontsize=6)
            if r and label != data["labels"][list(omega).index(w)]:
                ax.plot(w, r + 0.42, "kv", ms=3)
    ax.set_xlim(omega[0] - step, omega[-1] + step)
    ax.set_ylim(len(names) - 0.5, -0.5)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.set_xlabel("omega (rad/s)")
    handles = [
        plt.Rectangle((0, 0), 1, 1, color=label_color(k)) for k in ("period-1", "period-3", *LABEL_COLORS)
    ]
    ax.legend(
        handles,
        ["period-1", "period-k (k written)", *LABEL_COLORS],
        ncol=7,
        fontsize=7,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.25 if len(rows) < 5 else -0.12),
    )
    ax.set_title(f"{atlas.key}: {title} (a triangle: the label differs from the exact one)", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def softening_paths(atlas: Atlas, found: list[Cell]) -> dict[str, list[Cell]]:
    """Two ways the contact softens, as computed cells: more damping at the exact stop's contact
    time (the cells nearest ``matched_product``, by dampratio), and a longer contact at the least
    damping (by timeconst)."""
    by = {(c.timeconst, c.dampratio): c for c in found}
    matched = []
    for zeta in atlas.dampratios:
        near = min(atlas.timeconsts, key=lambda tc: abs(math.log(tc * zeta / matched_product(atlas))))
        if (near, zeta) in by:
            matched.append(by[near, zeta])
    low = [by[tc, atlas.dampratios[0]] for tc in atlas.timeconsts if (tc, atlas.dampratios[0]) in by]
    return {
        "more damping at the exact contact time": matched,
        f"a longer contact at dampratio {atlas.dampratios[0]:g}": low,
    }


def _fmt_omegas(omegas: tuple[float, ...], limit: int = 12) -> str:
    text = ", ".join(f"{w:g}" for w in omegas[:limit])
    return text + (f" (+{len(omegas) - limit} more)" if len(omegas) > limit else "") if omegas else "none"


def _cpu(c: Cell) -> str:
    """The cell's CPU seconds, ">= N" where it was resumed (its last run's alone)."""
    return f"{'>= ' if c.resumed else ''}{c.cpu_s:.0f}"


def _setting(c: Cell) -> str:
    return f"({c.timeconst:g}, {c.dampratio:g})"


def answers(data: dict[str, dict], cache: Path) -> list[str]:
    """The page's three questions, answered from the measured cells."""
    lines = ["### The answers", ""]
    for atlas in ATLASES:
        d = data[atlas.key]
        n = len(d["omega"])
        lines += [f"**{atlas.key}** ({n} omegas; a setting is (timeconst s, dampratio)):", ""]
        euler = [(dt, d["planes"][plane_name("Euler", dt)]) for dt in euler_steps(atlas)]
        for dt, found in euler:
            if not found:
                continue
            good = sorted((c for c in found if c.agreement >= AGREEING), key=lambda c: c.cpu_s)
            best = max(found, key=lambda c: (c.agreement, -c.cpu_s))
            where = "the system's fine step" if dt is None else f"dt = {dt:g} s"
            if good:
                lines.append(
                    f"- Euler at {where}: {len(good)} of {len(found)} computed settings label every point as "
                    f"the exact engine does: {', '.join(_setting(c) for c in good)}; the cheapest "
                    f"{_setting(good[0])}, {_cpu(good[0])} s of CPU, RMS section error "
                    f"{good[0].section_rms:.1e}."
                )
            else:
                lines.append(
                    f"- Euler at {where}: none of {len(found)} computed settings; the best {_setting(best)} "
                    f"labels {best.agreement:.0%} ({_cpu(best)} s of CPU), differing at omega = "
                    f"{_fmt_omegas(best.differ)}."
                )
        lines += _across_planes(atlas, d)
        lines += _baseline(atlas, cache)
        default = [c for c in euler[0][1] if (c.timeconst, c.dampratio) == DEFAULT_SOLREF]
        if default:
            c = default[0]
            lines.append(
                f"- MuJoCo's default solref {_setting(c)}: {c.agreement:.0%} of the labels, differing at "
                f"omega = {_fmt_omegas(c.differ)}; RMS section error {c.section_rms:.2f} state scales."
            )
        lines.append("")
    lines += bifurcation_answers(cache)
    return lines


def _baseline(atlas: Atlas, cache: Path) -> list[str]:
    """The baseline (``tuned_path``) at each Euler plane's dt that was computed."""
    reference = vibro.load(reference_path(cache, atlas))
    rows = []
    for dt in euler_steps(atlas):
        if (tuned := tuned_path(cache, atlas, dt)).with_suffix(".json").exists():
            c = measure_cell(tuned, reference, "Euler", math.nan, math.nan)
            where = "the system's fine step" if dt is None else f"dt = {dt:g} s"
            rows.append(
                f"at {where}, {c.agreement:.0%} of the labels"
                + (f", differing at omega = {_fmt_omegas(c.differ)}" if c.differ else "")
                + f", median section error {c.section_median:.1e}, {c.sim_time_s:.0f} s simulated, "
                f"{_cpu(c)} s of CPU"
            )
    if not rows:
        return []
    return [
        "- The baseline, vibro's own MuJoCo contact (`--obstacle contact`, the default: a "
        "direct-format solref, the penalty spring itself, restitution 1): " + "; ".join(rows) + "."
    ]


def _across_planes(atlas: Atlas, d: dict) -> list[str]:
    """The best setting of the first plane in every plane that computed it: how it scales with dt
    and the integrator."""
    first = d["planes"][plane_name(*atlas.planes[0][:2])]
    if not first or len(atlas.planes) < 2:
        return []
    best = max(first, key=lambda c: (c.agreement, -c.cpu_s))
    rows = []
    for integrator, dt, _ in atlas.planes:
        for c in d["planes"][plane_name(integrator, dt)]:
            if (c.timeconst, c.dampratio) == (best.timeconst, best.dampratio):
                rows.append(
                    f"{integrator} at dt = {c.dt:.3g} s: {c.agreement:.0%} of the labels, "
                    f"{c.sim_time_s:.0f} s simulated, {_cpu(c)} s of CPU, "
                    f"median section error {c.section_median:.1e}"
                )
    if len(rows) < 2:
        return []
    return [f"- The best setting {_setting(best)} across the planes: " + "; ".join(rows) + "."]


def bifurcation_answers(cache: Path) -> list[str]:
    """The period doublings on MuJoCo's map: the default contact's (from contact_bifurcations.json)
    and the best cells' (the locate stage)."""
    rows = json.loads((DOCS / "figures" / "contact_bifurcations.json").read_text())["rows"]
    kept = [r for r in rows if r["variants"].get("mujoco-default", {}).get("omega") is not None]
    lines = [
        "**The smooth bifurcations** of the exact period-1 branch (`scripts/contact_bifurcations.py`, "
        "docs/contact-vs-penalty.md): on MuJoCo's default contact, "
        f"{len(kept)} of {len(rows)} are found within 0.5 rad/s of their exact place; the branch's "
        "multipliers stay away from -1 and +1 there. The default contact does not shift them: it "
        "removes them.",
        "",
    ]
    path = cache / "locate.json"
    if not path.exists():
        return lines
    located = json.loads(path.read_text())
    lines += [
        "The exact period doublings located on the best cells' maps and on the baseline's (vibro's own "
        "contact; `vibro.orbits.locate`, Euler at the fine step), shift = MuJoCo - exact, rad/s:",
        "",
        "| omega exact | " + " | ".join(sorted({k.split()[0] for k in located})) + " |",
        "|---|" + "---|" * len({k.split()[0] for k in located}),
    ]
    for omega in period_doublings():
        cells_ = []
        for setting in sorted({k.split()[0] for k in located}):
            got = located.get(f"{setting} {omega:.9f}")
            if got is None:
                cells_.append("-")
            elif "omega" in got:
                cells_.append(f"{got['omega'] - omega:+.4f}")
            else:
                cells_.append("not found")
        lines.append(f"| {omega:.4f} | " + " | ".join(cells_) + " |")
    lines.append("")
    return lines


def report(cache: Path) -> None:
    """The JSON, the figures and the generated section of docs/contact-atlas.md from the cache."""
    FIGURES.mkdir(parents=True, exist_ok=True)
    data = measured(cache)
    impacts = json.loads((cache / "impacts.json").read_text()) if (cache / "impacts.json").exists() else {}
    lines = [BEGIN, "", "## The measured atlas", ""]
    total = sum(c.cpu_s for d in data.values() for f in d["planes"].values() for c in f)
    count = sum(len(f) for d in data.values() for f in d["planes"].values())
    planned = len(cells())
    lines += [
        f"{count} of the {planned} planned cells are computed, {total / 3600:.1f} CPU hours in all "
        "(the cells nearest the exact stop's contact time first: a `-` in a map is a cell not computed).",
        "",
        *answers(data, cache),
    ]
    for atlas in ATLASES:
        d = data[atlas.key]
        n = len(d["omega"])
        lines += [f"### {atlas.key}: omega = {atlas.omega} rad/s ({n} points)", ""]
        for plane, found in d["planes"].items():
            if not found:
                continue
            name = f"{atlas.key}_{plane_stem(plane)}.png"
            plot_plane(FIGURES / name, atlas, plane, found)
            good = sorted((c for c in found if c.agreement >= AGREEING), key=lambda c: c.cpu_s)
            lines += [f"#### {plane}", "", f"![{atlas.key}, {plane}](figures/contact-atlas/{name})", ""]
            lines += [
                "| timeconst s | dampratio | labels | categories | section error: RMS (points), median, "
                "largest at omega | simulated s | CPU s | differs at omega |",
                "|---|---|---|---|---|---|---|",
            ]
            for c in sorted(found, key=lambda c: (-c.agreement, c.cpu_s)):
                lines.append(
                    f"| {c.timeconst:g} | {c.dampratio:g} | {c.agreement:.1%} | {c.categories:.1%} | "
                    f"{c.section_rms:.1e} ({c.periodic_both}), {c.section_median:.1e}, {c.section_worst:g} | "
                    f"{c.sim_time_s:.0f} | {_cpu(c)} | {_fmt_omegas(c.differ, 8)} |"
                )
            cheapest = (
                f"the cheapest: timeconst {good[0].timeconst:g} s, dampratio {good[0].dampratio:g}, "
                f"{_cpu(good[0])} s CPU"
                if good
                else "none"
            )
            lines += [
                "",
                f"At least {AGREEING:.0%} of the labels ({math.ceil(AGREEING * n)} of {n}): "
                f"{len(good)} of the "
                f"{len(found)} computed cells; {cheapest}. The section error is over the points periodic "
                "in both with the same period (their count in brackets), in state scales; simulated s: the "
                "sweep's simulated time, all points.",
                "",
            ]
            if plane == plane_name(*atlas.planes[0][:2]):  # the first plane alone: one file per atlas
                for title, rows in softening_paths(atlas, found).items():
                    if len(rows) < 2:
                        continue
                    strip = f"{atlas.key}_strips_{'damping' if 'damping' in title else 'contact'}.png"
                    plot_strips(FIGURES / strip, atlas, d, rows, title)
                    lines += [f"![{atlas.key}: {title}](figures/contact-atlas/{strip})", ""]
                    lines += [
                        "| timeconst s | dampratio | restitution | contact ms | labels | differs at omega |"
                    ]
                    lines += ["|---|---|---|---|---|---|"]
                    for c in rows:
                        hit = (
                            impacts.get(f"{c.timeconst:g},{c.dampratio:g}", {})
                            if atlas.key == "oscillator"
                            else {}
                        )
                        e, ms = hit.get("restitution"), hit.get("contact_ms")
                        lines.append(
                            f"| {c.timeconst:g} | {c.dampratio:g} | {'-' if e is None else f'{e:.3f}'} | "
                            f"{'-' if ms is None else f'{ms:.2f}'} | {c.agreement:.1%} | "
                            f"{_fmt_omegas(c.differ)} |"
                        )
                    lines.append("")
    if impacts:
        lines += [
            "### One impact at 1 m/s on the oscillator's stop (dt = 2.5e-5 s)",
            "",
            "Restitution -v_out/v_in and contact time (ms) of m2 alone hitting the wall (`single_impact`); "
            "the exact stop: 1.000 and 4.515 ms. `-`: the contact outlasts the 0.25 s experiment.",
            "",
            "| dampratio \\ timeconst s | " + " | ".join(f"{t:g}" for t in ATLASES[0].timeconsts) + " |",
            "|---|" + "---|" * len(ATLASES[0].timeconsts),
        ]
        for zeta in ATLASES[0].dampratios:
            row = []
            for tc in ATLASES[0].timeconsts:
                hit = impacts.get(f"{tc:g},{zeta:g}", {})
                e, ms = hit.get("restitution"), hit.get("contact_ms")
                row.append("-" if e is None else f"{e:.3f} / {ms:.2f}")
            lines.append(f"| {zeta:g} | " + " | ".join(row) + " |")
        lines.append("")
    lines.append(END)
    write_section(DOCS / "contact-atlas.md", SECTION, "\n".join(lines))
    json_out = {
        key: {
            **{k: v for k, v in d.items() if k != "planes"},
            "planes": {p: [dataclasses.asdict(c) for c in f] for p, f in d["planes"].items()},
        }
        for key, d in data.items()
    }
    json_out["impacts"] = impacts
    (DOCS / "figures" / "contact_atlas.json").write_text(json.dumps(json_out, indent=1))
    print(f"{count} cells reported, {total:.0f} s CPU")


if __name__ == "__main__":
    main()
