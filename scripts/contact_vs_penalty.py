"""Contact vs penalty: writes docs/contact-vs-penalty.md, its figures and the numbers it quotes.

Stages, each cached in --cache (default runs/contact-vs-penalty/, git-ignored) so
that an interrupted run continues and the report can be regenerated alone:

  compare      all variants at omega = 1.3, 3.64, 4.64, 6 (``vibro compare``), its CSV and figures
  single       the single-impact experiment: every variant, direct-format damping, Euler's dt
  convergence  one-period section-map error against dt per integrator, omega = 1.3 and 6
  lle          the LLE against dt (Euler, contact) at periodic and chaotic omegas
  stiffness    c3 = 100, 1000, 10000 x c1 in both engines at the four omegas
  sweeps       bifurcation diagrams omega = 0.5:7:0.02 with LLE: the reference (offset, literal,
               c3 = 100 and 10000 c1) and MuJoCo Euler at dt = 5e-4, 1e-3, 2e-3 (resumable)
  report       docs/figures/contact_vs_penalty.json and docs/contact-vs-penalty.md from the cache

    .venv/bin/python scripts/contact_vs_penalty.py [--stage NAME ...] [--cache DIR]

All stages take about an hour on 2 shared cores (sweeps 28 min, compare 20 min); `--stage report`
takes seconds once the cache is filled.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from doc_sections import write_page  # noqa: E402

from vibro.dynamics.lyapunov import benettin  # noqa: E402
from vibro.dynamics.poincare import stroboscopic  # noqa: E402
from vibro.dynamics.simulate import RunConfig, make_engine, simulate  # noqa: E402
from vibro.engines.mujoco.options import ModelOptions  # noqa: E402
from vibro.plots.compare import plot_convergence, plot_lle_dt, plot_single_impacts, plot_sweeps  # noqa: E402
from vibro.studies import contact as cv  # noqa: E402
from vibro.studies.paper import claims_report  # noqa: E402
from vibro.sweeps.classify import category, classify, windows  # noqa: E402
from vibro.sweeps.config import SweepConfig  # noqa: E402
from vibro.sweeps.result import load_sweep  # noqa: E402
from vibro.sweeps.run import run_sweep  # noqa: E402
from vibro.systems.description import Parameters  # noqa: E402
from vibro.systems.oscillator import ImpactOscillator  # noqa: E402
from vibro.systems.registry import load_system  # noqa: E402
from vibro.systems.scales import default_transient, lle_tolerance  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
FIGURES = DOCS / "figures" / "contact-vs-penalty"
SYSTEM = "vibro-impact"  # the seed's oscillator (``vibro.studies.contact.SYSTEM``)
TRANSIENT = default_transient(ImpactOscillator(load_system(SYSTEM)))  # s, the system's default: 150
CHAOS = lle_tolerance(ImpactOscillator(load_system(SYSTEM)))  # 1/s, the chaos threshold: 0.02
OMEGAS = (1.3, 3.64, 4.64, 6.0)
SWEEP_OMEGA = tuple(float(w) for w in np.round(0.5 + 0.02 * np.arange(326), 10))
SWEEP_TRANSIENT, SWEEP_PERIODS = TRANSIENT, 48
SWEEP_MIN_POINTS = 16  # periodic early stop after 16 kept points, whatever their time (as the cached sweeps)
COARSE_DTS = {"euler-2e-3": 2e-3, "euler-1e-3": 1e-3, "euler-5e-4": 5e-4}  # name -> s
CONVERGENCE_DTS = (1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6)
LLE_DTS = (2e-3, 1e-3, 5e-4, 2e-4, 1e-4, 3e-5)
LLE_OMEGAS = (1.3, 4.64, 5.36, 6.0)
LLE_TIME = 100.0  # s
FACTORS = (100.0, 1000.0, 10000.0)
DAMPING_RATIOS = (0.05, 0.1, 0.2)
SINGLE_DTS = (1e-5, 1e-4, 5e-4, 1e-3, 2e-3)
PHASES = 8  # contact entries spread over one step
D0_VARIANTS = ("contact", "std-0.005-1")
D0S = (1e-9, 1e-7, 1e-5)  # m, Benettin's initial separation
SEED_CHAOS = (3.644, 7.0)  # rad/s: the seed's "chaotic from 3.644 to 7"


def seed_params(stiffness_factor: float | None = None) -> Parameters:
    """The seed oscillator's parameters, with c3 = stiffness_factor * c1 if given."""
    params = cv.paper_params()
    return params if stiffness_factor is None else params.replace(stiffness_factor=stiffness_factor)


def obstacle_stiffness(params: Parameters) -> float:
    """c3, N/m: the obstacle's stiffness for ``params``."""
    return ImpactOscillator(load_system(SYSTEM), params).stops[0].stiffness


def stage_compare(cache: Path) -> None:
    """Every variant at OMEGAS: compare.csv, the figures, the rrd-free outputs of ``vibro compare``."""
    from vibro.plots.compare import write_comparison

    chosen = {n: v for n, v in cv.variants().items() if n != "reference"}
    rows, runs = cv.compare(OMEGAS, chosen, on_run=lambda r: print(f"  {r.omega:g} {r.variant}", flush=True))
    write_comparison(rows, runs, FIGURES, chosen, seed_params())
    cv.write_csv(rows, cache / "compare.csv")
    (cache / "reference_lle.json").write_text(
        json.dumps({f"{w:g}": by["reference"].lle for w, by in runs.items()})
    )


def stage_single(cache: Path) -> None:
    """Single impacts: each variant, the tuned contact with damping, Euler's restitution against dt."""
    params = seed_params()
    out: dict = {"contact_time_ms": 1e3 * cv.contact_time(params), "variants": {}, "damped": [], "dt": []}
    shots = {}
    for name, v in cv.variants().items():
        shots[name] = shot = cv.single_impact(v)
        out["variants"][name] = _impact_dict(shot[0])
    omega_c = math.sqrt(obstacle_stiffness(params) / params["m2"])
    for zeta in DAMPING_RATIOS:
        v = cv.Variant(name="damped", model=ModelOptions(timestep=1e-5, contact_damping=2 * zeta * omega_c))
        hit = cv.single_impact(v)[0]
        kelvin_voigt, no_tension = cv.damped_restitution(zeta)
        restitution = float(hit.restitution[0])
        out["damped"].append(
            dict(zeta=zeta, restitution=restitution, kelvin_voigt=kelvin_voigt, no_tension=no_tension)
        )
    for dt in SINGLE_DTS:  # Euler's restitution depends on where the contact falls in the step grid
        v = cv.Variant(name="contact", model=ModelOptions(timestep=dt))
        shifts = [cv.single_impact(v, gap=0.005 + k * dt / PHASES)[0].restitution[0] for k in range(PHASES)]
        out["dt"].append({"dt": dt, "mean": np.mean(shifts), "min": np.min(shifts), "max": np.max(shifts)})
    (cache / "single.json").write_text(json.dumps(out, indent=1))
    cv.write_single_impacts(shots, FIGURES / "single_impact.csv")  # as ``vibro compare --out`` does
    plot_single_impacts(shots, FIGURES / "single_impact.png", speed=1.0, B=params["B"])


def _impact_dict(hit: cv.Impacts) -> dict:
    if not len(hit):
        return {}
    return {
        "restitution": float(hit.restitution[0]),
        "duration_ms": 1e3 * float(hit.duration[0]),
        "peak_force_kN": 1e-3 * float(hit.peak_force[0]),
        "penetration_mm": 1e3 * float(hit.penetration[0]),
    }


def stage_convergence(cache: Path) -> None:
    """Section-map error against dt for Euler, implicitfast, RK4 (held and midpoint forcing)."""
    integrators = {
        "Euler": ("Euler", 0.0),
        "implicitfast": ("implicitfast", 0.0),
        "RK4 (ctrl held)": ("RK4", 0.0),
        "RK4 (ctrl at midpoint)": ("RK4", 0.5),
    }
    out = {}
    for omega in (1.3, 6.0):
        point, q0 = cv.section_point(omega)
        curves = {}
        for label, (integrator, phase) in integrators.items():
            errors = []
            for dt in CONVERGENCE_DTS:
                start = time.perf_counter()
                model = ModelOptions(timestep=dt, integrator=integrator)
                errors.append(cv.section_map_error(omega, point, q0, model=model, ctrl_phase=phase))
                print(
                    f"  {omega:g} {label} {dt:g}: {errors[-1]:.3e} ({time.perf_counter() - start:.1f} s)",
                    flush=True,
                )
            floor = 1e-12  # rounding of one period's 1e4..1e6 steps
            curves[label] = {
                "dt": CONVERGENCE_DTS,
                "error": errors,
                "order": cv.order(CONVERGENCE_DTS, errors, floor=floor),
            }
        out[f"omega = {omega:g} rad/s"] = curves
    (cache / "convergence.json").write_text(json.dumps(out, indent=1))


def stage_lle(cache: Path) -> None:
    """LLE (Benettin) against dt, Euler with the tuned contact, and the reference (tangent)."""
    out = {}
    for omega in LLE_OMEGAS:
        base = dict(omega=omega, transient=TRANSIENT, periods=1, lyapunov_time=LLE_TIME)
        ref = simulate(RunConfig(engine="reference", **base)).lle
        lles = []
        for dt in LLE_DTS:
            run = simulate(RunConfig(model=ModelOptions(timestep=dt), **base))
            lles.append(math.nan if run.failed else run.lle)
            print(f"  LLE {omega:g} dt={dt:g}: {lles[-1]:+.4f} (reference {ref:+.4f})", flush=True)
        out[f"omega = {omega:g}"] = {"dt": LLE_DTS, "lle": lles, "reference": ref}
    (cache / "lle.json").write_text(json.dumps(out, indent=1))


def stage_d0(cache: Path) -> None:
    """Is a standard-solref variant's positive LLE solver noise? Benettin with d0 = 1e-9 ... 1e-5 m."""
    out = {}
    for name in D0_VARIANTS:
        config = cv.variants()[name].config(6.0, seed_params())
        engine = make_engine(config, np.array([6.0]))
        sec = stroboscopic(engine, np.zeros(4), transient=TRANSIENT, periods=40)
        lles = [float(benettin(engine, sec.points[:, -1], sec.q0 + 4 * 40, 100, d0=d0).lle[0]) for d0 in D0S]
        spread = float(np.ptp(sec.points[0, :, 2]))
        out[name] = {"d0": D0S, "lle": lles, "section_x2_spread_m": spread}
        print(f"  d0 {name}: {lles}, section spread {spread:.2e} m", flush=True)
    (cache / "d0.json").write_text(json.dumps(out, indent=1))


def stage_stiffness(cache: Path) -> None:
    """Both engines at c3 = FACTORS x c1 and the four omegas (no LLE difference needed: both have LLE)."""
    rows = []
    for factor in FACTORS:
        params = seed_params(factor)
        chosen = {"contact": cv.variants()["contact"], "reference": cv.variants()["reference"]}
        got, _ = cv.compare(OMEGAS, chosen, params=params, periods=5)
        rows += [dict(r.to_dict(), stiffness_factor=factor) for r in got]
        print(f"  stiffness {factor:g} done", flush=True)
    (cache / "stiffness.json").write_text(json.dumps(rows, indent=1))


def sweep_configs() -> dict[str, SweepConfig]:
    """The bifurcation sweeps of the study, by name."""

    def config(engine="reference", dt=1e-4, factor=1000.0, force="offset") -> SweepConfig:
        run = RunConfig(
            engine=engine,
            params=seed_params(factor),
            model=ModelOptions(timestep=dt),
            coarse_dt=None,
            obstacle_force=force,
            transient=SWEEP_TRANSIENT,
            periods=SWEEP_PERIODS,
        )
        return SweepConfig(
            run=run, omega=SWEEP_OMEGA, lyapunov=True, min_points=SWEEP_MIN_POINTS, min_time=0.0
        )

    out = {
        "reference": config(),
        "reference-literal": config(force="literal"),
        "reference-k100": config(factor=100.0),
        "reference-k10000": config(factor=10000.0),
    }
    out.update({name: config("mujoco", dt) for name, dt in COARSE_DTS.items()})
    return out


def stage_sweeps(cache: Path) -> None:
    for name, config in sweep_configs().items():
        path = cache / f"sweep-{name}.npz"
        if path.exists() and not (load_sweep(path).status == "pending").any():
            print(f"  sweep {name}: cached in {path} (delete it to recompute)", flush=True)
            continue
        start = time.perf_counter()
        run_sweep(config, out=path, resume=path.exists(), progress=False)
        print(f"  sweep {name}: {time.perf_counter() - start:.0f} s", flush=True)


def stage_report(cache: Path) -> None:
    numbers = collect(cache)
    (DOCS / "figures" / "contact_vs_penalty.json").write_text(json.dumps(numbers, indent=1))
    write_page(DOCS / "contact-vs-penalty.md", render(numbers))  # keeps section 8
    print(f"wrote {DOCS / 'contact-vs-penalty.md'}")


def collect(cache: Path) -> dict:
    """Every number the report quotes, from the cache; draws the sweep, convergence and LLE figures."""
    numbers: dict = {}
    numbers["compare"] = [r.to_dict() for r in cv.read_csv(cache / "compare.csv")]
    numbers["single"] = json.loads((cache / "single.json").read_text())
    conv = json.loads((cache / "convergence.json").read_text())
    plot_convergence(conv, FIGURES / "convergence.png")
    numbers["convergence"] = conv
    lle = json.loads((cache / "lle.json").read_text())
    plot_lle_dt(lle, FIGURES / "lle_vs_dt.png")
    numbers["lle"] = lle
    numbers["stiffness"] = json.loads((cache / "stiffness.json").read_text())
    numbers["d0"] = json.loads((cache / "d0.json").read_text())
    sweeps = {name: load_sweep(cache / f"sweep-{name}.npz") for name in sweep_configs()}
    plot_sweeps(
        {k: v for k, v in sweeps.items() if not k.startswith("reference-")}, FIGURES / "sweeps_dt.png"
    )
    plot_sweeps(
        {k: v for k, v in sweeps.items() if k.startswith("reference")}, FIGURES / "sweeps_reference.png"
    )
    ref = sweeps["reference"]
    claims = {"reference": ref, **{f"Euler dt = {dt:g} s": sweeps[name] for name, dt in COARSE_DTS.items()}}
    numbers["claims"] = claims_report(claims)
    numbers["sweeps"] = {}
    for name, sw in sweeps.items():
        cats = category(classify(sw))
        agree = cv.agreement(name, sw, ref)
        beyond = sw.omega > SEED_CHAOS[0]
        numbers["sweeps"][name] = {
            "same_category": agree.same,
            "spurious_chaos": agree.spurious_chaos.round(2).tolist(),
            "lost_chaos": agree.lost_chaos.round(2).tolist(),
            "chaotic": agree.chaotic,
            "failed": agree.failed,
            "chaotic_beyond_3644": int((cats[beyond] == "chaotic").sum()),
            "points_beyond_3644": int(beyond.sum()),
            "chaotic_windows": [[w.start, w.stop] for w in windows(sw.omega, cats) if w.label == "chaotic"],
            "lle_at": {f"{w:g}": float(sw.lle[np.argmin(np.abs(sw.omega - w))]) for w in OMEGAS},
            "wall_time_s": sw.wall_time,
        }
    return numbers


STAGES = {
    "compare": stage_compare,
    "single": stage_single,
    "convergence": stage_convergence,
    "lle": stage_lle,
    "stiffness": stage_stiffness,
    "d0": stage_d0,
    "sweeps": stage_sweeps,
    "report": stage_report,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stage", action="append", choices=list(STAGES), help="default: all, in order")
    parser.add_argument("--cache", type=Path, default=ROOT / "runs" / "contact-vs-penalty")
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    FIGURES.mkdir(parents=True, exist_ok=True)
    for name in args.stage or list(STAGES):
        start = time.perf_counter()
        print(f"stage {name}", flush=True)
        STAGES[name](args.cache)
        print(f"stage {name}: {time.perf_counter() - start:.0f} s", flush=True)


# -- the report ---------------------------------------------------------------------------
def _rows(numbers: dict, omega: float) -> list[cv.Row]:
    return [cv.Row(**r) for r in numbers["compare"] if math.isclose(r["omega"], omega)]


def _row(numbers: dict, omega: float, variant: str) -> dict:
    return next(r for r in numbers["compare"] if math.isclose(r["omega"], omega) and r["variant"] == variant)


def _num(value: float, fmt: str) -> str:
    return format(value, fmt) if math.isfinite(value) else "-"


def _fmt_windows(ws) -> str:
    return ", ".join(f"{a:.2f}" if a == b else f"{a:.2f}-{b:.2f}" for a, b in ws) or "none"


def _fig(name: str, caption: str) -> str:
    return f"![{caption}](figures/contact-vs-penalty/{name})\n\n*{caption}*\n"


def render(numbers: dict) -> str:
    """docs/contact-vs-penalty.md from the collected numbers."""
    single, sweeps, conv = numbers["single"], numbers["sweeps"], numbers["convergence"]
    lines = [
        "# Contact vs penalty: MuJoCo's contact, its defaults, the integrators, and the seed's chaos",
        "",
        "Generated by `scripts/contact_vs_penalty.py` (all numbers: `docs/figures/contact_vs_penalty.json`;",
        "regenerate the text alone with `--stage report`). The system is the seed's 2-DOF vibro-impact",
        "oscillator with the paper's parameters (c3 = 1000 c1 = 2.42e7 N/m unless stated); the reference",
        "is the exact piecewise-linear solution of the penalty-spring ODE (`vibro.engines.reference`).",
        "Every run starts at rest at t = 0.",
        "",
        "## Variants",
        "",
        "| name | what |",
        "|---|---|",
        "| reference | exact solution, obstacle force c3 (x2 - B) |",
        "| contact | geom contact, direct solref (-c3/m2, 0), impedance at mjMINIMP: tuned to be the penalty "
        "spring; Euler, dt = 1e-4 s |",
        "| limit | one-sided slider limit with the same solref/solimp |",
        "| spring | dead-band tendon spring c3 (x2 - B): the penalty law itself, integrated by MuJoCo |",
        "| contact-implicitfast, contact-RK4 | contact with the other integrators (RK4 with ctrl held over "
        "the step, as `MujocoEngine` steps at dt) |",
        "| mujoco-default | geom contact with MuJoCo's default solref (0.02, 1) and solimp "
        "(0.9, 0.95, 0.001, 0.5, 2) |",
        "| std-T-Z | standard-format solref (timeconst T s, dampratio Z) with the default solimp: "
        "what a user writes to stiffen the default |",
        "",
        "## 1. One impact",
        "",
        "m2 alone (c2 = 1e-9 N/m, no forcing) hits the wall at 1 m/s. Restitution = -v_out / v_in from the "
        "free-flight velocities (exact at any dt); entry and exit by cubic Hermite interpolation of "
        "(x2, x2') between samples; the penalty spring's contact time is "
        f"pi sqrt(m2 / c3) = {single['contact_time_ms']:.4f} ms.",
        "",
        "| variant | restitution | contact ms | peak force kN | penetration mm |",
        "|---|---|---|---|---|",
    ]
    for name, v in single["variants"].items():
        lines.append(
            f"| {name} | {v['restitution']:.5f} | {v['duration_ms']:.3f} | {v['peak_force_kN']:.2f} | "
            f"{v['penetration_mm']:.3f} |"
        )
    lines += [
        "",
        _fig(
            "single_impact.png", "One impact at 1 m/s: penetration and force against time (symlog time axis)"
        ),
        "A direct-format damping b (solref (-c3/m2, -b), zeta = b / (2 sqrt(c3/m2)), Euler at dt = 1e-5 s) "
        "against the analytic restitution: Kelvin-Voigt exp(-zeta pi / sqrt(1 - zeta^2)) assumes the "
        "contact pulls until r = 0; MuJoCo's contact force is >= 0, so it ends when its force does "
        "(no-tension value, `vibro.studies.contact.damped_restitution`).",
        "",
        "| zeta | MuJoCo | no-tension analytic | Kelvin-Voigt |",
        "|---|---|---|---|",
    ]
    for d in single["damped"]:
        lines.append(
            f"| {d['zeta']:g} | {d['restitution']:.5f} | {d['no_tension']:.5f} | {d['kelvin_voigt']:.5f} |"
        )
    lines += [
        "",
        f"Euler's restitution (contact) against dt, over {PHASES} contact entries spread across one step:",
        "",
        "| dt s | mean | min | max |",
        "|---|---|---|---|",
    ]
    for d in single["dt"]:
        lines.append(f"| {d['dt']:g} | {d['mean']:.4f} | {d['min']:.4f} | {d['max']:.4f} |")
    lines += [
        "",
        "## 2. The driven orbit at omega = 1.3, 3.64, 4.64, 6 rad/s",
        "",
        "`vibro compare --omega 1.3,3.64,4.64,6 --out-dir docs/figures/contact-vs-penalty`: transient 150 s, "
        "5 kept periods sampled at every step (the reference every 2e-4 s), LLE over 100 s (Benettin for "
        "MuJoCo, tangent for the reference). Columns: detected period (0: none), LLE and its difference "
        "from the reference (1/s), largest |x2 - x2_ref| over the kept section points (m; for a chaotic "
        "orbit this is the attractor's size, by design), impacts per period, mean restitution, mean "
        "contact time, largest peak force and penetration, the energy the contact law and the integrator "
        "create in the worst period relative to the forcing work (dE/W: dE - (W - D) over W), wall time.",
        "",
    ]
    for omega in OMEGAS:
        lines += [
            f"### omega = {omega:g} rad/s",
            "",
            cv.format_table(_rows(numbers, omega), markdown=True),
            "",
        ]
        lines.append(
            _fig(f"compare_omega{omega:g}.png", f"omega = {omega:g}: attractors and the first kept impact")
        )
    lines += [
        "## 3. Convergence: the section map against dt",
        "",
        "One forcing period of MuJoCo (tuned contact) from the reference's section point p after 150 s "
        "(on the period-1 orbit) against the exact image P(p): the integrator's error alone (max over "
        "x1, x1', x2, x2' in m and m/s). Order: least-squares slope over errors above 1e-12. Euler and "
        "implicitfast give the same numbers (their curves overlap). At omega = 1.3 the orbit stays clear "
        "of the wall; at 6 it hits it twice a period, and the error then depends on where each contact "
        "falls in the step grid.",
        "",
        "| omega | " + " | ".join(next(iter(conv.values()))) + " |",
        "|---|" + "---|" * len(next(iter(conv.values()))),
    ]
    for title, curves in conv.items():
        lines.append(f"| {title} | " + " | ".join(f"{c['order']:.2f}" for c in curves.values()) + " |")
    lines += ["", _fig("convergence.png", "Section-map error against dt")]
    lines += [
        "## 4. LLE against dt",
        "",
        "Euler, tuned contact, transient 150 s, LLE over 100 s; the reference's LLE (tangent) in the "
        "last column.",
        "",
        "| omega | " + " | ".join(f"dt={d:g}" for d in LLE_DTS) + " | reference |",
        "|---|" + "---|" * (len(LLE_DTS) + 1),
    ]
    for title, c in numbers["lle"].items():
        cells = " | ".join(f"{v:+.3f}" if v is not None and math.isfinite(v) else "failed" for v in c["lle"])
        lines.append(f"| {title.split('= ')[1]} | {cells} | {c['reference']:+.3f} |")
    lines += ["", _fig("lle_vs_dt.png", "LLE against dt")]
    lines += [
        "## 5. Bifurcation diagrams at coarse dt: does the step make the chaos?",
        "",
        f"omega = 0.5:7:0.02 (326 values), transient {SWEEP_TRANSIENT:g} s, at most {SWEEP_PERIODS} kept "
        "periods (periodic early stop), LLE by Benettin in the same batch; classification by "
        f"`vibro.sweeps.classify.classify` (period to 1e-6, LLE threshold {CHAOS:g} 1/s). "
        "MuJoCo: tuned contact, Euler, no impact-refined stepping.",
        "",
        "| sweep | same category as reference | chaotic | chaotic, reference periodic | periodic, reference "
        "chaotic | chaotic beyond 3.644 | wall s |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, s in sweeps.items():
        lines.append(
            f"| {name} | {100 * s['same_category']:.1f} % | {s['chaotic']} | {len(s['spurious_chaos'])} | "
            f"{len(s['lost_chaos'])} | {s['chaotic_beyond_3644']} of {s['points_beyond_3644']} | "
            f"{s['wall_time_s']:.0f} |"
        )
    lines += ["", "Chaotic windows (rad/s):", ""]
    for name, s in sweeps.items():
        lines.append(f"- {name}: {_fmt_windows(s['chaotic_windows'])}")
    lines += [
        "",
        _fig("sweeps_dt.png", "Reference and Euler at coarse dt: x2 at the section (red: chaotic) and LLE"),
        "## 6. Sensitivity: contact stiffness and the obstacle force form",
        "",
        "Both engines at c3 = 100, 1000, 10000 x c1 (MuJoCo: tuned contact, Euler, dt = 1e-4 s), "
        "at the four frequencies:",
        "",
        "| c3 / c1 | omega | reference period | reference LLE | contact period | contact LLE | "
        "|dx2| m | contact ms (ref) | peak kN (ref) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    stiff = numbers["stiffness"]
    for factor in FACTORS:
        for omega in OMEGAS:
            pick = {r["variant"]: r for r in stiff if r["stiffness_factor"] == factor and r["omega"] == omega}
            ref, mj = pick["reference"], pick["contact"]
            lines.append(
                f"| {factor:g} | {omega:g} | {ref['period']} | {ref['lle']:+.3f} | {mj['period']} | "
                f"{mj['lle']:+.3f} | {mj['section_err_x2_m']:.1e} | {_num(ref['duration_mean_ms'], '.2f')} | "
                f"{_num(ref['peak_force_max_kN'], '.1f')} |"
            )
    lines += [
        "",
        "The reference's whole diagram at c3 = 100 and 10000 x c1, and with the literal force c3 x2 "
        "(agreement with the offset form at 1000 c1 in the table of section 5):",
        "",
        _fig("sweeps_reference.png", "Reference: offset form at 1000, 100, 10000 x c1, and the literal form"),
    ]
    lines += ["## 7. The seed's claims", "", numbers["claims"].split("\n", 2)[2].replace("## ", "### ")]
    lines += _answers(numbers)
    return "\n".join(lines) + "\n"


def _answers(numbers: dict) -> list[str]:
    """The closing note: the three questions answered with the numbers above."""
    single, sweeps, conv, d0 = numbers["single"], numbers["sweeps"], numbers["convergence"], numbers["d0"]
    var, ref_single = single["variants"], single["variants"]["reference"]
    tuned = var["contact"]
    dt_rows = {d["dt"]: d for d in single["dt"]}
    orders = {title: {k: c["order"] for k, c in curves.items()} for title, curves in conv.items()}
    c364, c6 = _row(numbers, 3.64, "contact"), _row(numbers, 6.0, "contact")
    d364, d6 = _row(numbers, 3.64, "mujoco-default"), _row(numbers, 6.0, "mujoco-default")
    r6 = _row(numbers, 6.0, "spring")
    std = [r for r in numbers["compare"] if r["variant"].startswith("std-") and r["omega"] > 3]
    std_chaotic = [r for r in std if r["period"] == 0 and r["lle"] > CHAOS]
    ref, coarse = sweeps["reference"], {k: v for k, v in sweeps.items() if k.startswith("euler-")}
    lle6 = numbers["lle"]["omega = 6"]
    first_chaotic_dt = [
        d for d, v in zip(lle6["dt"], lle6["lle"], strict=True) if v is not None and v > CHAOS
    ]
    ref_forms = {k: v for k, v in sweeps.items() if k.startswith("reference-")}
    d0_std = d0["std-0.005-1"]
    o13, o6 = orders["omega = 1.3 rad/s"], orders["omega = 6 rad/s"]
    lines = [
        "## Answers",
        "",
        "**When is MuJoCo's contact a faithful penalty spring?** When it is tuned to be one: direct-format "
        "solref (-c3/m2, 0) at minimal impedance (solimp 1e-4, on both geoms, `diagexact`), and a step "
        "that resolves the 4.5 ms contact.",
        f"- One impact at dt = 1e-4 s: restitution {tuned['restitution']:.5f}, contact "
        f"{tuned['duration_ms']:.3f} ms (exact {single['contact_time_ms']:.3f}), penetration "
        f"{tuned['penetration_mm']:.4f} mm (exact {ref_single['penetration_mm']:.4f}); `contact`, "
        "`limit` and `spring` give the same digits: the contact law *is* the penalty spring, and "
        "what is left is Euler's error.",
        f"- On the driven orbit the periodic cases agree with the reference to "
        f"{c364['section_err_x2_m']:.1e} m (omega = 3.64) and {c6['section_err_x2_m']:.1e} m (omega = 6) "
        f"at the section, with the same period, impacts per period, contact time and peak force "
        f"({c6['peak_force_max_kN']:.2f} kN against the spring variant's {r6['peak_force_max_kN']:.2f}); "
        "at the chaotic omega = 4.64 every faithful variant is chaotic too, with LLEs that differ by the "
        "spread of a 100 s average (the contact's own LLE is "
        f"{_row(numbers, 4.64, 'contact')['lle']:+.3f} over one 100 s window and "
        f"{numbers['lle']['omega = 4.64']['lle'][LLE_DTS.index(1e-4)]:+.3f} over one four periods earlier; "
        f"the reference's {numbers['lle']['omega = 4.64']['reference']:+.3f}). The periodic LLEs agree to "
        f"{max(abs(_row(numbers, w, 'contact')['lle_diff']) for w in (1.3, 3.64, 6.0)):.3f} 1/s (Benettin "
        "from an unaligned direction over 100 s). The energy the tuned contact and Euler create is "
        f"{_row(numbers, 6.0, 'contact')['energy_residual_rel']:+.1e} of the forcing work per period at "
        f"omega = 6, and {_row(numbers, 1.3, 'contact')['energy_residual_rel']:+.1e} at 1.3 without any "
        "impact: the O(dt) phase error of the forcing held over the step, not the contact.",
        f"- The step matters: Euler's restitution over contact entries spread across a step is "
        f"{dt_rows[1e-4]['min']:.4f}-{dt_rows[1e-4]['max']:.4f} at dt = 1e-4, "
        f"{dt_rows[5e-4]['min']:.4f}-{dt_rows[5e-4]['max']:.4f} at 5e-4, "
        f"{dt_rows[1e-3]['min']:.3f}-{dt_rows[1e-3]['max']:.3f} at 1e-3 and "
        f"{dt_rows[2e-3]['min']:.3f}-{dt_rows[2e-3]['max']:.3f} at 2e-3 s: a coarse step turns each impact "
        "into a random kick of several per cent of its energy.",
        f"- Integrators: the section-map error is first order for Euler ({o13['Euler']:.2f} at omega = 1.3, "
        f"{o6['Euler']:.2f} at 6) and implicitfast ({o13['implicitfast']:.2f}, {o6['implicitfast']:.2f}; "
        "bit-identical to Euler here, whose joint damping MuJoCo already treats implicitly). RK4 is first "
        f"order with the forcing held over the step ({o13['RK4 (ctrl held)']:.2f}, "
        f"{o6['RK4 (ctrl held)']:.2f}) and second order with the forcing at the step's midpoint "
        f"({o13['RK4 (ctrl at midpoint)']:.2f}, {o6['RK4 (ctrl at midpoint)']:.2f}; "
        "`MujocoEngine(ctrl_phase=0.5)`); never fourth, because ctrl is constant over the step and "
        "the obstacle force has a kink at x2 = B.",
        "",
        "**What do MuJoCo's defaults do?** They replace the elastic penalty spring by a soft, critically "
        "damped, mostly hard constraint.",
        f"- One impact: restitution {var['mujoco-default']['restitution']:.3f} instead of 1, contact "
        f"{var['mujoco-default']['duration_ms']:.0f} ms instead of {single['contact_time_ms']:.1f}, "
        f"penetration {var['mujoco-default']['penetration_mm']:.1f} mm instead of "
        f"{ref_single['penetration_mm']:.2f}.",
        f"- On the orbit: at omega = 6 a different period-{d6['period']} orbit with "
        f"{d6['impacts_per_period']:.0f} impact per period instead of 2, the section point "
        f"{1e3 * d6['section_err_x2_m']:.0f} mm away, and the contact dissipating "
        f"{-100 * d6['energy_residual_rel']:.0f} % of the forcing work per period; at 3.64 the same period "
        f"but a section point {1e3 * d364['section_err_x2_m']:.1f} mm away and an LLE of {d364['lle']:+.3f} "
        f"instead of {d364['lle'] - d364['lle_diff']:+.3f} 1/s.",
        f"- Stiffening through the standard format (timeconst 2-20 ms, dampratio 0.2-1) keeps the "
        f"dissipation (restitution {min(var[k]['restitution'] for k in var if k.startswith('std-')):.2f}-"
        f"{max(var[k]['restitution'] for k in var if k.startswith('std-')):.2f}) and, with the default "
        f"solimp, makes {len(std_chaotic)} of the {len(std)} runs at omega = 3.64, 4.64, 6 chaotic "
        f"(LLE {min(r['lle'] for r in std_chaotic):+.2f} to {max(r['lle'] for r in std_chaotic):+.2f} 1/s) "
        "where the penalty system is periodic at 3.64 and 6. It is the model's chaos, not the estimator's: "
        f"at omega = 6, std-0.005-1's LLE is {d0_std['lle'][0]:+.3f}, {d0_std['lle'][1]:+.3f} and "
        f"{d0_std['lle'][2]:+.3f} 1/s for d0 = 1e-9, 1e-7 and 1e-5 m, on a narrow band of "
        f"{1e3 * d0_std['section_x2_spread_m']:.2f} mm at the section.",
        "",
        "**Which of the seed's claims survive an accurate solution?**",
        f"- The exact reference finds chaos in narrow windows only: {_fmt_windows(ref['chaotic_windows'])} "
        f"rad/s; beyond 3.644 rad/s {ref['chaotic_beyond_3644']} of {ref['points_beyond_3644']} frequencies "
        "are chaotic. *Periodic below 1.41* and *3.64 is periodic* survive; *chaos from 3.644 to 7* does not "
        "(omega = 6 is period-1 with LLE "
        f"{ref['lle_at']['6']:+.3f} 1/s), and the transition near 1.41 is to period 2, not to chaos.",
        "- A coarse fixed step makes the seed's picture: Euler on the tuned contact, chaotic beyond 3.644 "
        "at "
        + ", ".join(
            f"{s['chaotic_beyond_3644']} of {s['points_beyond_3644']} (dt = {k.split('-', 1)[1]} s)"
            for k, s in coarse.items()
        )
        + "; chaotic where the reference is periodic at "
        + ", ".join(f"{len(s['spurious_chaos'])} (dt = {k.split('-', 1)[1]})" for k, s in coarse.items())
        + " of 326 frequencies. At omega = 6 the LLE is positive for dt >= "
        + (f"{min(first_chaotic_dt):g} s" if first_chaotic_dt else "(never, in the tested range)")
        + f" (reference {lle6['reference']:+.3f}; at 1e-4 s {lle6['lle'][lle6['dt'].index(1e-4)]:+.3f}); "
        "a step can also destroy chaos: at 5e-4 s the chaotic omega = 4.64 and 5.36 give "
        + ", ".join(
            f"{numbers['lle'][f'omega = {w:g}']['lle'][LLE_DTS.index(5e-4)]:+.3f}" for w in (4.64, 5.36)
        )
        + " 1/s. The step that is safe is the one that resolves the contact with some 45 steps: at "
        "dt = 1e-4 s the faithful variants reproduce the reference's periods and LLE signs.",
        "- Neither the contact stiffness nor the force form moves the conclusion: the reference at c3 = 100, "
        "10000 x c1 and with the literal c3 x2 agrees with the offset form at "
        + ", ".join(f"{100 * s['same_category']:.0f} % ({k.split('-', 1)[1]})" for k, s in ref_forms.items())
        + " of the frequencies, its chaotic windows shift by a few 0.02 rad/s steps, and all keep "
        "omega = 6 periodic. For MuJoCo the stiffness sets the step it needs: at dt = 1e-4 s "
        + "; ".join(_stiffness_verdict(numbers["stiffness"], f) for f in FACTORS)
        + ".",
    ]
    return lines


def _stiffness_verdict(rows: list[dict], factor: float) -> str:
    """'c3 = F c1 (contact T ms, N steps): spurious chaos at ...' for the stiffness table."""
    pick = [r for r in rows if r["stiffness_factor"] == factor]
    contact_ms = 1e3 * cv.contact_time(seed_params(factor))
    spurious = [
        mj["omega"]
        for mj in pick
        if mj["variant"] == "contact" and mj["period"] == 0 and mj["lle"] > CHAOS
        for ref in pick
        if ref["variant"] == "reference" and ref["omega"] == mj["omega"] and ref["period"] > 0
    ]
    lles = ", ".join(f"{r['lle']:+.2f}" for r in pick if r["variant"] == "contact" and r["omega"] in spurious)
    verdict = (
        f"chaotic at omega = {', '.join(f'{w:g}' for w in spurious)} (LLE {lles} 1/s) where the "
        "reference is periodic"
        if spurious
        else "the same periods as the reference"
    )
    return f"c3 = {factor:g} c1 (contact {contact_ms:.1f} ms, {contact_ms / 0.1:.0f} steps): {verdict}"


if __name__ == "__main__":
    main()
