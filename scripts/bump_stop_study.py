"""The paper's conjecture: does a bump stop make the quarter car chaotic?

Maps the LLE of the quarter car with a bump stop over vehicle speed x clearance
with the exact reference engine (tangent + saltation), for two stop stiffnesses,
then re-checks the least stable points with a longer reference run and with
MuJoCo (Benettin) at two timesteps. Writes docs/figures/bump_stop_map_*.png and
docs/figures/bump_stop_study.json (every number quoted in docs/quarter-car-bump-stop.md).

The car is piecewise linear with two lengths, the road amplitude a and the
clearance: scaling both scales the whole motion, so the LLE depends on
clearance / a only and the clearance axis is also the amplitude axis. The
script checks this at one point.

    .venv/bin/python scripts/bump_stop_study.py [--quick]

About 10 minutes on 2 cores (two worker processes for the map); --quick is a
coarse grid for trying the script (about 1 minute).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from vibro.dynamics.poincare import detect_period, stroboscopic
from vibro.engines.reference import ReferenceEngine
from vibro.plots.quarter_car import plot_bump_stop_map, speed_sweep
from vibro.systems.description import Parameters
from vibro.systems.oscillator import ImpactOscillator, speed_to_omega
from vibro.systems.registry import load_system

OUT = Path(__file__).resolve().parent.parent / "docs" / "figures"
SYSTEM = "quarter-car"
C2 = load_system(SYSTEM).parameters["c2"]
STIFFNESS = {"soft": 100 * C2, "stiff": 1000 * C2}  # N/m: 2.4e6 (10 ms contacts), 2.4e7 (3 ms)
PERIOD_TOL = 1e-7  # m, m/s: section points repeating to this are periodic
LLE_TIME = 10.0  # s, map (second half averaged: 5-10 s)
CHECK_LLE_TIME = 60.0  # s, spot checks (60-120 s, second half averaged)
LONG_LLE_TIME = 240.0  # s, the reference's long re-check at the spots
SPOT_DTS = (1e-3, 1e-4, 1e-5)  # s, MuJoCo spot-check timesteps
SPOTS_PER_MAP = 3  # the highest LLE of each map, at least SPOT_SPACING m/s apart
SPOT_SPACING = 2.0
# (stiffness N/m, clearance m, speed m/s) of the scaling check: a period-2 orbit on the stop (a chaotic
# one would amplify the rounding differences between the two runs)
SCALING_POINT = (STIFFNESS["soft"], 0.005, 20.0)


def car_params(**changes: float) -> Parameters:
    """The quarter car's parameters (its system file's) with ``changes``."""
    return load_system(SYSTEM).parameters.replace(**changes)


def row(stiffness: float, clearance: float, speeds: np.ndarray, periods: int) -> dict:
    """One clearance: LLE, orbit period and peak loads at every speed (reference engine)."""
    params = car_params(bump_stiffness=stiffness, clearance=clearance)
    sw = speed_sweep("reference", speeds, params=params, periods=periods, lle_time=LLE_TIME)
    return {
        "lle": sw.lle.tolist(),
        "period": [int(detect_period(p, tol=PERIOD_TOL)) for p in sw.points],
        "peak_force": sw.peak_force.tolist(),
        "tyre_unloading": sw.tyre_unloading.tolist(),
    }


def spot_check(stiffness: float, clearance: float, speed: float) -> dict:
    """The reference over CHECK_LLE_TIME and LONG_LLE_TIME, MuJoCo at each SPOT_DTS, at one point."""
    params = car_params(bump_stiffness=stiffness, clearance=clearance)
    out = {"speed": speed, "clearance": clearance, "stiffness": stiffness}
    ref = speed_sweep("reference", [speed], params=params, periods=16, lle_time=CHECK_LLE_TIME)
    long = speed_sweep("reference", [speed], params=params, periods=16, lle_time=LONG_LLE_TIME)
    out["reference"] = {
        "lle": float(ref.lle[0]),
        "lle_long": float(long.lle[0]),
        "period": int(detect_period(ref.points[0], tol=PERIOD_TOL)),
        "period1_spread": float(np.abs(np.diff(ref.points[0], axis=0)).max()),  # m, m/s
    }
    for dt in SPOT_DTS:
        mj = speed_sweep("mujoco", [speed], params=params, dt=dt, periods=16, lle_time=CHECK_LLE_TIME)
        out[f"mujoco dt={dt:g}"] = {
            "lle": float(mj.lle[0]),
            "period": int(detect_period(mj.points[0], tol=1e-6)),
            "section_error": float(np.abs(mj.points[0, -1] - ref.points[0, -1]).max()),
        }
    return out


def scaling_check(stiffness: float, clearance: float, speed: float) -> dict:
    """Doubling a and the clearance doubles the motion: same LLE, section points x 2."""
    runs = [
        speed_sweep(
            "reference",
            [speed],
            params=car_params(bump_stiffness=stiffness, clearance=f * clearance, a=f * 0.01),
            periods=4,
            lle_time=LLE_TIME,
        )
        for f in (1.0, 2.0)
    ]
    return {
        "speed": speed,
        "clearance": clearance,
        "lle": [float(r.lle[0]) for r in runs],
        "section_ratio_error": float(np.abs(runs[1].points[0, -1] / runs[0].points[0, -1] - 2).max()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse grid, to try the script")
    parser.add_argument("--out-dir", type=Path, default=OUT, help=f"output folder (default {OUT})")
    parser.add_argument(
        "--reuse", action="store_true", help="keep the parts already in OUT/bump_stop_study.json, do the rest"
    )
    args = parser.parse_args()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    a = car_params()["a"]
    cache = args.out_dir / "bump_stop_study.json"
    study = json.loads(cache.read_text()) if args.reuse and cache.is_file() else {}
    if "maps" not in study:
        study = compute_maps(args.quick, a)
        study["map_wall_time"] = time.perf_counter() - start
    speeds = np.array(study["speeds"])
    if "spots" not in study:
        t = time.perf_counter()
        study["spots"] = find_spots(study, speeds)
        study["spot_wall_time"] = time.perf_counter() - t
    if "scaling" not in study:
        study["scaling"] = scaling_check(*SCALING_POINT)
    cache.write_text(json.dumps(study, indent=1))
    best = max(study["spots"], key=lambda s: s["reference"]["lle"])
    if "zoom" not in study and not args.quick:
        t = time.perf_counter()
        study["zoom"] = zoom_map(best, study["points"])
        study["zoom_wall_time"] = time.perf_counter() - t
        cache.write_text(json.dumps(study, indent=1))
    if "sections" not in study:
        study["sections"] = [
            section_points(best_of(study["spots"], m["stiffness"])) for m in study["maps"].values()
        ]
        cache.write_text(json.dumps(study, indent=1))

    notes = (
        f"; ? = no period <= {study['points'] // 2} in {study['points']} points;"
        f" LLE over {LLE_TIME:g}-{2 * LLE_TIME:g} s (second half)"
    )
    maps = dict(study["maps"])
    if "zoom" in study:
        maps["zoom"] = study["zoom"]
    for name, m in maps.items():
        mine = [[s["speed"], s["clearance"] / a] for s in study["spots"] if s["stiffness"] == m["stiffness"]]
        plot_bump_stop_map(
            args.out_dir / f"bump_stop_map_{name}.png",
            np.array(m.get("speeds", speeds)),
            np.array(m["clearances"]) / a,
            np.array(m["lle"]),
            params=car_params(bump_stiffness=m["stiffness"], clearance=0.0),
            value_label=f"clearance / a (a = {a:g} m)",
            notes=notes,
            orbit_period=np.array(m["period"]),
            spots=None if name == "zoom" else np.array(mine).reshape(-1, 2),
        )
    plot_section_points(args.out_dir / "bump_stop_sections.png", study["sections"])
    cache.write_text(json.dumps(study, indent=1))
    print(f"done in {time.perf_counter() - start:.0f} s -> {args.out_dir}")


def best_of(spots: list[dict], stiffness: float) -> dict:
    """The spot with the highest reference LLE at this stiffness."""
    return max((s for s in spots if s["stiffness"] == stiffness), key=lambda s: s["reference"]["lle"])


def find_spots(study: dict, speeds: np.ndarray) -> list[dict]:
    """Spot checks at the SPOTS_PER_MAP highest LLE of each map, SPOT_SPACING m/s apart."""
    spots = []
    for m in study["maps"].values():
        lle = np.nan_to_num(np.array(m["lle"]), nan=-np.inf)
        chosen: list[tuple[int, int]] = []
        for flat in np.argsort(lle, axis=None)[::-1]:
            i, j = np.unravel_index(flat, lle.shape)
            if all(abs(speeds[j] - speeds[jj]) >= SPOT_SPACING for _, jj in chosen):
                chosen.append((i, j))
            if len(chosen) == SPOTS_PER_MAP:
                break
        for i, j in chosen:
            spots.append(spot_check(m["stiffness"], m["clearances"][i], float(speeds[j])))
            print(f"spot {spots[-1]}", flush=True)
    return spots


def zoom_map(spot: dict, periods: int) -> dict:
    """A finer map (+-2 m/s, +-1 mm, steps 0.25) around the most chaotic spot."""
    speeds = spot["speed"] + np.arange(-2.0, 2.01, 0.25)
    clearances = np.clip(spot["clearance"] + np.arange(-1.0, 1.01, 0.25) * 1e-3, 0.0, None)
    with ProcessPoolExecutor(max_workers=2) as pool:
        n = len(clearances)
        rows = list(pool.map(row, [spot["stiffness"]] * n, clearances, [speeds] * n, [periods] * n))
    return {
        "stiffness": spot["stiffness"],
        "speeds": speeds.tolist(),
        "clearances": clearances.tolist(),
        **{key: [r[key] for r in rows] for key in rows[0]},
    }


def section_points(spot: dict, *, transient: float = 100.0, count: int = 400) -> dict:
    """``count`` section points (z2, z2') of the reference after ``transient`` s at a spot."""
    params = car_params(bump_stiffness=spot["stiffness"], clearance=spot["clearance"])
    omega = speed_to_omega(np.array([spot["speed"]]), params["L"])
    sec = stroboscopic(
        ReferenceEngine(ImpactOscillator(load_system(SYSTEM), params), omega),
        np.zeros(4),
        transient=transient,
        periods=count,
    )
    return {
        **{k: spot[k] for k in ("speed", "clearance", "stiffness")},
        "lle": spot["reference"]["lle_long"],
        "transient": transient,
        "z2": sec.points[0, :, 2].tolist(),
        "v2": sec.points[0, :, 3].tolist(),
    }


def plot_section_points(path: Path, sections: list[dict]) -> Path:
    """The Poincaré sections (z2, z2') of the least stable spot of each map, side by side."""
    fig = Figure(figsize=(5.0 * len(sections), 4.4), layout="constrained")
    for ax, sec in zip(np.atleast_1d(fig.subplots(1, len(sections))), sections, strict=True):
        ax.plot(np.array(sec["z2"]) * 1e3, sec["v2"], ".", ms=2.5)
        ax.set_title(
            f"v = {sec['speed']:g} m/s, clearance = {sec['clearance'] * 1e3:g} mm,"
            f" k = {sec['stiffness']:.3g} N/m\n"
            f"LLE = {sec['lle']:+.3f} 1/s (reference, 120-240 s)",
            fontsize=9,
        )
        ax.set_xlabel("z2 at the section (mm)")
        ax.set_ylabel("z2' at the section (m/s)")
        ax.text(
            0.02,
            0.02,
            f"reference (exact); {len(sec['z2'])} points after {sec['transient']:g} s; a = 0.01 m, L = 5 m",
            transform=ax.transAxes,
            fontsize=7,
        )
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=150)
    return path


def compute_maps(quick: bool, a: float) -> dict:
    """The LLE maps (reference engine, two worker processes), as a JSON-ready dict."""
    if quick:
        speeds, grids, periods = np.arange(4.0, 40.1, 6.0), {"soft": np.array([0.0, 5e-3])}, 8
    else:
        speeds, periods = np.arange(2.0, 40.1, 1.0), 16
        grids = {"soft": np.arange(0, 12.1, 1.0) * 1e-3, "stiff": np.arange(0, 12.1, 2.0) * 1e-3}
    start = time.perf_counter()
    study: dict = {
        "road": {"a": a, "L": car_params()["L"]},
        "speeds": speeds.tolist(),
        "lle_time": LLE_TIME,
        "period_tol": PERIOD_TOL,
        "points": periods,
        "maps": {},
    }
    with ProcessPoolExecutor(max_workers=2) as pool:
        for name, clearances in grids.items():
            k = STIFFNESS[name]
            rows = list(
                pool.map(
                    row,
                    [k] * len(clearances),
                    clearances,
                    [speeds] * len(clearances),
                    [periods] * len(clearances),
                )
            )
            study["maps"][name] = {
                "stiffness": k,
                "clearances": clearances.tolist(),
                **{key: [r[key] for r in rows] for key in rows[0]},
            }
            print(f"{name} map: {time.perf_counter() - start:.0f} s", flush=True)
    return study


if __name__ == "__main__":
    main()
