"""Bifurcation points on MuJoCo's map: how far each contact model moves the exact ones.

Writes docs/figures/contact_bifurcations.json, docs/figures/contact_bifurcations.png (the shifts),
docs/figures/contact_bifurcations_fd_step.png (the differences' error against their step) and the
section "Bifurcation points on MuJoCo's map" of docs/contact-vs-penalty.md (between its markers).
Stages, each cached in --cache (default runs/contact-bifurcations/, git-ignored):

  exact    the period-1 branch on the reference by continuation, 1.3-2.44 and 2.44-7 rad/s
  steps    the FD monodromy's error against its step, at the stable period-1 orbits at 1.3,
           3.64 and 6 rad/s, on the reference and on the tuned contact at dt = 2.5e-5 and 1e-4
  locate   every smooth bifurcation of the branch located on each variant's map (resumable)
  report   the JSON, the figures and the section from the cache

    .venv/bin/python scripts/contact_bifurcations.py [--stage NAME ...] [--cache DIR]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from doc_sections import markers, write_section  # noqa: E402

from vibro.engines.mujoco.engine import MujocoEngine  # noqa: E402
from vibro.engines.mujoco.mjcf import system_stepping
from vibro.engines.reference import ReferenceEngine  # noqa: E402
from vibro.errors import VibroError  # noqa: E402
from vibro.orbits.continuation.problem import (
    TESTS,  # noqa: E402
    Family,  # noqa: E402
)
from vibro.orbits.continuation.switching import continue_orbits  # noqa: E402
from vibro.orbits.locate import ORBIT_ITER, ORBIT_TOL, locate  # noqa: E402
from vibro.orbits.shooting import FD_STEP, fd_monodromy, orbit_gaps, shoot, sorted_eigenvalues  # noqa: E402
from vibro.studies import contact as cv  # noqa: E402
from vibro.systems.oscillator import ImpactOscillator  # noqa: E402
from vibro.systems.registry import load_system  # noqa: E402
from vibro.systems.scales import state_scale  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
SYSTEM = ImpactOscillator(load_system(cv.SYSTEM))
SCALE = state_scale(SYSTEM)
STARTS = ((1.3, (1.3, 2.44)), (3.64, (2.44, 7.0)))  # (omega of the start, range) of each run
NEAR_GRAZING = 1e-3  # rad/s: a bifurcation this close to a grazing is non-smooth, and skipped
# m: an orbit that penetrates less barely touches, and the differences' copies (5.9e-5 m in x2 at the
# section) lose or gain its impact: skipped (1.4311 rad/s: 1.4e-6 m; the fold at 2.4352: 4.3e-6 m)
MIN_PENETRATION = 5e-6
FINE_DT = system_stepping(SYSTEM)[0]  # s, the system's fine step: 2.5e-5
VARIANTS = {  # name -> (variant of vibro.studies.contact, dt s)
    "contact": ("contact", FINE_DT),
    "contact-1e-4": ("contact", 1e-4),
    "mujoco-default": ("mujoco-default", FINE_DT),
    "std-0.005-1": ("std-0.005-1", FINE_DT),
}
STEP_OMEGAS = (1.3, 3.64, 6.0)
STEPS = (1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2)
ERROR_STEPS = (1e-3, 5e-3)  # the test function again with these steps: the FD part of the error bar
TOL = 1e-5  # rad/s, the bracket of each sign change
FOLD_SIDE = 0.01  # rad/s: a fold's orbits exist on the side where the exact orbit this far from it is shot
SECTION = "contact_bifurcations"  # its section of docs/contact-vs-penalty.md
BEGIN, END = markers(SECTION)


def transient_orbit(omega: float):
    """The reference's period-1 orbit at omega, shot from the state 40 periods after rest."""
    engine = ReferenceEngine(SYSTEM, [omega])
    start = engine.advance(np.zeros((1, 4)), np.ones(1, dtype=np.int64), 160).last
    return shoot(engine, start)


def stage_exact(cache: Path) -> None:
    """The reference's bifurcation points on the period-1 branch, with their orbits' peak gaps and slopes."""
    out = []
    for omega, bounds in STARTS:
        result = continue_orbits(
            Family(), transient_orbit(omega).state[0], omega, bounds=bounds, max_period=1, log=print
        )
        for _, b in result.bifurcations:
            out.append({"kind": b.kind, "omega": b.value, "state": b.state.tolist()})
    (cache / "exact.json").write_text(json.dumps(annotate(out), indent=1))


def annotate(out: list[dict]) -> list[dict]:
    """Mark the points near a grazing; give the others their orbit's peak gap (m) and test slope."""
    grazings = [b["omega"] for b in out if b["kind"] == "grazing"]
    for b in out:
        b["near_grazing"] = bool(any(abs(b["omega"] - g) < NEAR_GRAZING for g in grazings))
        if b["kind"] in ("period-doubling", "fold") and not b["near_grazing"]:
            engine = ReferenceEngine(SYSTEM, [b["omega"]])
            b["peak_gap"] = float(orbit_gaps(engine, np.array([b["state"]]), 1).peak_gap[0])
            try:
                b["side"] = _fold_side(b) if b["kind"] == "fold" else 0
                found = locate(engine, b["kind"], b["omega"], np.array(b["state"]), side=b["side"])
            except VibroError as exc:  # not located on the exact map from its own point: left out
                b["near_grazing"], b["error"] = True, str(exc)
                continue
            # a fold's MuJoCo point is measured against the exact one extrapolated alike
            b["slope"], b["located"] = found.slope, found.omega
    return out


def _fold_side(b: dict) -> int:
    """+1 where the fold's orbits exist above it, -1 below: the side where the exact orbit shot FOLD_SIDE
    from it, from the fold's section point, lands closest to that point (in units of the state scale)."""
    distance = {}
    for side in (-1, 1):
        try:
            orbit = shoot(ReferenceEngine(SYSTEM, [b["omega"] + side * FOLD_SIDE]), np.array(b["state"]))
        except VibroError:
            continue
        distance[side] = np.abs((orbit.state[0] - b["state"]) / SCALE).max()
    if not distance or min(distance.values()) > 0.5:
        raise VibroError(f"fold at {b['omega']:.9g}: no orbit near it either side")
    return min(distance, key=distance.get)


def stage_steps(cache: Path) -> None:
    """max |DP - DP_exact| (scaled by the state scale) and max |mu - mu_exact| against the step."""
    out = []
    for omega in STEP_OMEGAS:
        orbit = transient_orbit(omega)
        exact = orbit.monodromy[0]
        engines = {"reference": ReferenceEngine(SYSTEM, [omega])}
        for dt in (FINE_DT, 1e-4):
            engines[f"contact-{dt:g}"] = MujocoEngine(
                SYSTEM, [omega], options=cv.variants(dt=dt)["contact"].model
            )
        for name, engine in engines.items():
            for step in STEPS:
                _, m, _, _ = fd_monodromy(engine, orbit.state, 1, step=step)
                error = np.abs((m[0] - exact) * SCALE[None, :] / SCALE[:, None]).max()
                mu = np.abs(sorted_eigenvalues(m[0]) - orbit.multipliers[0]).max()
                out.append({"omega": omega, "engine": name, "step": step, "error": error, "mu_error": mu})
                print(f"  {omega:g} {name} {step:g}: {error:.2e} {mu:.2e}", flush=True)
        out.append({"omega": omega, "peak_gap": float(orbit.peak_gap[0]), "impacts": int(orbit.impacts[0])})
    (cache / "steps.json").write_text(json.dumps(out, indent=1))


def smooth_points(cache: Path) -> list[dict]:
    exact = json.loads((cache / "exact.json").read_text())
    return [
        b
        for b in exact
        if b["kind"] in ("period-doubling", "fold")
        and not b["near_grazing"]
        and -b["peak_gap"] > MIN_PENETRATION
    ]


def stage_locate(cache: Path) -> None:
    """Each variant's bifurcations near the exact ones, with the test function at ERROR_STEPS."""
    path = cache / "locate.json"
    done = json.loads(path.read_text()) if path.exists() else {}
    # the cheapest (highest omega) first, every variant at each point
    for b in sorted(smooth_points(cache), key=lambda b: -b["omega"]):
        for name, (variant, dt) in VARIANTS.items():
            model = cv.variants(dt=dt)[variant].model
            key = f"{name} {b['omega']:.9f}"
            if key in done:
                continue
            start = time.perf_counter()
            engine = MujocoEngine(SYSTEM, [b["omega"]], options=model)
            try:
                found = locate(
                    engine,
                    b["kind"],
                    b["omega"],
                    np.array(b["state"]),
                    side=b["side"],
                    tol=TOL,
                    slope=b["slope"],
                )
            except VibroError as exc:
                done[key] = {"error": str(exc), "wall": time.perf_counter() - start}
            else:
                done[key] = {
                    "omega": found.omega,
                    "bracket": found.bracket.tolist(),
                    "test": found.test,
                    "slope": found.slope,
                    "mu": np.abs(found.multipliers).tolist(),
                    "samples": found.samples.tolist(),
                    "alternatives": (alternatives := _alternatives(engine, found)),
                    "error_fd": max(
                        (found.omega_error(t - found.test) for t in alternatives), default=np.nan
                    ),
                    "wall": time.perf_counter() - start,
                }
            print(
                f"  {key}: {done[key].get('omega', done[key].get('error'))} ({done[key]['wall']:.0f} s)",
                flush=True,
            )
            path.write_text(json.dumps(done, indent=1))


def _alternatives(engine: MujocoEngine, found) -> list[float]:
    """The test function at the orbit closest to the located point (a fold's: the last sampled)
    with each of ERROR_STEPS; those whose orbit Newton cannot reach are left out."""
    at = found.samples[-1, 0] if found.kind == "fold" else found.omega
    single = engine.with_omega(np.array([at]))
    out = []
    for step in ERROR_STEPS:
        try:
            orbit = shoot(single, found.state, tol=ORBIT_TOL, max_iter=ORBIT_ITER, fd_step=step)
        except VibroError:
            continue
        out.append(TESTS[found.kind](orbit.multipliers[0]))
    return out


# -- report ---------------------------------------------------------------------------------
def collect(cache: Path) -> dict:
    """The numbers the section quotes, for docs/figures/contact_bifurcations.json."""
    located = json.loads((cache / "locate.json").read_text())
    rows = []
    for b in smooth_points(cache):
        row = {
            "kind": b["kind"],
            "omega_exact": b["omega"],
            "omega_exact_located": b["located"],  # the reference by the same method (a fold's bias)
            "peak_gap": b["peak_gap"],
            "variants": {},
        }
        for name in VARIANTS:
            got = located.get(f"{name} {b['omega']:.9f}")
            if got is None:
                continue
            if "error" in got:
                row["variants"][name] = {"failure": got["error"], "wall": got["wall"]}
                continue
            bracket = abs(got["bracket"][1] - got["bracket"][0])
            row["variants"][name] = {
                "omega": got["omega"],
                "shift": got["omega"] - b["located"],
                "error": got["error_fd"] + bracket,
                "error_fd": got["error_fd"],
                "error_bracket": bracket,
                "abs_mu": got["mu"],
                "orbits": len(got["samples"]),
                "wall": got["wall"],
            }
        rows.append(row)
    exact = json.loads((cache / "exact.json").read_text())
    skipped = [
        {
            "kind": b["kind"],
            "omega": b["omega"],
            "why": "at a grazing" if b["near_grazing"] else "barely touches",
        }
        | ({"peak_gap": b["peak_gap"]} if "peak_gap" in b else {})
        for b in exact
        if b["kind"] != "grazing" and b not in smooth_points(cache)
    ]
    wall = {name: sum(v["wall"] for k, v in located.items() if k.split()[0] == name) for name in VARIANTS}
    return {
        "fd_step": FD_STEP,
        "error_steps": ERROR_STEPS,
        "tol": TOL,
        "variants": {name: {"variant": v, "dt": dt} for name, (v, dt) in VARIANTS.items()},
        "steps": json.loads((cache / "steps.json").read_text()) if (cache / "steps.json").exists() else [],
        "rows": rows,
        "skipped": skipped,
        "wall_s": wall,
    }


def plot_shifts(numbers: dict, path: Path) -> None:
    """The signed shift per bifurcation and variant, symlog, with its error bar; x: not found."""
    fig, ax = plt.subplots(figsize=(11, 5))
    rows = numbers["rows"]
    for i, name in enumerate(VARIANTS):
        offset = 0.15 * (i - 1.5)
        got = [(j, r["variants"][name]) for j, r in enumerate(rows) if "shift" in r["variants"].get(name, {})]
        j = np.array([g[0] for g in got], dtype=float) + offset
        shift = np.array([g[1]["shift"] for g in got])
        err = np.array([g[1]["error"] for g in got])
        bars = ax.errorbar(j, shift, yerr=err, fmt="o", ms=5, capsize=3, label=name)
        lost = [j for j, r in enumerate(rows) if "failure" in r["variants"].get(name, {})]
        ax.plot(np.array(lost) + offset, np.zeros(len(lost)), "x", ms=8, color=bars[0].get_color())
    ax.axhline(0, color="black", lw=0.6)
    ax.set_yscale("symlog", linthresh=1e-4)
    labels = [f"{'PD' if r['kind'] == 'period-doubling' else 'fold'}\n{r['omega_exact']:.4f}" for r in rows]
    ax.set_xticks(np.arange(len(rows)), labels)
    ax.set_ylabel("omega_MuJoCo - omega_exact, rad/s (symlog, linear below 1e-4)")
    ax.set_title("Bifurcation points on MuJoCo's map (error bar: FD step + bracket; x: not found)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_steps(numbers: dict, path: Path) -> None:
    steps = [s for s in numbers["steps"] if "engine" in s]
    omegas = sorted({s["omega"] for s in steps})
    if not omegas:
        return
    fig, axes = plt.subplots(1, len(omegas), figsize=(14, 4.2), sharey=True)
    for ax, omega in zip(axes, omegas, strict=True):
        for engine in dict.fromkeys(s["engine"] for s in steps):
            pts = [(s["step"], s["error"]) for s in steps if s["omega"] == omega and s["engine"] == engine]
            ax.loglog(*zip(*pts, strict=True), "o-", ms=3, label=engine)
        ax.axvline(numbers["fd_step"], color="gray", ls=":")
        ax.set_title(f"omega = {omega:g} rad/s")
        ax.set_xlabel("step, state scale")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("max |DP_FD - DP_exact| (scaled)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def render(numbers: dict) -> str:
    """The section of docs/contact-vs-penalty.md, between BEGIN and END."""
    rows, names = numbers["rows"], list(VARIANTS)
    out = [BEGIN, "", "## 8. Bifurcation points on MuJoCo's map", ""]
    out += [
        "Generated by `scripts/contact_bifurcations.py` (numbers: `docs/figures/contact_bifurcations.json`). "
        "The question of this study at the level of a dynamicist: where does each contact model put the "
        "period-1 branch's period doublings and folds, against the exact ones of the penalty spring "
        "([`docs/orbits.md`](orbits.md))?",
        "",
        "### Method",
        "",
        "- **MuJoCo's map.** P^k of `MujocoEngine` with uniform steps: Euler at dt = T/N, N a multiple "
        "of 4, so that every section falls on a step. Impact-refined stepping (`coarse_dt`, the sweeps' "
        "default) is refused in one line: its step choices follow each trajectory, so copies of a state "
        "would differ by their steps, not by the dynamics.",
        f"- **Monodromy.** MuJoCo has no tangent flow: `vibro.orbits.shooting.fd_monodromy` takes central "
        f"differences with a step h = {numbers['fd_step']:g} of the state scale (5.9e-5 m, 1.8e-3 m/s), "
        "the 2d = 8 copies and the base run in one batch. `shoot` uses it for any engine without "
        "`tangent` in its `lyapunov_methods`; the reference keeps its tangent flow, bit for bit.",
        f"- **Period doubling.** Orbits shot at fixed omegas from the exact orbit, and the sign change of "
        f"prod(mu + 1) located by the secant method, Illinois once bracketed, to {numbers['tol']:g} rad/s "
        "(`vibro.orbits.locate.locate`). MuJoCo's orbits are shot to 5e-5 of the state scale (1.5e-6 m): "
        "below that its map is rough (*Limits*).",
        "- **Fold.** Past it the orbit does not exist, so omega cannot cross it: prod(mu - 1)^2 is linear "
        "in omega on the side where it does, and its least-squares line through orbits 0.04, 0.02, 0.01, "
        "0.005 rad/s from the fold is extrapolated to 0 (the window moves to that root until its closest "
        "orbit is within 0.01 rad/s of it). That line misses the exact folds by the *bias* "
        "column (the test function is not that linear 0.04 rad/s out), so MuJoCo's fold is measured "
        "against the exact one extrapolated alike.",
        "- **Error bar.** The differences: the test function at the located orbit again with "
        f"h = {' and '.join(f'{h:g}' for h in numbers['error_steps'])}, the largest change as omega "
        "(through the test function's slope); plus the bracket (a period doubling's last bracket; a "
        "fold's spread between its line and the line through the two closest orbits). The timestep: "
        "the tuned contact is the penalty spring itself (sections 1-2), so its shift is the step's, "
        "and it must shrink with dt.",
        "",
        "### The difference step",
        "",
        "Error of the FD monodromy against the exact tangent monodromy, max |DP_FD - DP| in units of "
        "the state scale, at the stable period-1 orbits:",
        "",
    ]
    steps = [r for r in numbers["steps"] if "engine" in r]
    shown = (1e-6, 1e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2)
    out += ["| omega | engine | " + " | ".join(f"h = {h:g}" for h in shown) + " |"]
    out += ["|---|---|" + "---|" * len(shown)]
    for omega in STEP_OMEGAS:
        for engine in dict.fromkeys(r["engine"] for r in steps):
            cells = [
                next(
                    (
                        f"{r['error']:.1e}"
                        for r in steps
                        if (r["omega"], r["engine"], r["step"]) == (omega, engine, h)
                    ),
                    "-",
                )
                for h in shown
            ]
            out += [f"| {omega:g} | {engine} | " + " | ".join(cells) + " |"]
    out += [
        "",
        "![FD error against its step](figures/contact_bifurcations_fd_step.png)",
        "",
        TEXT_STEP.strip(),
        "",
    ]
    out += ["### Shifts", "", "omega_MuJoCo - omega_exact, rad/s, +- the error bar:", ""]
    head = "| kind | omega exact | penetration um | fold bias | " + " | ".join(names) + " |"
    out += [head, "|---|---|---|---|" + "---|" * len(names)]
    for r in rows:
        cells = []
        for name in names:
            v = r["variants"].get(name)
            cells.append(
                "-" if v is None else "none" if "failure" in v else f"{v['shift']:+.1e} +- {v['error']:.0e}"
            )
        bias = f"{r['omega_exact_located'] - r['omega_exact']:+.1e}" if r["kind"] == "fold" else ""
        out += [
            f"| {r['kind']} | {r['omega_exact']:.7f} | {-1e6 * r['peak_gap']:.1f} | {bias} | "
            + " | ".join(cells)
            + " |"
        ]
    out += ["", "![shifts](figures/contact_bifurcations.png)", "", *_answers(numbers), ""]
    out += ["Left out, non-smooth:", ""]
    for b in numbers["skipped"]:
        why = (
            "coincides with a grazing (within 1e-3 rad/s): its multiplier jumps"
            if b["why"] == "at a grazing"
            else f"its orbit penetrates {-1e6 * b['peak_gap']:.1f} um only, less than the copies' "
            "5.9e-5 m at the section move it: some lose the impact"
        )
        out += [f"- {b['kind']} at {b['omega']:.7f}: {why}"]
    out += ["", "### Limits", "", TEXT_LIMITS.strip(), "", END]
    return "\n".join(out)


def _answers(numbers: dict) -> list[str]:
    """The findings, from the numbers."""
    rows, out = numbers["rows"], []
    for name in VARIANTS:
        found = [(r, r["variants"][name]) for r in rows if "shift" in r["variants"].get(name, {})]
        missing = [r for r in rows if "failure" in r["variants"].get(name, {})]
        if not found and not missing:
            continue
        variant, dt = VARIANTS[name]
        line = f"- **{name}** ({variant}, dt = {dt:g} s, {numbers['wall_s'][name]:.0f} s): "
        if found:
            worst = max(abs(v["shift"]) for _, v in found)
            real = [(r, v) for r, v in found if abs(v["shift"]) > v["error"]]
            line += f"{len(found)} of {len(found) + len(missing)} found, |shift| up to {worst:.1e} rad/s; "
            line += (
                "beyond its error bar at "
                + ", ".join(
                    f"{r['omega_exact']:.4f} ({v['shift']:+.1e} +- {v['error']:.0e})" for r, v in real
                )
                if real
                else "every shift within its error bar"
            )
        if missing:
            reasons: dict[str, list[str]] = {}
            for r in missing:
                reasons.setdefault(_reason(r["variants"][name]["failure"]), []).append(
                    f"{r['omega_exact']:.4f}"
                )
            line += "; " if found else ""
            line += "; ".join(f"at {', '.join(at)}: {why}" for why, at in reasons.items())
        out.append(line + ".")
    both = [
        (r, r["variants"]["contact"], r["variants"]["contact-1e-4"])
        for r in rows
        if all("shift" in r["variants"].get(n, {}) for n in ("contact", "contact-1e-4"))
    ]
    if both:
        out.append(
            "- **The step's share** (tuned contact, both steps): "
            + "; ".join(
                f"{r['omega_exact']:.4f}: {c['shift']:+.1e} +- {c['error']:.0e} at 2.5e-5, "
                f"{d['shift']:+.1e} +- {d['error']:.0e} at 1e-4"
                for r, c, d in both
            )
            + "."
        )
        for r, c, d in both:
            if abs(d["shift"]) > d["error"]:
                out.append(
                    f"- **The shift shrinks with dt.** At {r['omega_exact']:.4f} the shift at dt = 1e-4, "
                    f"{d['shift']:+.1e} +- {d['error']:.0e} rad/s, is beyond its error bar; at 2.5e-5 it is "
                    f"{c['shift']:+.1e} +- {c['error']:.0e} (first order in dt: {d['shift'] / 4:+.1e}). "
                    "Elsewhere both steps' shifts are within their error bars, which the differences set."
                )
    out.append(_verdict(rows))
    total = sum(numbers["wall_s"].values())
    out.append(f"- Locating took {total:.0f} s on 2 shared cores.")
    return out


def _verdict(rows: list[dict]) -> str:
    """The answer in one bullet: how far the tuned contact moves the points; do the soft ones keep them."""

    def found(name: str, kind: str | None = None) -> list[dict]:
        return [
            r["variants"][name]
            for r in rows
            if "shift" in r["variants"].get(name, {}) and kind in (None, r["kind"])
        ]

    def worst(values: list[dict]) -> str:
        v = max(values, key=lambda v: abs(v["shift"]))
        return f"{v['shift']:+.1e} +- {v['error']:.0e}"

    parts = []
    for name, dt in (("contact", "2.5e-5"), ("contact-1e-4", "1e-4")):
        kinds = [
            f"{kind}s at most {worst(found(name, kind))}"
            for kind in ("period-doubling", "fold")
            if found(name, kind)
        ]
        parts.append(
            f"at dt = {dt} it keeps {len(found(name))} of {len(rows)}, " + " and ".join(kinds) + " rad/s"
        )
    soft = [n for n in VARIANTS if not n.startswith("contact")]
    kept = {n: len(found(n)) for n in soft}
    return (
        "- **Answer.** The tuned contact keeps the smooth bifurcations near their exact places: "
        + "; ".join(parts)
        + ". The soft contacts keep "
        + ", ".join(f"{k} of {len(rows)} ({n})" for n, k in kept.items())
        + " within 0.5 rad/s: their dissipative impacts keep the period-1 orbit's multipliers away "
        "from -1 and +1 (or move the orbit itself), so a diagram drawn with them has other bifurcations, "
        "not shifted ones."
    )


def _reason(failure: str) -> str:
    if "Newton diverged" in failure:
        residual = re.search(r"residual (\S+) of", failure)
        return (
            "Newton from the exact orbit does not reach 5e-5 of the state scale in 8 iterations "
            f"(residual {residual.group(1) if residual else '?'}): no orbit of this map close to it"
        )
    if "no fold" in failure or "fewer than" in failure:
        return "no turn of the branch within 0.5 rad/s of the exact fold"
    if "no period-doubling" in failure:
        return "no period doubling, prod(mu + 1) keeps its sign over 40 orbits within 0.5 rad/s"
    return failure


TEXT_STEP = """
At 1.3 rad/s the orbit clears the obstacle by 8.1e-5 m: the map is affine there, the reference's
differences are exact but for rounding, and MuJoCo's error is Euler's first-order error in DP
itself, the same at every step up to 2e-3; at 5e-3 the copies reach the obstacle. On the impacting
orbits (3.64: one impact per period, 6: two) MuJoCo's Euler map is piecewise affine: a kink
wherever a contact gains or loses a step, with local slopes that differ by O(1) (1.1 and 2.4 either
side of one kink at 6.92 rad/s, where the exact slope is 1.2). Its local Jacobian (h <= 1e-7) is
off by 0.16 at dt = 2.5e-5 and by 3.1 at 1e-4 (3.64 rad/s); the difference averages over more kinks
as h grows, its error falls like 1/h until the exact map's curvature (h^2, the reference's column)
takes over near 1e-2. h = 2e-3 is the largest step at which the 1.3 rad/s orbit's copies stay clear
of the obstacle; on the impacting orbits it leaves 6e-4 to 9e-3 at dt = 2.5e-5, the multipliers to
1e-4 to 4e-3.
"""

TEXT_LIMITS = """
- **MuJoCo's map is rough below ~1e-4 of the state scale.** Piecewise affine, with a kink wherever a
  contact gains or loses a step: Newton with the differences' (averaged) Jacobian converges only to
  ~5e-5 of the state scale (1.5e-6 m) near some orbits, and the orbits are shot to that. Its test
  functions jitter with omega by ~1e-3 to 1e-2 (the differences' error), so a bifurcation of MuJoCo's
  map is defined to a band, the error bars; at dt = 2.5e-5 they are as large as the tuned contact's
  shifts.
- **N jumps with omega.** The steps per period, N = T / dt rounded up to a multiple of 4, change every
  ~7.7e-4 rad/s at omega = 7 and dt = 2.5e-5; P^k jumps with them (by ~1e-3 of the state scale at
  dt = 1e-4). The period doublings are located across such jumps.
- **Folds are extrapolated**, 0.005-0.04 rad/s out: closer, MuJoCo's orbits are not reached by Newton,
  or their test function is lost in the differences' error.
- **The soft contacts' orbits are looked for near the exact ones only.** Where Newton from the exact
  orbit does not converge, the soft contact has no period-1 orbit close to it (its impacts dissipate
  most of the energy, section 2), or one that 8 iterations on its rough map do not reach; where it
  converges, prod(mu + 1) stays near 0.7 for 0.5 rad/s around the exact point.
- **Only the period-1 branch**, only uniform Euler. The sweeps' impact-refined stepping cannot be
  differenced (refused); the numbers hold for uniform steps at dt.
"""


def stage_report(cache: Path) -> None:
    numbers = collect(cache)
    (DOCS / "figures" / "contact_bifurcations.json").write_text(json.dumps(numbers, indent=1))
    plot_shifts(numbers, DOCS / "figures" / "contact_bifurcations.png")
    plot_steps(numbers, DOCS / "figures" / "contact_bifurcations_fd_step.png")
    doc = DOCS / "contact-vs-penalty.md"
    write_section(doc, SECTION, render(numbers))
    print(f"wrote {doc}")


STAGES = {"exact": stage_exact, "steps": stage_steps, "locate": stage_locate, "report": stage_report}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--stage", nargs="+", choices=STAGES, default=list(STAGES))
    parser.add_argument("--cache", type=Path, default=ROOT / "runs" / "contact-bifurcations")
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    for name in args.stage:
        start = time.perf_counter()
        STAGES[name](args.cache)
        print(f"{name}: {time.perf_counter() - start:.0f} s", flush=True)


if __name__ == "__main__":
    main()
