"""Contact vs penalty: MuJoCo's obstacle models, solver settings and integrators against the reference.

A *variant* is one way of integrating the vibro-impact oscillator: an engine, its
``ModelOptions`` (obstacle, solref/solimp, integrator, dt) and the reference's
obstacle force form. ``compare`` runs every variant with ``simulate`` from the same
initial state and measures, from trajectories sampled at every MuJoCo step:

- per impact (``impacts``): restitution -v_out / v_in, contact duration, peak
  obstacle force, penetration, each contact's entry and exit located between
  samples by cubic Hermite interpolation (x2 and x2' are both sampled);
- energy balance per forcing period (``energy_balance``): what the contact law
  and the integrator create, dE - (forcing work - damper dissipation);
- the Poincaré section error and the LLE difference against the reference; wall time.

``single_impact`` is the clean experiment: m2 alone (c2 ~ 0, no forcing) hits the
wall at a given speed, so the restitution and contact time of each contact law can
be compared with their analytic values. ``section_map_error`` is the convergence
measure: one period of a MuJoCo engine from a point on the attractor against the
exact image of that point, the error of the integrator alone.

Units: SI (m, m/s, N, J, s), omega in rad/s, LLE in 1/s.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vibro._plan import check_cost, check_steps, check_trajectory_size, run_seconds
from vibro.dynamics.poincare import stroboscopic
from vibro.dynamics.simulate import RunConfig, RunResult, make_engine, simulate
from vibro.engines.mujoco.engine import MujocoEngine
from vibro.engines.mujoco.options import DEFAULT_SOLIMP, ModelOptions
from vibro.engines.reference import ReferenceEngine
from vibro.engines.registry import ENGINE_KINDS
from vibro.errors import VibroError
from vibro.sweeps.classify import category, classify
from vibro.sweeps.result import SweepResult
from vibro.systems.description import Parameters
from vibro.systems.oscillator import ImpactOscillator
from vibro.systems.registry import load_system
from vibro.systems.scales import default_transient

DEFAULT_DT = 1e-4  # s, MuJoCo timestep of the comparison
REFERENCE = "reference"  # the variant the others are measured against: the exact penalty spring
REFERENCE_SAMPLE_DT = 2e-4  # s: the reference costs per sample; Hermite error in x2' ~ (700 rad/s h)^3 / 24
STANDARD_SOLREFS = ((0.005, 1.0), (0.002, 1.0), (0.005, 0.2), (0.02, 0.2))  # (timeconst s, dampratio)
SYSTEM = "vibro-impact"  # the study's system: the seed's oscillator


def paper_params() -> Parameters:
    """The seed oscillator's parameters (its system file's)."""
    return load_system(SYSTEM).parameters


def _oscillator(params: Parameters | None) -> ImpactOscillator:
    return ImpactOscillator(load_system(SYSTEM), params)


@dataclass(frozen=True, kw_only=True)
class Variant:
    """One way of integrating the oscillator.

    engine: its name (``vibro.engines.registry.ENGINES``); model: MuJoCo's options (ignored by the
    reference); obstacle_force: the reference's "offset" c3 (x2 - B) or "literal" c3 x2.
    """

    name: str
    engine: str = "mujoco"
    model: ModelOptions = dataclasses.field(default_factory=ModelOptions)
    obstacle_force: str = "offset"

    def config(self, omega: float, params: Parameters, *, system: str = SYSTEM, **run) -> RunConfig:
        """The ``RunConfig`` of this variant at omega (rad/s) for ``system`` (a shipped name or a
        file); run: other RunConfig fields (uniform steps unless coarse_dt is given)."""
        return RunConfig(
            system=system,
            engine=self.engine,
            omega=omega,
            params=params,
            model=self.model,
            obstacle_force=self.obstacle_force,
            **{"coarse_dt": None, **run},
        )


def variants(*, dt: float = DEFAULT_DT) -> dict[str, Variant]:
    """The study's variants by name, MuJoCo at timestep dt (s).

    reference (exact penalty spring); contact, limit, spring (tuned to the penalty
    spring; Euler), contact with implicitfast and RK4; mujoco-default (MuJoCo's default
    solref and solimp); std-<timeconst>-<dampratio>: standard-format solref with
    MuJoCo's default solimp, what a user writes by hand (any other: ``solver_variant``).
    """
    out = {REFERENCE: Variant(name=REFERENCE, engine="reference")}
    for obstacle in ("contact", "limit", "spring", "mujoco-default"):
        out[obstacle] = Variant(name=obstacle, model=ModelOptions(obstacle=obstacle, timestep=dt))
    for integrator in ("implicitfast", "RK4"):
        name = f"contact-{integrator}"
        out[name] = Variant(name=name, model=ModelOptions(timestep=dt, integrator=integrator))
    for timeconst, dampratio in STANDARD_SOLREFS:
        name = f"std-{timeconst:g}-{dampratio:g}"
        model = ModelOptions(obstacle="mujoco-default", timestep=dt, solref=(timeconst, dampratio))
        out[name] = Variant(name=name, model=model)
    return out


SOLVER_PARTS = {"std": ("solref", (2,)), "imp": ("solimp", (3, 5))}  # variant part -> (field, counts)


def select(names: Sequence[str], available: Mapping[str, Variant]) -> dict[str, Variant]:
    """The named variants, in order: the study's, or a solver variant (``solver_variant``) at the
    others' dt; a one-line error for others."""
    out = {}
    dt = next((v.model.timestep for v in available.values() if v.model.timestep is not None), DEFAULT_DT)
    for name in names:
        out[name] = available[name] if name in available else solver_variant(name, dt, available)
    return out


def solver_variant(name: str, dt: float, available: Mapping[str, Variant] = {}) -> Variant:
    """The variant ``name`` = one or more parts joined by '+': std-TIMECONST-DAMPRATIO (a standard-
    format solref) and imp-DMIN-DMAX-WIDTH[-MID-POWER] (a solimp; MID 0.5, POWER 2 when left out),
    on MuJoCo's default contact ("mujoco-default": its solref (0.02 s, 1) and solimp where not
    given), at dt s: e.g. std-0.01-1, imp-0.95-0.99-1e-3, std-0.005-0.5+imp-0.9-0.95-0.001.
    Numbers may be written with exponents (1e-3); a one-line error naming the variant."""
    accepted = ", ".join([*available, "std-TIMECONST-DAMPRATIO", "imp-DMIN-DMAX-WIDTH[-MID-POWER]", "A+B"])
    settings: dict[str, tuple[float, ...]] = {}
    for part in name.split("+"):
        kind, *numbers = re.split(r"(?<![eE])-", part)  # 1e-3 is one number
        if kind not in SOLVER_PARTS:
            raise VibroError(f"variants: unknown {name!r}; accepted: {accepted}")
        field, counts = SOLVER_PARTS[kind]
        try:
            values = tuple(float(v) for v in numbers)
        except ValueError:
            values = ()
        if len(values) not in counts or field in settings:
            form = "std-TIMECONST-DAMPRATIO" if kind == "std" else "imp-DMIN-DMAX-WIDTH[-MID-POWER]"
            raise VibroError(f"variants: {name!r}: expected {form} (numbers), once")
        settings[field] = values if len(values) != 3 else (*values, *DEFAULT_SOLIMP[3:])
    if not all(v > 0 for v in settings.get("solref", (1, 1))):
        raise VibroError(f"variants: {name!r}: timeconst and dampratio must be > 0 (standard format)")
    try:
        model = ModelOptions(obstacle="mujoco-default", timestep=dt, **settings)
    except VibroError as exc:
        raise VibroError(f"variants: {name!r}: {exc}") from None
    return Variant(name=name, model=model)


# -- per-impact measures ------------------------------------------------------------------
@dataclass(frozen=True)
class Impacts:
    """The complete contacts (x2 > B) of one trajectory, shapes (m,).

    t_in, t_out: entry and exit times, s; v_in, v_out: x2' there, m/s;
    restitution: -v_out / v_in; duration: t_out - t_in, s;
    peak_force: largest obstacle force in the contact (parabola through the top samples), N;
    penetration: largest x2 - B, m.
    """

    t_in: np.ndarray
    t_out: np.ndarray
    v_in: np.ndarray
    v_out: np.ndarray
    peak_force: np.ndarray
    penetration: np.ndarray

    @property
    def restitution(self) -> np.ndarray:
        return -self.v_out / self.v_in

    @property
    def duration(self) -> np.ndarray:
        return self.t_out - self.t_in

    def __len__(self) -> int:
        return len(self.t_in)


def impacts(t: np.ndarray, state: np.ndarray, force: np.ndarray, B: float) -> Impacts:
    """The complete contacts of the seed's oscillator (x2 > B, m) in a trajectory sampled at
    times t (S,), states (S, 4), force (S,) N (``contacts``)."""
    return contacts(t, state[:, 2] - B, state[:, 3], force)


def stop_impacts(
    system: ImpactOscillator, t: np.ndarray, state: np.ndarray, force: np.ndarray, stop: str | None = None
) -> Impacts:
    """The complete contacts on the stop named ``stop`` (None: the system's first) in a trajectory
    sampled at times t (S,), states (S, d), force (S,) N (``contacts``: the force is the total of
    every stop's); none for a system without stops."""
    if not system.stops:
        return contacts(t, np.full(len(t), -1.0), np.zeros(len(t)), force)
    chosen = system.stops[0] if stop is None else next(s for s in system.stops if s.name == stop)
    d, rate = (chosen.link.positions(system.dof) @ state[:, j::2].T for j in (0, 1))
    return contacts(t, d - chosen.gap, rate, force)


def measured_stop(system: ImpactOscillator, stop: str | None) -> str:
    """The name of the stop ``compare`` measures: ``stop`` (checked against the system's), else the
    first; "" for a system without stops."""
    names = tuple(s.name for s in system.stops)
    if stop is not None and stop not in names:
        raise VibroError(f"stop: no stop {stop!r} in {system.name}; accepted: {', '.join(names) or 'none'}")
    return stop if stop is not None else (names[0] if names else "")


def contacts(t: np.ndarray, x: np.ndarray, v: np.ndarray, force: np.ndarray) -> Impacts:
    """The complete contacts of a penetration x (S,), m, with rate v (S,), m/s, sampled at t (S,).

    A contact is a run of samples with x > 0; one cut by either end of the record is left
    out. Entry, exit and the deepest point are located by the cubic Hermite interpolant of
    (x, v) between samples: the times to O(h^4) and the velocities to O(h^3) in the sample
    spacing h.
    """
    inside = x > 0
    edges = np.flatnonzero(np.diff(inside.astype(np.int8)))  # a crossing between k and k + 1
    starts = edges[~inside[edges]]
    ends = edges[inside[edges]]
    ends = ends[ends > starts[0]] if starts.size else ends[:0]
    starts = starts[: ends.size]
    t_in, v_in = _crossing(t, x, v, starts)
    t_out, v_out = _crossing(t, x, v, ends)
    peak = np.array([_peak(force, a + 1, b) for a, b in zip(starts, ends, strict=True)])
    depth = np.array([_deepest(t, x, v, a + 1, b) for a, b in zip(starts, ends, strict=True)])
    return Impacts(t_in, t_out, v_in, v_out, peak.reshape(-1), depth.reshape(-1))


def _hermite(t, x, v, k, s):
    """Cubic Hermite value and slope at fraction s in [0, 1] of the interval [t_k, t_k+1]."""
    h = t[k + 1] - t[k]
    x0, x1, m0, m1 = x[k], x[k + 1], v[k] * h, v[k + 1] * h
    value = (2 * s**3 - 3 * s**2 + 1) * x0 + (s**3 - 2 * s**2 + s) * m0
    value += (-2 * s**3 + 3 * s**2) * x1 + (s**3 - s**2) * m1
    slope = (6 * s**2 - 6 * s) * x0 + (3 * s**2 - 4 * s + 1) * m0
    slope += (-6 * s**2 + 6 * s) * x1 + (3 * s**2 - 2 * s) * m1
    return value, slope / h


def _crossing(t, x, v, ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Time and x2' where x changes sign in each interval [t_k, t_k+1] (bisection on the cubic)."""
    lo, hi = np.zeros(ks.size), np.ones(ks.size)
    sign = np.sign(x[ks + 1])
    for _ in range(52):
        mid = 0.5 * (lo + hi)
        value, _ = _hermite(t, x, v, ks, mid)
        past = np.sign(value) == sign
        hi, lo = np.where(past, mid, hi), np.where(past, lo, mid)
    s = 0.5 * (lo + hi)
    _, slope = _hermite(t, x, v, ks, s)
    return t[ks] + s * (t[ks + 1] - t[ks]), slope


def _peak(force: np.ndarray, first: int, last: int) -> float:
    """Largest force over samples first..last + 1, refined by the parabola through the top three."""
    k = first + int(np.argmax(force[first : last + 2]))
    if not first < k < last + 1:
        return float(force[k])
    f0, f1, f2 = force[k - 1], force[k], force[k + 1]
    curvature = 2 * f1 - f0 - f2
    smooth = min(f0, f2) > 0.9 * f1 and curvature > 0  # a rounded top, not a one-step spike
    return float(f1 + (f2 - f0) ** 2 / (8 * curvature)) if smooth else float(f1)


def _deepest(t, x, v, first: int, last: int) -> float:
    """Largest x over samples first..last and the Hermite interpolants around the deepest one."""
    k = first + int(np.argmax(x[first : last + 1]))
    best = x[k]
    for j in (k - 1, k):
        if first - 1 <= j < last + 1 and v[j] > 0 >= v[j + 1]:
            s = np.linspace(0.0, 1.0, 201)
            best = max(best, float(_hermite(t, x, v, j, s)[0].max()))
    return float(best)


# -- energy -------------------------------------------------------------------------------
@dataclass(frozen=True)
class EnergyBalance:
    """Energy flows per forcing period, J, shapes (P,).

    work: forcing work; dissipated: by the dampers b1, b2; change: mechanical energy
    at the period's end minus its start (obstacle spring c3 (x2 - B)^2 / 2 included);
    residual: change - (work - dissipated), the energy the contact law and the
    integrator create (0 for the exact penalty spring, < 0 for a dissipative contact).
    """

    work: np.ndarray
    dissipated: np.ndarray
    change: np.ndarray

    @property
    def residual(self) -> np.ndarray:
        return self.change - (self.work - self.dissipated)


def energy_balance(
    system: ImpactOscillator, omega: float, t: np.ndarray, state: np.ndarray, samples_per_period: int
) -> EnergyBalance:
    """Energy flows over the periods between section points of an evenly sampled trajectory.

    t: (S,) times, s, and state: (S, d), S = P * samples_per_period, each period's last
    sample at a section time (as ``simulate`` keeps them): P - 1 periods. Integrals by
    the trapezoid rule. Kinetic energy, the springs' and the undamped stops' (offset law)
    stored energy, the forces' work and the symmetric dampers' loss; a system with a moving
    base, an asymmetric damper or a damped stop has no balance here (empty arrays).
    """
    description = system.description
    has_base = any(system.link(e).base for e in (*description.springs, *description.dampers))
    if has_base or system.asymmetric_dampers or any(s.damping for s in system.stops):
        return EnergyBalance(np.zeros(0), np.zeros(0), np.zeros(0))
    x, v = state[:, 0::2], state[:, 1::2]
    energy = 0.5 * (v**2) @ system.masses
    for element in description.springs:
        d = x @ system.link(element).positions(system.dof)
        energy = energy + 0.5 * system.value(element, "stiffness") * d**2
    for stop in system.stops:
        d = x @ stop.link.positions(system.dof)
        energy = energy + 0.5 * stop.stiffness * np.clip(d - stop.gap, 0, None) ** 2
    power = np.zeros(len(t))
    for element in description.forces:
        i = system.coordinates.index(element.get("on"))
        phase = system.value(element, "phase", 0.0)
        power = power + system.value(element, "amplitude") * np.sin(omega * t + phase) * v[:, i]
    loss = np.zeros(len(t))
    for element in description.dampers:
        rate = v @ system.link(element).positions(system.dof)
        loss = loss + system.value(element, "damping") * rate**2
    ends = np.arange(samples_per_period - 1, len(t), samples_per_period)
    work, dissipated, change = [], [], []
    for a, b in zip(ends[:-1], ends[1:], strict=True):
        span = slice(a, b + 1)
        work.append(np.trapezoid(power[span], t[span]))
        dissipated.append(np.trapezoid(loss[span], t[span]))
        change.append(energy[b] - energy[a])
    return EnergyBalance(np.array(work), np.array(dissipated), np.array(change))


# -- the comparison -----------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Row:
    """One variant at one omega: the measures of ``compare`` (units in the field names).

    period: detected period of the kept section points (0: none); lle_diff: lle minus the
    reference's, 1/s; section_err_x2_m: largest |x2 - x2_ref| over the kept section points (x2:
    the system's plotted coordinate);
    stop: the stop whose contacts are measured (``stop_impacts``);
    restitution, duration, peak force, penetration: over its complete contacts of the kept
    part; energy_residual_*: the period with the largest |residual| (``EnergyBalance``), in J
    and over that period's forcing work. NaN where not defined (no contact, no LLE, failed).
    """

    omega: float
    variant: str
    engine: str
    obstacle: str
    integrator: str
    dt: float
    status: str
    period: int
    lle: float
    lle_diff: float
    section_err_x2_m: float
    impacts_per_period: float
    restitution_mean: float
    restitution_min: float
    duration_mean_ms: float
    peak_force_max_kN: float
    penetration_max_mm: float
    energy_residual_J: float
    energy_residual_rel: float
    wall_time_s: float
    stop: str = ""  # last: files written before it was measured read back

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def measure(name: str, result: RunResult, reference: RunResult | None, stop: str | None = None) -> Row:
    """The ``Row`` of the finished run of variant ``name``; reference: the reference run at its omega;
    stop: whose contacts are measured (None: the system's first)."""
    c = result.config
    stop = measured_stop(c.make_system(), stop)
    j = c.make_system().plotted
    mujoco_model = ENGINE_KINDS[c.engine].mujoco_model
    nan = math.nan
    if result.failed:
        hits, balance = Impacts(*([np.zeros(0)] * 6)), EnergyBalance(*([np.zeros(0)] * 3))
    else:
        system = c.make_system()
        hits = stop_impacts(system, result.t, result.trajectory, result.force, stop or None)
        spp = len(result.t) // len(result.poincare)
        balance = energy_balance(system, c.omega, result.t, result.trajectory, spp)
    ref_ok = reference is not None and not reference.failed and not result.failed
    residual = balance.residual
    worst = int(np.argmax(np.abs(residual))) if residual.size else 0
    return Row(
        omega=c.omega,
        variant=name,
        engine=c.engine,
        obstacle=c.model.obstacle if mujoco_model else f"penalty-{c.obstacle_force}",
        integrator=c.model.integrator if mujoco_model else "exact",
        dt=result.dt,
        status="diverged" if result.failed else "ok",
        period=result.period,
        lle=nan if result.lle is None else result.lle,
        lle_diff=(result.lle - reference.lle) if ref_ok and None not in (result.lle, reference.lle) else nan,
        section_err_x2_m=float(np.abs(result.poincare[:, j] - reference.poincare[:, j]).max())
        if ref_ok
        else nan,
        impacts_per_period=len(hits) / c.periods,
        restitution_mean=float(hits.restitution.mean()) if len(hits) else nan,
        restitution_min=float(hits.restitution.min()) if len(hits) else nan,
        duration_mean_ms=1e3 * float(hits.duration.mean()) if len(hits) else nan,
        peak_force_max_kN=1e-3 * float(hits.peak_force.max()) if len(hits) else nan,
        penetration_max_mm=1e3 * float(hits.penetration.max()) if len(hits) else nan,
        energy_residual_J=float(residual[worst]) if residual.size else nan,
        energy_residual_rel=float(residual[worst] / balance.work[worst]) if residual.size else nan,
        wall_time_s=result.wall_time,
        stop=stop,
    )


def compare(
    omegas: Sequence[float],
    chosen: Mapping[str, Variant],
    *,
    system: str = SYSTEM,
    params: Parameters | None = None,
    transient: float | None = None,
    periods: int = 5,
    lyapunov_time: float = 100.0,
    initial_state: tuple[float, ...] | None = None,
    stop: str | None = None,
    on_run: Callable[[Row], None] | None = None,
    yes: bool = False,
) -> tuple[list[Row], dict[float, dict[str, RunResult]]]:
    """Run every variant at every omega (rad/s) from ``initial_state`` (None: rest) and measure it.

    system: a shipped system's name or a system file (default: the seed's oscillator); params:
    its parameters (None: the file's); stop: the stop whose contacts are measured (None: the first).

    Trajectories are sampled at every MuJoCo step (every REFERENCE_SAMPLE_DT s for
    the reference); ``lyapunov_time`` s of LLE averaging, 0 for none. The reference
    runs whether chosen or not (the differences need it). on_run(row) is called after
    each run. Refused before any work, as ``vibro compare`` refuses it: an estimated cost above an
    hour of one core (``vibro._plan.run_seconds``), unless ``yes``. Returns the rows and the runs, by
    omega then variant name.
    """
    params = params or load_system(system).parameters
    measured_stop(ImpactOscillator(load_system(system), params), stop)  # before any run
    everything = {REFERENCE: variants()[REFERENCE], **chosen}

    def config(omega: float, variant: Variant) -> RunConfig:
        exact = ENGINE_KINDS[variant.engine].exact
        return variant.config(
            omega,
            params,
            system=system,
            transient=transient,
            periods=periods,
            sample_dt=REFERENCE_SAMPLE_DT if exact else variant.model.timestep,
            lyapunov_time=lyapunov_time,
            initial_state=initial_state,
        )

    # the cost, from one config per variant (a run's length depends on omega only through its
    # periods), before the configs of every run
    everywhere = np.asarray(omegas, dtype=float)
    if everywhere.size:  # no omegas: no runs, nothing to refuse
        seconds = sum(float(run_seconds(config(omegas[0], v), everywhere).sum()) for v in everything.values())
        check_cost(seconds, "compare", yes=yes)
    configs = {}  # every run's config, and each run's length checked, before the first run
    for omega in omegas:
        for name, variant in everything.items():
            configs[omega, name] = run = config(omega, variant)
            check_steps(run, omega)
            check_trajectory_size(run)
    rows, runs = [], {}
    for omega in omegas:
        runs[omega] = {}
        for name in everything:
            runs[omega][name] = result = simulate(configs[omega, name])
            if name not in chosen:
                continue
            row = measure(name, result, runs[omega][REFERENCE], stop)
            rows.append(row)
            if on_run is not None:
                on_run(row)
    return rows, runs


# -- single impact ------------------------------------------------------------------------
SINGLE_IMPACT_TIME = 0.25  # s, simulated: 5 ms of approach, the contact (up to ~0.1 s), the rebound


def single_impact(
    variant: Variant, *, speed: float = 1.0, gap: float = 0.005, params: Parameters | None = None
) -> tuple[Impacts, np.ndarray, np.ndarray, np.ndarray]:
    """m2 alone (c2 = 1e-9 N/m, no forcing) starts ``gap`` m from the wall at ``speed`` m/s.

    Returns the impact, and the samples t (S,) s, state (S, 4), force (S,) N over
    SINGLE_IMPACT_TIME, one per MuJoCo step (every DEFAULT_DT s for the reference).
    m2 is free outside the contact, so v_in and v_out are the sampled velocities at
    the start and the end, exact whatever the sample spacing.
    """
    p = (params or paper_params()).replace(c2=1e-9, a1=0.0, a2=0.0)
    omega = 2 * np.pi / SINGLE_IMPACT_TIME  # a dummy excitation: one "period" is the experiment
    config = variant.config(omega, p)
    dt = DEFAULT_DT if ENGINE_KINDS[variant.engine].exact else variant.model.timestep
    samples = 4 * math.ceil(SINGLE_IMPACT_TIME / (4 * dt))
    engine = make_engine(config, np.array([omega]), samples_per_period=samples)
    state = np.array([[0.0, 0.0, p["B"] - gap, speed]])
    seg = engine.advance(state, np.zeros(1, dtype=np.int64), 4, samples=samples)
    if seg.failed[0]:
        raise VibroError(f"single impact, {variant.name}: {seg.reason[0]}")
    t = np.concatenate([[0.0], seg.t[0]])
    traj = np.concatenate([state, seg.state[0]])
    force = np.concatenate([[0.0], seg.force[0]])
    hit = impacts(t, traj, force, p["B"])
    if len(hit) == 1:
        hit = dataclasses.replace(hit, v_in=np.array([speed]), v_out=traj[-1:, 3].copy())
    return hit, t, traj, force


def damped_restitution(zeta: float) -> tuple[float, float]:
    """Restitution of a linear spring-damper contact with damping ratio zeta < 1.

    Returns (Kelvin-Voigt exp(-zeta pi / sqrt(1 - zeta^2)), the contact ending at
    r = 0 and pulling before it; no-tension, the contact ending once its force is 0,
    as MuJoCo's constraint force >= 0 does). They agree to O(zeta^2).
    """
    wd = math.sqrt(1 - zeta**2)  # damped frequency / natural frequency
    phase = math.pi - math.atan2(2 * zeta * wd, wd**2 - zeta**2)  # where stiffness r + damping v = 0
    v_out = math.exp(-zeta * phase / wd) * (math.cos(phase) - zeta / wd * math.sin(phase))
    return math.exp(-zeta * math.pi / wd), -v_out


def contact_time(params: Parameters) -> float:
    """Half period pi sqrt(m2 / c3) of m2 on the obstacle spring, s."""
    return math.pi * math.sqrt(params["m2"] / _oscillator(params).stops[0].stiffness)


# -- convergence --------------------------------------------------------------------------
def section_point(omega: float, *, params: Parameters | None = None, transient: float | None = None):
    """The reference's section point (1, 4) after ``transient`` s (None: the system's) from rest, and
    its quarter period (1,)."""
    engine = ReferenceEngine(_oscillator(params), [omega])
    transient = default_transient(engine.system) if transient is None else transient
    sec = stroboscopic(engine, np.zeros(engine.system.dim), transient=transient, periods=1)
    return sec.points[:, -1], sec.q0 + 4


def section_map_error(
    omega: float,
    point: np.ndarray,
    q0: np.ndarray,
    *,
    model: ModelOptions,
    params: Parameters | None = None,
    ctrl_phase: float = 0.0,
) -> float:
    """max |P_mujoco(p) - P(p)| (m, m/s) over one forcing period from the point p (1, 4) at q0 (1,).

    P is the exact section map (the reference): the error of one period of the
    integrator alone, from a state on the attractor.
    """
    system = _oscillator(params)
    exact = ReferenceEngine(system, [omega]).advance(point, q0, 4).last
    image = MujocoEngine(system, [omega], options=model, ctrl_phase=ctrl_phase).advance(point, q0, 4)
    if image.failed[0]:
        return math.nan
    return float(np.abs(image.last - exact).max())


def order(dts: np.ndarray, errors: np.ndarray, *, floor: float = 1e-12) -> float:
    """Least-squares slope of log(error) against log(dt) over the errors above ``floor``."""
    dts, errors = np.asarray(dts, dtype=float), np.asarray(errors, dtype=float)
    keep = np.isfinite(errors) & (errors > floor)
    if keep.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(dts[keep]), np.log(errors[keep]), 1)[0])


# -- classifications ----------------------------------------------------------------------
@dataclass(frozen=True)
class Agreement:
    """A sweep's coarse categories against the reference's, over the same omegas (n,).

    spurious_chaos: omegas (rad/s) chaotic in the sweep, periodic in the reference;
    lost_chaos: the other way round; same: share of omegas in the same category.
    """

    name: str
    same: float
    spurious_chaos: np.ndarray
    lost_chaos: np.ndarray
    chaotic: int
    failed: int


def agreement(name: str, result: SweepResult, reference: SweepResult) -> Agreement:
    """How ``result``'s classification (``vibro.sweeps.classify``) differs from ``reference``'s."""
    if not np.allclose(result.omega, reference.omega):
        raise VibroError(f"{name}: the sweeps have different omega grids")
    mine, ref = category(classify(result)), category(classify(reference))
    omega = result.omega
    return Agreement(
        name=name,
        same=float((mine == ref).mean()),
        spurious_chaos=omega[(mine == "chaotic") & (ref == "periodic")],
        lost_chaos=omega[(mine == "periodic") & (ref == "chaotic")],
        chaotic=int((mine == "chaotic").sum()),
        failed=int((mine == "failed").sum()),
    )


# -- output -------------------------------------------------------------------------------
TABLE_COLUMNS = (  # (field, header, format); "{x}" is the system's plotted coordinate
    ("omega", "omega", "{:.2f}"),
    ("variant", "variant", "{}"),
    ("period", "per", "{}"),
    ("lle", "LLE", "{:+.3f}"),
    ("lle_diff", "dLLE", "{:+.3f}"),
    ("section_err_x2_m", "|d{x}| m", "{:.1e}"),
    ("stop", "stop", "{}"),
    ("impacts_per_period", "imp/T", "{:.1f}"),
    ("restitution_mean", "e", "{:.4f}"),
    ("duration_mean_ms", "dur ms", "{:.2f}"),
    ("peak_force_max_kN", "Fmax kN", "{:.2f}"),
    ("penetration_max_mm", "pen mm", "{:.3f}"),
    ("energy_residual_rel", "dE/W", "{:+.1e}"),
    ("wall_time_s", "wall s", "{:.1f}"),
)


def format_table(rows: Sequence[Row], *, markdown: bool = False, plotted: str = "x2") -> str:
    """The rows as an aligned text table (or a markdown table); NaN as '-'. The section error is
    headed by the system's ``plotted`` coordinate (``SystemDescription.plotted``), the contact
    measures by the stop they are of (the "stop" column). A row whose run did not finish says so in
    its variant cell ("spring DIVERGED"), never reads like a measured one."""
    cells = [[h.format(x=plotted) for _, h, _ in TABLE_COLUMNS]]
    for row in rows:
        d = row.to_dict()
        if row.status != "ok":
            d["variant"] = f"{row.variant} {row.status.upper()}"
        cells.append([_cell(d[f], fmt) for f, _, fmt in TABLE_COLUMNS])
    if markdown:
        lines = ["| " + " | ".join(c) + " |" for c in cells]
        lines.insert(1, "|" + "---|" * len(TABLE_COLUMNS))
        return "\n".join(lines)
    widths = [max(len(r[i]) for r in cells) for i in range(len(TABLE_COLUMNS))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells)


def _cell(value, fmt: str) -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return "-"
    return fmt.format(value)


def write_csv(rows: Sequence[Row], path: Path | str) -> None:
    """All fields of the rows, one line each."""
    fields = [f.name for f in dataclasses.fields(Row)]
    try:
        with Path(path).open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            for row in rows:
                writer.writerow(row.to_dict())
    except OSError as exc:
        raise VibroError(f"out: cannot write {str(path)!r}: {exc.strerror}") from None


def read_csv(path: Path | str) -> list[Row]:
    """Rows written by ``write_csv``."""
    types = {f.name: f.type for f in dataclasses.fields(Row)}
    with Path(path).open(newline="") as f:
        return [
            Row(
                **{
                    k: (v if types[k] == "str" else int(v) if types[k] == "int" else float(v))
                    for k, v in d.items()
                }
            )
            for d in csv.DictReader(f)
        ]


def write_single_impacts(shots: Mapping[str, tuple], path: Path | str) -> None:
    """CSV of ``single_impact`` results (name -> (Impacts, t, state, force)): one line per variant."""
    try:
        with Path(path).open("w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["variant", "restitution", "duration_ms", "peak_force_kN", "penetration_mm"])
            for name, (hit, *_) in shots.items():
                if not len(hit):
                    writer.writerow([name, "", "", "", ""])
                    continue
                values = (hit.restitution[0], 1e3 * hit.duration[0], 1e-3 * hit.peak_force[0])
                writer.writerow([name, *(f"{v:.6g}" for v in values), f"{1e3 * hit.penetration[0]:.6g}"])
    except OSError as exc:
        raise VibroError(f"out: cannot write {str(path)!r}: {exc.strerror}") from None
