"""Quarter-car figures: the paper's Fig. 9 (attractor at 20 m/s) and Fig. 10 (section vs speed),
an LLE-vs-speed companion, and the bump-stop LLE map.

Each speed sweep is one batched run per engine: ``stroboscopic`` over an (n,)
omega array, then the LLE (tangent + saltation for the reference, Benettin for
MuJoCo) from the last section point. MuJoCo steps at the system's stepping
(``vibro.engines.mujoco.mjcf.system_stepping``): RK4 at its smooth step, Euler at dt only near
a bump stop. Every figure states the engine, the steps it took, the road (a, L) and how many
points it shows.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from vibro.dynamics import lyapunov
from vibro.dynamics.poincare import stroboscopic
from vibro.dynamics.simulate import RunConfig, make_engine, sampled_engines
from vibro.engines.base import Engine, period
from vibro.engines.mujoco.engine import GRAIN_STEPS
from vibro.engines.mujoco.options import ModelOptions
from vibro.engines.registry import ENGINE_KINDS
from vibro.systems.description import Parameters
from vibro.systems.oscillator import speed_to_omega
from vibro.systems.registry import load_system

SYSTEM = "quarter-car"
TRANSIENT = 20.0  # s: the slowest free mode decays at ~2 1/s, so e^-40 is left
FIG9_SPEED = 20.0  # m/s, the paper's Fig. 9
FIG9_LLE_PERIODS = 160  # 40 s at 20 m/s, the second half averaged
SAMPLES = 64  # trajectory samples per kept period of the exact engine, for the peak loads
# MuJoCo's: a period is a whole number of 4 GRAIN_STEPS coarse steps (``MujocoEngine``), so these
# samples fall on its coarse steps
STEPPED_SAMPLES = 4 * GRAIN_STEPS
GRAVITY = 9.81  # m/s^2, only to compare the tyre force with the static wheel load
EXACT_STYLE = dict(color="C0", marker="o")  # the exact engine, the reference
STEPPED_STYLE = dict(color="C3", marker="x")
LLE_METHOD_NAMES = {"tangent": "tangent", "benettin": "Benettin"}


@dataclass(frozen=True)
class SpeedSweep:
    """Section points and LLE of one engine over vehicle speeds.

    speed: (n,) m/s; omega: (n,) rad/s.
    points: (n, P, 4) section states (z1, z1', z2, z2') at the excitation maximum, SI.
    lle: (n,) 1/s (NaN where a run failed), averaged over the second half of lle_periods (n,)
      forcing periods, which span at least ``lle_time`` s.
    peak_force: (n,) largest sampled bump-stop force over the kept periods, N.
    tyre_unloading: (n,) largest sampled c1 (z1 - z0) / ((m1 + m2) g): above 1 a real tyre
      would leave the road, which this bilateral tyre spring does not model.
    engine: its name (``vibro.engines.registry.ENGINES``); label: the steps it took (``engine_label``).
    """

    speed: np.ndarray
    omega: np.ndarray
    points: np.ndarray
    lle: np.ndarray
    lle_periods: np.ndarray
    lle_time: float
    peak_force: np.ndarray
    tyre_unloading: np.ndarray
    engine: str
    label: str
    params: Parameters


def engine_label(eng: Engine) -> str:
    """What ``eng`` stepped with: 'reference (exact)', 'MuJoCo Euler, dt <= 1e-04 s', 'MuJoCo RK4,
    dt <= 2.6e-03 s' (no stop: never a step of dt) or that and '; Euler, dt <= 1e-04 s near the
    bump stop'."""
    kind = ENGINE_KINDS[eng.name]
    if kind.exact:
        return f"{kind.title} (exact)"
    fine = f"Euler, dt <= {eng.dt.max():.0e} s"
    if eng.coarse_factor == 1:
        return f"{kind.title} {fine}"
    coarse = f"{kind.title} RK4, dt <= {eng.coarse_factor * eng.dt.max():.1e} s"
    return f"{coarse}; {fine} near the bump stop" if eng.system.stops else coarse


def engine_style(engine: str) -> dict:
    """Colour and marker of the engine's series."""
    return EXACT_STYLE if ENGINE_KINDS[engine].exact else STEPPED_STYLE


def road_label(params: Parameters) -> str:
    text = f"road a = {params['a']:g} m, L = {params['L']:g} m"
    if params["bump_stiffness"] > 0:
        text += f"; bump stop k = {params['bump_stiffness']:.3g} N/m"
    return text


def settled_lle(result: lyapunov.Lyapunov, omega: np.ndarray) -> np.ndarray:
    """(n,) LLE averaged over the second half of a run only, 1/s.

    The first half lets the tangent vector align with the leading direction; for a
    stable periodic orbit this removes the O(1/t) bias of the alignment.
    """
    half = result.logs.shape[1] // 2
    return result.logs[:, half:].mean(axis=1) / period(omega)


def car_config(engine: str, params: Parameters, *, dt: float | None = None, omega: float = 1.0) -> RunConfig:
    """The car's run with the named engine at omega (rad/s); MuJoCo (bump stop as a contact) at
    the system's stepping (``system_stepping``) for dt None, else Euler at dt (s) throughout."""
    model = ModelOptions(timestep=dt)
    coarse = "auto" if dt is None else None
    return RunConfig(system=SYSTEM, engine=engine, params=params, model=model, coarse_dt=coarse, omega=omega)


def speed_sweep(
    engine: str,
    speeds: np.ndarray,
    *,
    params: Parameters | None = None,
    dt: float | None = None,
    transient: float = TRANSIENT,
    periods: int = 10,
    lle_time: float = 30.0,
) -> SpeedSweep:
    """All speeds (n,) m/s at once: ``periods`` section points after ``transient`` s, then the LLE.

    The section is one batched run; the LLE one batched run per power-of-two number of
    periods (2^ceil(log2(lle_time / T))), so that every speed averages over lle_time..2 lle_time s.
    dt: MuJoCo's (``car_config``); its samples are STEPPED_SAMPLES per period, the exact engine's SAMPLES.
    """
    params = params or load_system(SYSTEM).parameters
    speeds = np.asarray(speeds, dtype=float)
    omega = speed_to_omega(speeds, params["L"])
    samples = SAMPLES if ENGINE_KINDS[engine].exact else STEPPED_SAMPLES
    eng = make_engine(car_config(engine, params, dt=dt), omega, samples_per_period=samples)
    sec = stroboscopic(eng, np.zeros(4), transient=transient, periods=periods, samples_per_period=samples)
    traj = sec.trajectory
    road = params["a"] * np.sin(omega[:, None] * traj.t)
    unloading = params["c1"] * (traj.state[..., 0] - road) / ((params["m1"] + params["m2"]) * GRAVITY)
    lle_periods = 2 ** np.ceil(np.log2(lle_time / period(omega))).astype(int)
    lle = np.full(len(speeds), np.nan)
    for count in np.unique(lle_periods):
        rows = np.flatnonzero(lle_periods == count)
        group = eng.with_omega(omega[rows])
        result = lyapunov.lyapunov(group, sec.points[rows, -1], sec.q0[rows] + 4 * periods, int(count))
        lle[rows] = settled_lle(result, omega[rows])
    lle = np.where(sec.failed, np.nan, lle)
    return SpeedSweep(
        speed=speeds,
        omega=omega,
        points=sec.points,
        lle=lle,
        lle_periods=lle_periods,
        lle_time=lle_time,
        peak_force=traj.force.max(axis=1),
        tyre_unloading=unloading.max(axis=1),
        engine=engine,
        label=engine_label(eng),
        params=params,
    )


def plot_attractor(path: Path, *, params: Parameters | None = None, speed: float = FIG9_SPEED) -> Path:
    """Fig. 9: the attractor projected on (z2, z2') at ``speed`` m/s, both engines, with its section."""
    params = params or load_system(SYSTEM).parameters
    omega = np.array([speed_to_omega(speed, params["L"])])
    samples, periods = 400, 3
    fig = Figure(figsize=(6.4, 5.2), layout="constrained")
    ax = fig.subplots()
    notes = []
    for engine, style in (("reference", "-"), ("mujoco", "--")):
        # the kept periods sampled at ~T / samples: on coarse steps (``sampled_engines``)
        run = car_config(engine, params, omega=float(omega[0]))
        kept, refined, spp = sampled_engines(run, float(period(omega)[0]) / samples)
        sec = stroboscopic(
            kept,
            np.zeros(4),
            transient=TRANSIENT,
            periods=periods,
            samples_per_period=spp,
            transient_engine=refined,
        )
        result = lyapunov.lyapunov(refined, sec.points[:, -1], sec.q0 + 4 * periods, FIG9_LLE_PERIODS)
        lle = settled_lle(result, omega)[0]
        traj = sec.trajectory.state[0]
        color = engine_style(engine)["color"]
        label = engine_label(refined)
        if engine_label(kept) != label:
            label += f" (the orbit: {engine_label(kept)})"
        ax.plot(
            traj[:, 2] * 1e3, traj[:, 3], style, color=color, lw=1.2, label=f"{label}, LLE = {lle:+.3f} 1/s"
        )
        ax.plot(
            sec.points[0, :, 2] * 1e3,
            sec.points[0, :, 3],
            ls="none",
            ms=9,
            mfc="none",
            **engine_style(engine),
        )
        notes.append(f"{engine}: z2 = {sec.points[0, -1, 2] * 1e3:+.5f} mm at the section")
    ax.set_xlabel("z2, sprung-mass displacement (mm)")
    ax.set_ylabel("z2', sprung-mass velocity (m/s)")
    ax.set_title(f"Fig. 9: quarter-car attractor at v = {speed:g} m/s (omega = {omega[0]:.3f} rad/s)")
    ax.legend(loc="lower right", fontsize=8)
    ax.text(
        0.5,
        0.5,
        f"{road_label(params)}\n{periods} periods x ~{samples} samples after {TRANSIENT:g} s;"
        f" markers: {periods} section points\n" + "\n".join(notes),
        transform=ax.transAxes,
        ha="center",
        va="center",
        fontsize=8,
    )
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=150)
    return path


def plot_section_vs_speed(path: Path, sweeps: list[SpeedSweep]) -> Path:
    """Fig. 10: z2 at the section (excitation maximum) against vehicle speed, one series per engine."""
    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.subplots()
    for sw in sweeps:
        n, p = sw.points.shape[:2]
        x = np.repeat(sw.speed, p)
        ax.plot(
            x,
            sw.points[:, :, 2].ravel() * 1e3,
            ls="none",
            ms=4,
            mfc="none",
            **engine_style(sw.engine),
            label=f"{sw.label}: {n} speeds x {p} points",
        )
    ref = sweeps[0]
    ax.set_xlabel("vehicle speed v (m/s)")
    ax.set_ylabel("z2 at the section (mm)")
    ax.set_title("Fig. 10: sprung mass at the excitation maximum against speed")
    ax.text(
        0.98,
        0.84,
        f"{road_label(ref.params)}\nomega = 2 pi v / L; transient {TRANSIENT:g} s",
        transform=ax.transAxes,
        ha="right",
        va="top",
        fontsize=8,
    )
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=150)
    return path


def plot_lle_vs_speed(path: Path, sweeps: list[SpeedSweep]) -> Path:
    """The Fig. 10 companion: the LLE against vehicle speed, one series per engine."""
    fig = Figure(figsize=(7.5, 4.2), layout="constrained")
    ax = fig.subplots()
    for sw in sweeps:
        method = LLE_METHOD_NAMES[ENGINE_KINDS[sw.engine].lyapunov_method]
        ax.plot(
            sw.speed,
            sw.lle,
            lw=0.8,
            ms=4,
            mfc="none",
            **engine_style(sw.engine),
            label=f"{sw.label}, {method}: {len(sw.speed)} speeds, {sw.lle_time:g}-{2 * sw.lle_time:g} s each",
        )
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("vehicle speed v (m/s)")
    ax.set_ylabel("largest Lyapunov exponent (1/s)")
    highest = max(np.nanmax(sw.lle) for sw in sweeps)
    ax.set_title(f"Quarter car: LLE against speed (largest: {highest:+.3f} 1/s)")
    ax.set_ylim(min(np.nanmin(sw.lle) for sw in sweeps) - 0.5, max(1.5, highest + 1.5))
    ax.text(
        0.02,
        0.04,
        f"{road_label(sweeps[0].params)}; LLE averaged over the second half",
        transform=ax.transAxes,
        fontsize=8,
    )
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=150)
    return path


def quarter_car_figures(out_dir: Path, *, quick: bool = False) -> list[Path]:
    """Compute and write Fig. 9, Fig. 10 and the LLE companion into ``out_dir``; return the paths.

    Full: 1-40 m/s every 0.5 m/s (79 speeds), 10 section points, LLE over >= 30 s
    (a few minutes on 2 cores). quick: every 2 m/s, 4 points, LLE over >= 10 s.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    step, periods, lle_time = (2.0, 4, 10.0) if quick else (0.5, 10, 30.0)
    speeds = np.arange(1.0, 40.0 + 1e-9, step)
    sweeps = [
        speed_sweep(engine, speeds, periods=periods, lle_time=lle_time) for engine in ("reference", "mujoco")
    ]
    return [
        plot_attractor(out_dir / "fig9_quarter_car_attractor.png"),
        plot_section_vs_speed(out_dir / "fig10_quarter_car_section_vs_speed.png", sweeps),
        plot_lle_vs_speed(out_dir / "fig10_quarter_car_lle_vs_speed.png", sweeps),
    ]


def plot_bump_stop_map(
    path: Path,
    speeds: np.ndarray,
    values: np.ndarray,
    lle: np.ndarray,
    *,
    params: Parameters,
    value_label: str,
    notes: str = "",
    orbit_period: np.ndarray | None = None,
    spots: np.ndarray | None = None,
) -> Path:
    """LLE map over speed (n,) m/s x a second parameter (m,), lle (m, n) 1/s; cells > 0 outlined.

    orbit_period: (m, n) periods of the section points, written in the cells that are
      not period-1 ("?" where none was found).
    spots: (k, 2) (speed, value) points re-checked with MuJoCo, marked on the map.
    """
    fig = Figure(figsize=(8.0, 5.6), layout="constrained")
    ax, caption = fig.subplots(2, 1, height_ratios=[1.0, 0.09])
    norm = TwoSlopeNorm(
        vcenter=0.0, vmin=min(-1.0, float(np.nanmin(lle))), vmax=max(0.5, float(np.nanmax(lle)))
    )
    mesh = ax.pcolormesh(speeds, values, lle, shading="nearest", cmap="RdBu_r", norm=norm)
    fig.colorbar(mesh, ax=ax, label="LLE (1/s); > 0: chaos")
    positive = np.argwhere(lle > 0)
    if len(positive):
        ax.plot(speeds[positive[:, 1]], values[positive[:, 0]], "ks", ms=11, mfc="none", label="LLE > 0")
    if orbit_period is not None:
        for i, j in zip(*np.nonzero(orbit_period != 1), strict=True):
            text = str(orbit_period[i, j]) if orbit_period[i, j] else "?"
            ax.text(speeds[j], values[i], text, ha="center", va="center", fontsize=6)
    if spots is not None and len(spots):
        ax.plot(
            spots[:, 0], spots[:, 1], "k*", ms=12, mfc="none", label="spot checks (MuJoCo, long reference)"
        )
    if len(positive) or (spots is not None and len(spots)):
        ax.legend(loc="upper right", fontsize=8)
    highest = np.unravel_index(np.nanargmax(lle), lle.shape)
    ax.set_title(
        f"Quarter car with a bump stop: LLE\n(largest {lle[highest]:+.3f} 1/s at "
        f"v = {speeds[highest[1]]:g} m/s, {value_label.split(' (')[0]} = {values[highest[0]]:g})"
    )
    ax.set_xlabel("vehicle speed v (m/s)")
    ax.set_ylabel(value_label)
    caption.axis("off")
    caption.text(
        0.0,
        0.5,
        f"reference (exact), tangent + saltation; {road_label(params)}\n"
        f"{len(speeds)} speeds x {len(values)} values = {lle.size} points; numbers: period of the"
        f" section points{notes}",
        transform=caption.transAxes,
        fontsize=7,
        va="center",
    )
    fig.savefig(path, dpi=150)
    return path
