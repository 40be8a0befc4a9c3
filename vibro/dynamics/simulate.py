"""One run at one excitation frequency: the kept trajectory, its section points, its LLE.

``RunConfig`` holds everything that determines a run, so that a saved run
(``save_run``) can be reproduced from its file (``load_run`` + ``simulate``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from vibro._files import read_npz
from vibro._kinds import check_types
from vibro._plan import check_periods, check_steps, check_trajectory_size
from vibro._version import __version__, made_by
from vibro.dynamics import lyapunov
from vibro.dynamics.poincare import detect_period, label_tolerance, stroboscopic
from vibro.engines.base import Engine, period
from vibro.engines.mujoco.engine import sampled_stepping
from vibro.engines.mujoco.mjcf import system_stepping
from vibro.engines.mujoco.options import ModelOptions, check_stops
from vibro.engines.registry import ENGINE_KINDS, ENGINES, EngineKind
from vibro.errors import VibroError, VibroWarning
from vibro.systems.description import Parameters, SystemDescription, parse_system
from vibro.systems.oscillator import OBSTACLE_FORCES, ImpactOscillator, omega_to_speed
from vibro.systems.registry import load_system
from vibro.systems.scales import default_transient, fastest_rate

if TYPE_CHECKING:
    import xarray
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

LYAPUNOV_METHODS = ("benettin", "tangent")
MAX_STEP_PHASE = 1.0  # rad: MuJoCo's step times the system's fastest rate, at most
WARN_STEP_RATIO = 10.0  # a MuJoCo step this many times the system's own is warned about
DEFAULT_LYAPUNOV_TIME = 200.0  # s, averaging time of the LLE when one is asked for (``--lyapunov``)


@dataclass(frozen=True, kw_only=True)
class RunConfig:
    """Everything that determines one run. Times in s, omega in rad/s.

    transient: seconds discarded before the first kept section point; None for the system's
      (``vibro.systems.scales.default_transient``).
    periods: kept section points (forcing periods).
    sample_dt: spacing of the kept trajectory samples, s (rounded to T / 4m).
    lyapunov_time: seconds over which the LLE is averaged, 0 for no LLE.
    system: a shipped system's name (``vibro.systems.registry.SYSTEM_FILES``) or a system file's path.
    description: the parsed system file; None reads ``system`` (a saved run carries its own).
    params: the system's parameters (``Parameters``); None for the file's defaults.
    initial_state: (d,) state at t = 0, m and m/s; None for rest.
    model: MuJoCo's options; its timestep None is the system's
      (``vibro.engines.mujoco.mjcf.system_stepping``).
    coarse_dt: MuJoCo's free-flight step for impact-refined stepping (``MujocoEngine``), s, of
      the transient and the LLE (the sweeps' stepping); the sampled kept part is stepped at
      model.timestep throughout, so that every impact is sampled densely. None: dt throughout;
      "auto": the system's, where it is coarser than dt (3e-3 s for the paper's oscillator).

    The defaults are the CLI's: ``RunConfig(omega=6)`` is ``vibro simulate --omega 6``.
    """

    system: str = "vibro-impact"
    engine: str = "mujoco"
    omega: float = 1.3
    description: SystemDescription | None = None
    params: Parameters | None = None
    model: ModelOptions = field(default_factory=ModelOptions)
    coarse_dt: float | str | None = "auto"
    obstacle_force: str = "offset"
    transient: float | None = None
    periods: int = 20
    sample_dt: float = 1e-3
    lyapunov_time: float = 0.0
    lyapunov_method: str = ""  # "" = the engine's default (``EngineKind.lyapunov_method``)
    initial_state: tuple[float, ...] | None = None
    model_path: str | None = None

    def __post_init__(self) -> None:
        check_types(self)
        if self.description is None:
            object.__setattr__(self, "description", load_system(self.system))
        if self.params is None:
            object.__setattr__(self, "params", self.description.parameters)
        elif (
            not isinstance(self.params, Parameters) or self.params.names != self.description.parameters.names
        ):
            raise VibroError(
                f"params: {self.system} needs its parameters {self.description.parameters.names}"
            )
        dim = 2 * len(self.description.masses)
        system = self.make_system()
        if self.transient is None:
            object.__setattr__(self, "transient", default_transient(system))
        if self.model.timestep is None or self.coarse_dt == "auto":
            dt, coarse = default_stepping(system, self.model.timestep, self.coarse_dt)
            object.__setattr__(self, "model", dataclasses.replace(self.model, timestep=dt))
            object.__setattr__(self, "coarse_dt", coarse)
        if self.initial_state is None:
            object.__setattr__(self, "initial_state", (0.0,) * dim)
        _choice("engine", self.engine, ENGINES)
        _choice("obstacle-force", self.obstacle_force, OBSTACLE_FORCES)
        if self.lyapunov_method:
            _choice("lyapunov-method", self.lyapunov_method, LYAPUNOV_METHODS)
        _positive("omega", self.omega, "rad/s")
        _positive("sample-dt", self.sample_dt, "s")
        _nonnegative("transient", self.transient, "s")
        _nonnegative("lyapunov-time", self.lyapunov_time, "s")
        if self.coarse_dt is not None and not (
            isinstance(self.coarse_dt, (int, float))
            and math.isfinite(self.coarse_dt)
            and self.coarse_dt >= self.model.timestep
        ):
            raise VibroError(f"coarse-dt: must be >= dt = {self.model.timestep:g} s, got {self.coarse_dt}")
        check_periods(self.periods)
        object.__setattr__(self, "initial_state", tuple(self.initial_state))
        if len(self.initial_state) != dim or not all(map(math.isfinite, self.initial_state)):
            labels = ",".join(self.make_system().state_labels)
            raise VibroError(
                f"initial-state: expected {dim} finite numbers {labels}, got {self.initial_state}"
            )
        kind = ENGINE_KINDS[self.engine]
        if kind.mujoco_model:
            self._check_step(system)
            check_stops(self.model, self.description.stop_names)
        if kind.mujoco_model and self.obstacle_force != "offset":
            others = _engines(lambda k: not k.mujoco_model)
            raise VibroError(
                f"obstacle-force: {kind.title}'s stops push with stiffness (d - gap); "
                f"{self.obstacle_force!r} needs --engine {others}"
            )
        if self.lyapunov_method and self.lyapunov_method not in kind.lyapunov_methods:
            others = _engines(lambda k: self.lyapunov_method in k.lyapunov_methods)
            raise VibroError(
                f"lyapunov-method: {self.lyapunov_method!r} needs --engine {others}; "
                f"use {kind.lyapunov_method}"
            )

    def _check_step(self, system: ImpactOscillator) -> None:
        """MuJoCo's step against the system's fastest rate: refused where it cannot resolve it, or
        warned about far above the system's."""
        dt, rate = self.model.timestep, fastest_rate(system)
        own = system_stepping(system)[0]
        if dt * rate > MAX_STEP_PHASE:
            raise VibroError(
                f"dt: {dt:g} s cannot resolve the system's fastest rate {rate:.3g} 1/s (its stops); "
                f"at most {MAX_STEP_PHASE / rate:.2g} s (the system's own: {own:.2g} s)"
            )
        if dt > WARN_STEP_RATIO * own:
            warnings.warn(
                f"dt = {dt:g} s is {dt / own:.0f}x the system's step {own:.2g} s: its labels may be the "
                "step's discretisation error, not dynamics",
                VibroWarning,
                stacklevel=2,  # the config's __init__: one warning however often it is rebuilt
            )

    @property
    def method(self) -> str:
        """The LLE method used."""
        return self.lyapunov_method or ENGINE_KINDS[self.engine].lyapunov_method

    @property
    def dim(self) -> int:
        """The state dimension 2N."""
        return 2 * len(self.description.masses)

    def make_system(self) -> ImpactOscillator:
        """The system with these parameters and obstacle force."""
        return ImpactOscillator(self.description, self.params, self.obstacle_force)

    @property
    def speed(self) -> float | None:
        """Speed omega L / (2 pi), m/s, for a system whose base has a wavelength L; else None."""
        wavelength = self.make_system().wavelength
        return None if wavelength is None else float(omega_to_speed(self.omega, wavelength))

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["description"] = self.description.to_dict()
        d["params"] = self.params.to_dict()
        d["model"] = json.loads(json.dumps(dataclasses.asdict(self.model)))  # as a file holds it
        d["initial_state"] = list(self.initial_state)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> RunConfig:
        """The config ``to_dict`` wrote; files from before system files name their system only."""
        d = dict(d)
        d.setdefault("system", "vibro-impact")
        if d.get("description") is not None:
            d["description"] = parse_system(d["description"], f"system {d['system']} (saved)")
        else:
            d["description"] = load_system(d["system"])
        d["params"] = d["description"].parameters.replace(**d["params"])
        d["model"] = ModelOptions(**d["model"])
        d["initial_state"] = tuple(d["initial_state"])
        return cls(**d)


@dataclass(frozen=True)
class RunResult:
    """A finished run.

    t: (S,) kept trajectory times, s; trajectory: (S, 4); force: (S,) obstacle force, N.
    section_t: (P,) section times, s; poincare: (P, d) section points (q1, q1', ..., qN, qN').
    lle: 1/s or None; lle_running: (m,) running estimate after each period, or empty.
    period: period of the section points (``vibro.dynamics.poincare.detect_period`` at the engine's label
      tolerance), 0 for none.
    dt: timestep the engine used, s (the reference is exact: NaN).
    """

    config: RunConfig
    t: np.ndarray
    trajectory: np.ndarray
    force: np.ndarray
    section_t: np.ndarray
    poincare: np.ndarray
    lle: float | None
    lle_running: np.ndarray
    period: int
    dt: float
    failed: bool
    reason: str
    wall_time: float

    def save(self, path: Path | str) -> None:
        """Write the run to ``path`` (.npz, ``save_run``); ``vibro.load`` reads it back."""
        save_run(self, path)

    def plot(self, *, ax: Axes | None = None) -> Figure:
        """The trajectory on the plotted coordinate's plane with the section points, into ``ax``
        (None: a new Figure). Returns the Figure."""
        from vibro.plots.results import section_plot

        return section_plot(self, ax=ax)

    def to_xarray(self) -> xarray.Dataset:
        """The run as an ``xarray.Dataset`` (the ``xarray`` extra): the trajectory over time (s),
        the section points over section time, the state named by the system's labels."""
        import xarray

        labels = list(self.config.make_system().state_labels)
        return xarray.Dataset(
            {
                "trajectory": (("time", "state"), self.trajectory),
                "force": ("time", self.force, {"units": "N"}),
                "poincare": (("section_time", "state"), self.poincare),
            },
            coords={
                "time": ("time", self.t, {"units": "s"}),
                "section_time": self.section_t,
                "state": labels,
            },
            attrs={
                "config": json.dumps(self.config.to_dict()),
                "period": self.period,
                "lle": self.lle or np.nan,
            },
        )

    def summary(self) -> dict:
        """JSON-ready summary: parameters, section points, LLE, status."""
        mujoco_model = ENGINE_KINDS[self.config.engine].mujoco_model
        return {
            "system": self.config.system,
            "engine": self.config.engine,
            "obstacle": self.config.model.obstacle if mujoco_model else None,
            "obstacle_force": self.config.obstacle_force,
            "omega": self.config.omega,
            "speed": self.config.speed,
            "dt": None if math.isnan(self.dt) else self.dt,
            "integrator": self.config.model.integrator if mujoco_model else None,
            "status": "diverged" if self.failed else "ok",
            "reason": self.reason,
            "poincare": [] if self.failed else self.poincare.tolist(),
            "period": self.period,
            "lle": self.lle,
            "lle_method": self.config.method if self.config.lyapunov_time > 0 else None,
            "wall_time": round(self.wall_time, 3),
            "config": self.config.to_dict(),
            "version": __version__,
            "made_by": made_by(),
        }


def default_stepping(
    system: ImpactOscillator, dt: float | None, coarse_dt: float | str | None
) -> tuple[float, float | None]:
    """(dt, coarse dt or None), s: dt None takes the system's (``system_stepping``); coarse_dt
    "auto" takes the system's where it is coarser than dt (else no coarse step)."""
    default_dt, default_coarse = system_stepping(system)
    dt = default_dt if dt is None else dt
    if coarse_dt == "auto":
        coarse_dt = default_coarse if default_coarse is not None and default_coarse > dt else None
    return dt, coarse_dt


def make_engine(
    config: RunConfig,
    omega: np.ndarray,
    *,
    samples_per_period: int = 4,
    nthread: int = 0,
) -> Engine:
    """The engine ``config`` names, for frequencies omega (n,); nthread: MuJoCo's batch threads
    (0: all cores)."""
    return ENGINE_KINDS[config.engine].build(config.make_system(), omega, config, samples_per_period, nthread)


def sampled_engines(config: RunConfig, sample_dt: float) -> tuple[Engine, Engine, int]:
    """(engine of the kept samples, engine of the transient and the LLE, samples per period) of
    ``config`` at its omega, sampled every ~sample_dt s.

    The samples fall every ``stride`` MuJoCo steps, so that the sampling leaves dt almost as asked;
    free flight between them in coarse steps where the run has them (``sampled_stepping``).
    """
    omega = np.array([config.omega])
    T = float(period(omega)[0])
    dt = config.model.timestep
    stride = max(1, round(sample_dt / dt))
    spp, coarse = sampled_stepping(T, dt, stride, config.coarse_dt)
    engine = make_engine(dataclasses.replace(config, coarse_dt=coarse), omega, samples_per_period=spp)
    return engine, make_engine(config, omega), spp


def simulate(config: RunConfig) -> RunResult:
    """Run ``config``: transient, kept periods sampled every ~sample_dt, optional LLE."""
    check_steps(config, config.omega)
    check_trajectory_size(config)
    start = time.perf_counter()
    omega = np.array([config.omega])
    T = float(period(omega)[0])
    engine, refined, spp = sampled_engines(config, config.sample_dt)
    state0 = np.array(config.initial_state, dtype=float)
    sec = stroboscopic(
        engine,
        state0,
        transient=config.transient,
        periods=config.periods,
        samples_per_period=spp,
        transient_engine=refined,
    )
    traj = sec.trajectory
    failed, reason = bool(sec.failed[0]), str(sec.reason[0])
    lle, running = None, np.zeros(0)
    if config.lyapunov_time > 0 and not failed:
        periods = max(1, math.ceil(config.lyapunov_time / T))
        q_end = sec.q0 + 4 * config.periods
        method = config.lyapunov_method or None
        result = lyapunov.lyapunov(refined, sec.points[:, -1], q_end, periods, method=method)
        running = result.running[0]
        if result.failed[0]:
            failed, reason = True, str(result.reason[0])
        else:
            lle = float(result.lle[0])
    period_found = int(detect_period(sec.points[0], tol=label_tolerance(engine)[0])) if not failed else 0
    return RunResult(
        config=config,
        t=traj.t[0],
        trajectory=traj.state[0],
        force=traj.force[0],
        section_t=sec.t[0],
        poincare=sec.points[0],
        lle=lle,
        lle_running=running,
        period=period_found,
        dt=float(engine.dt[0]),
        failed=failed,
        reason=reason,
        wall_time=time.perf_counter() - start,
    )


def save_run(result: RunResult, path: Path | str) -> None:
    """Write the run to ``path`` (.npz): arrays plus a ``meta`` JSON with its config."""
    path = Path(path)
    meta = result.summary()
    del meta["poincare"]
    try:
        with path.open("wb") as f:
            np.savez_compressed(
                f,
                t=result.t,
                trajectory=result.trajectory,
                force=result.force,
                section_t=result.section_t,
                poincare=result.poincare,
                lle=np.nan if result.lle is None else result.lle,
                lle_running=result.lle_running,
                meta=json.dumps(meta),
            )
    except OSError as exc:
        raise VibroError(f"out: cannot write {str(path)!r}: {exc.strerror}") from None


def load_run(path: Path | str) -> RunResult:
    """Read a saved run, with the config that made it (``simulate(result.config)`` reruns it)."""
    a = read_npz(path, "run file")
    try:
        meta = a.pop("meta")
        config = RunConfig.from_dict(meta["config"])
        lle = float(a["lle"])
        failed = meta["status"] != "ok"
        if "period" in meta:
            found = int(meta["period"])
        else:  # a file of vibro 0.1, which did not record it
            tol = label_tolerance(make_engine(config, np.array([config.omega])))[0]
            found = 0 if failed else int(detect_period(a["poincare"], tol=tol))
        return RunResult(
            config=config,
            t=a["t"],
            trajectory=a["trajectory"],
            force=a["force"],
            section_t=a["section_t"],
            poincare=a["poincare"],
            lle=None if math.isnan(lle) else lle,
            lle_running=a["lle_running"],
            period=found,
            dt=math.nan if meta["dt"] is None else float(meta["dt"]),
            failed=failed,
            reason=str(meta["reason"]),
            wall_time=float(meta["wall_time"]),
        )
    except (ValueError, KeyError, TypeError, OverflowError) as exc:
        raise VibroError(f"run file {str(path)!r}: corrupt or not a vibro run ({exc})") from None


def _engines(accepts: Callable[[EngineKind], bool]) -> str:
    """The names of the engines that ``accepts``, for error messages."""
    return ", ".join(name for name, kind in ENGINE_KINDS.items() if accepts(kind))


def _choice(name: str, value: str, accepted: tuple[str, ...]) -> None:
    if value not in accepted:
        raise VibroError(f"{name}: unknown {value!r}; accepted: {', '.join(accepted)}")


def _positive(name: str, value: float, unit: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise VibroError(f"{name}: must be a finite number > 0 {unit}, got {value}")


def _nonnegative(name: str, value: float, unit: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise VibroError(f"{name}: must be a finite number >= 0 {unit}, got {value}")
