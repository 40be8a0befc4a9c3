"""``vibro figures``: the seed's figures 2-7 (and 9-10) from the embedded defaults.

Sweeps are saved beside the PNGs (``sweep_<engine>.npz``) and reused when their
configuration matches, resumed when they were interrupted.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from vibro.dynamics.settle import orbit_points
from vibro.dynamics.simulate import RunConfig, make_engine
from vibro.engines.base import Engine
from vibro.engines.mujoco.mjcf import system_stepping
from vibro.engines.mujoco.options import ModelOptions
from vibro.engines.registry import ENGINE_KINDS
from vibro.errors import VibroError
from vibro.plots.paper import ATTRACTOR_FIGURES, AttractorPanel, plot_attractors, plot_bifurcation, plot_lle
from vibro.plots.results import engine_label
from vibro.studies.paper import claims_report
from vibro.sweeps.classify import classify, write_windows_csv
from vibro.sweeps.config import SweepConfig, parse_range
from vibro.sweeps.result import SweepResult, load_sweep
from vibro.sweeps.run import run_sweep
from vibro.systems.oscillator import ImpactOscillator
from vibro.systems.registry import load_system

PAPER_OMEGA = "0.5:7:0.02"  # the seed's grid, 326 values
# MuJoCo steps of the sweeps: Euler at FINE_DT around impacts, RK4 at COARSE_DT in free flight
FINE_DT, COARSE_DT = system_stepping(ImpactOscillator(load_system("vibro-impact")))
SECTION_POINTS = 200  # points of the section panels in figs. 4-7 (periodic orbits stop at 32)
DENSE_PERIODS = 12  # periods of trajectory drawn in the attractor panels


def paper_sweep(engine: str, *, quick: bool = False) -> SweepConfig:
    """The sweep behind figs. 2-3 for one engine (quick: a coarse grid, for tests)."""
    run = RunConfig(
        engine=engine,
        model=ModelOptions(timestep=FINE_DT),
        coarse_dt=COARSE_DT if ENGINE_KINDS[engine].mujoco_model else None,
        transient=60.0 if quick else 100.0,
        periods=32 if quick else 64,
    )
    omega = parse_range("0.5:7:0.25" if quick else PAPER_OMEGA, name="omega")
    return SweepConfig(run=run, omega=tuple(omega), lyapunov=True)


# the shipped example map (``vibro figures --maps``, docs/figures/map_reference.png): omega x B
# over the paper's omega range, 66 x 11 points (the paper's B = 0.03 m is the top row)
MAP_OMEGA, MAP_B = "0.5:7:0.1", "0.005:0.03:0.0025"


def map_sweep(engine: str, *, quick: bool = False) -> SweepConfig:
    """The omega x B sweep behind ``map_<engine>.png`` (quick: 6 x 3 points, for tests)."""
    base = paper_sweep(engine, quick=quick)
    omega = parse_range("0.5:7:1.3" if quick else MAP_OMEGA, name="omega")
    values = parse_range("0.01:0.03:0.01" if quick else MAP_B, name="param B")
    return dataclasses.replace(base, omega=tuple(omega), param="B", values=tuple(values))


def sweep_cached(config: SweepConfig, path: Path, *, progress: bool) -> SweepResult:
    """Load ``path`` if it holds this finished sweep, resume it if unfinished, else run it."""
    if path.exists():
        try:
            cached = load_sweep(path)
        except VibroError:
            cached = None
        if cached is not None and cached.config.fingerprint() == config.fingerprint():
            if (cached.status != "pending").all():
                return cached
            return run_sweep(config, out=path, resume=True, progress=progress)
    return run_sweep(config, out=path, force=True, progress=progress)  # the folder needed --force


def attractor_panels(engine_name: str, omegas: tuple[float, ...], *, quick: bool) -> list[AttractorPanel]:
    """Dense trajectories, section points and LLE at the figure frequencies, batched."""
    run = RunConfig(
        engine=engine_name, model=ModelOptions(timestep=FINE_DT), transient=60.0 if quick else 100.0
    )
    omega = np.array(omegas)
    points = 40 if quick else SECTION_POINTS
    coarse = ENGINE_KINDS[engine_name].mujoco_model
    engine: Engine = make_engine(dataclasses.replace(run, coarse_dt=COARSE_DT if coarse else None), omega)
    orbits = orbit_points(
        engine, np.zeros(4), transient=run.transient, periods=points, lyapunov=True, min_points=32
    )
    # the drawn stretch: DENSE_PERIODS periods on from the last section point, at dt throughout
    spp = _dense_samples(omega)
    dense = make_engine(run, omega, samples_per_period=spp)
    last = orbits.points[np.arange(len(omega)), np.maximum(orbits.count - 1, 0)]
    stretch = dense.advance(last, orbits.q, 4 * DENSE_PERIODS, samples=DENSE_PERIODS * spp)
    panels = []
    for i, w in enumerate(omega):
        panels.append(
            AttractorPanel(
                engine=engine_name,
                label=engine_label(run) + (f"; free flight RK4 {COARSE_DT:g} s in (b)" if coarse else ""),
                omega=float(w),
                trajectory=stretch.state[i],
                section=orbits.points[i],
                lle=float(orbits.lle[i]),
                periods=DENSE_PERIODS,
            )
        )
    return panels


def _dense_samples(omega: np.ndarray) -> int:
    """Samples per period, the same for all: about every 2 ms at the slowest frequency."""
    return 4 * int(np.ceil(2 * np.pi / omega.min() / 2e-3 / 4))


def reproduce(
    out: Path,
    *,
    quick: bool = False,
    progress: bool = True,
    rrd: Path | None = None,
    maps: bool = False,
) -> list[Path]:
    """Write figs. 2-7, the windows CSV and the claims report into ``out`` (maps: also the
    omega x B example map of the exact engine, ``map_reference.png``); returns the files."""
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    written: list[Path] = []
    results = {}
    for engine in ("mujoco", "reference"):
        _say(f"sweep: {engine} ...", progress)
        results[engine] = sweep_cached(
            paper_sweep(engine, quick=quick), out / f"sweep_{engine}.npz", progress=progress
        )
    sweeps = list(results.values())
    written.append(plot_bifurcation(out / "fig2_bifurcation.png", sweeps))
    written.append(plot_lle(out / "fig3_lle.png", sweeps))
    for engine, result in results.items():
        write_windows_csv(out / f"windows_{engine}.csv", result.omega, classify(result), engine)
        written.append(out / f"windows_{engine}.csv")
    claims = out / "claims.md"
    claims.write_text(claims_report({engine_label(r.config.run): r for r in sweeps}))
    written.append(claims)

    omegas = tuple(w for ws in ATTRACTOR_FIGURES.values() for w in ws)
    _say("attractors ...", progress)
    panels = [p for engine in results for p in attractor_panels(engine, omegas, quick=quick)]
    for number, ws in ATTRACTOR_FIGURES.items():
        chosen = [p for p in panels if p.omega in ws]
        written.append(plot_attractors(out / f"fig{number}_attractor.png", number, chosen))

    from vibro.plots.quarter_car import quarter_car_figures

    _say("quarter car ...", progress)
    written += quarter_car_figures(out, quick=quick)
    if maps:
        written.append(example_map(out, quick=quick, progress=progress))
    if rrd is not None:
        log_sweeps(rrd, results)
    _say(f"figures: {len(written)} files in {out} ({time.perf_counter() - start:.0f} s)", progress)
    return written


def example_map(out: Path, *, engine: str = "reference", quick: bool = False, progress: bool = True) -> Path:
    """The omega x B map (``map_sweep``) into ``out``: its sweep file and ``map_<engine>.png``."""
    from vibro.plots.maps import plot_map

    _say(f"map: {engine} omega x B ...", progress)
    result = sweep_cached(map_sweep(engine, quick=quick), out / f"sweep_map_{engine}.npz", progress=progress)
    return plot_map(out / f"map_{engine}.png", result)


def log_sweeps(path: Path, results: dict) -> None:
    """Write the bifurcation diagrams of several sweeps (prefix -> SweepResult) to one .rrd."""
    from vibro.viz.rerun import close_recording, log_bifurcation, open_recording, send_blueprint

    rec = open_recording(path)
    try:
        for prefix, r in results.items():
            log_bifurcation(rec, r.omega, r.poincare, r.status, prefix=prefix)
        send_blueprint(rec, bifurcations=list(results))
    finally:
        close_recording(rec)


def _say(message: str, enabled: bool) -> None:
    if enabled:
        print(message, file=sys.stderr)
