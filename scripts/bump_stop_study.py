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

from vibro.params import QuarterCarParams
from vibro.plots.quarter_car import plot_bump_stop_map, speed_sweep
from vibro.poincare import detect_period

OUT = Path(__file__).resolve().parent.parent / "docs" / "figures"
C2 = QuarterCarParams().c2
STIFFNESS = {"soft": 100 * C2, "stiff": 1000 * C2}  # N/m: 2.4e6 (10 ms contacts), 2.4e7 (3 ms)
PERIOD_TOL = 1e-7  # m, m/s: section points repeating to this are periodic
LLE_TIME = 10.0  # s, map (second half averaged: 5-10 s)
CHECK_LLE_TIME = 60.0  # s, spot checks
SPOT_DTS = (1e-4, 1e-3)  # s, MuJoCo spot-check timesteps
SPOTS_PER_MAP = 3


def row(stiffness: float, clearance: float, speeds: np.ndarray, periods: int) -> dict:
    """One clearance: LLE, orbit period and peak loads at every speed (reference engine)."""
    params = QuarterCarParams(bump_stiffness=stiffness, clearance=clearance)
    sw = speed_sweep("reference", speeds, params=params, periods=periods, lle_time=LLE_TIME)
    return {
        "lle": sw.lle.tolist(),
        "period": [detect_period(p, tol=PERIOD_TOL) for p in sw.points],
        "peak_force": sw.peak_force.tolist(),
        "tyre_unloading": sw.tyre_unloading.tolist(),
    }


def spot_check(stiffness: float, clearance: float, speed: float) -> dict:
    """The reference over CHECK_LLE_TIME and MuJoCo at each SPOT_DTS at one point."""
    params = QuarterCarParams(bump_stiffness=stiffness, clearance=clearance)
    out = {"speed": speed, "clearance": clearance, "stiffness": stiffness}
    ref = speed_sweep("reference", [speed], params=params, periods=16, lle_time=CHECK_LLE_TIME)
    out["reference"] = {
        "lle": float(ref.lle[0]),
        "period": detect_period(ref.points[0], tol=PERIOD_TOL),
        "period1_spread": float(np.abs(np.diff(ref.points[0], axis=0)).max()),  # m, m/s
    }
    for dt in SPOT_DTS:
        mj = speed_sweep("mujoco", [speed], params=params, dt=dt, periods=16, lle_time=CHECK_LLE_TIME)
        out[f"mujoco dt={dt:g}"] = {
            "lle": float(mj.lle[0]),
            "period": detect_period(mj.points[0], tol=1e-6),
            "section_error": float(np.abs(mj.points[0, -1] - ref.points[0, -1]).max()),
        }
    return out


def scaling_check(stiffness: float, clearance: float, speed: float) -> dict:
    """Doubling a and the clearance doubles the motion: same LLE, section points x 2."""
    runs = [
        speed_sweep(
            "reference",
            [speed],
            params=QuarterCarParams(bump_stiffness=stiffness, clearance=f * clearance, a=f * 0.01),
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
    parser.add_argument("--out", type=Path, default=OUT, help=f"output folder (default {OUT})")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    a = QuarterCarParams().a
    if args.quick:
        speeds, grids, periods = np.arange(4.0, 40.1, 6.0), {"soft": np.array([0.0, 5e-3])}, 8
    else:
        speeds, periods = np.arange(2.0, 40.1, 1.0), 16
        grids = {"soft": np.arange(0, 12.1, 1.0) * 1e-3, "stiff": np.arange(0, 12.1, 2.0) * 1e-3}

    study: dict = {
        "road": {"a": a, "L": QuarterCarParams().L},
        "speeds": speeds.tolist(),
        "lle_time": LLE_TIME,
        "period_tol": PERIOD_TOL,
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

    spots = []
    for m in study["maps"].values():
        lle = np.array(m["lle"])
        for flat in np.argsort(np.nan_to_num(lle, nan=-np.inf), axis=None)[::-1][:SPOTS_PER_MAP]:
            i, j = np.unravel_index(flat, lle.shape)
            spots.append(spot_check(m["stiffness"], m["clearances"][i], float(speeds[j])))
            print(f"spot {spots[-1]}", flush=True)
    study["spots"] = spots
    best = spots[0]
    study["scaling"] = scaling_check(best["stiffness"], max(best["clearance"], 2e-3), best["speed"])
    study["wall_time"] = time.perf_counter() - start

    for name, m in study["maps"].items():
        lle = np.array(m["lle"])
        mine = np.array([[s["speed"], s["clearance"] / a] for s in spots if s["stiffness"] == m["stiffness"]])
        plot_bump_stop_map(
            args.out / f"bump_stop_map_{name}.png",
            speeds,
            np.array(m["clearances"]) / a,
            lle,
            params=QuarterCarParams(bump_stiffness=m["stiffness"], clearance=0.0),
            value_label=f"clearance / a (a = {a:g} m)",
            notes=f"; LLE over {LLE_TIME:g}-{2 * LLE_TIME:g} s (second half)",
            orbit_period=np.array(m["period"]),
            spots=mine,
        )
    (args.out / "bump_stop_study.json").write_text(json.dumps(study, indent=1))
    print(f"done in {study['wall_time']:.0f} s -> {args.out}")


if __name__ == "__main__":
    main()
