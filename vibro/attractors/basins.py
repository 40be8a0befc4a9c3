"""Basins of attraction: many initial states at each omega, each run to its attractor.

Two modes of one ``BasinConfig``:

- map: one omega, a 2-D grid of initial states over two state components (the other two
  fixed), ``vibro basins --omega W --grid x2=-0.05:0.03:0.001,v2=-0.5:0.5:0.01``;
- fractions: at each of several omegas, the same ``samples`` initial states drawn uniformly from
  a box (seeded: ``seed``), ``vibro basins --omega 4.3:4.7:0.02 --samples 64 --box ...``.

Every run is ``vibro.dynamics.settle.orbit_points`` from its own state at t = 0 (transient, kept periods,
periodic early stop, LLE over the kept part), with the sweep's options (``BasinConfig.sweep``),
in chunks of runs of one omega, one chunk per worker process, checkpointed and resumable like
the sweeps (``vibro.jobs.checkpoint.checkpointed``, ``in_processes``, ``write_npz``). The runs of each omega
are then grouped into attractors by ``vibro.attractors.identify.identify``; across omega they are matched
by ``vibro.attractors.identify.continue_attractors``.

State components are named x1, v1, x2, v2 (v = x'), in m and m/s.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vibro._files import read_npz, write_npz
from vibro._kinds import check_types
from vibro._plan import check_cost, check_range, sweep_seconds
from vibro._version import __version__, made_by
from vibro.attractors.identify import Identification, continue_attractors, identify
from vibro.dynamics.poincare import first_section, label_tolerance
from vibro.dynamics.simulate import make_engine
from vibro.engines.base import period
from vibro.errors import VibroError
from vibro.jobs.checkpoint import checkpointed, progress_bar, resumable
from vibro.jobs.pool import in_processes
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.result import ARRAYS, ChunkResult, PointArrays
from vibro.sweeps.run import chunk_result
from vibro.systems.oscillator import ImpactOscillator, component
from vibro.systems.scales import lle_tolerance, state_scale

# MuJoCo stepping of basin runs, s: Euler at 1e-4 around impacts, RK4 at 1e-2 in free flight
# (measured at omega = 4.46 on 256 runs: the period-1 points within 2.3e-5 of those at the
# sweeps' 3e-3 free-flight step, 2.3x faster); the sweeps' own (2.5e-5, 3e-3) is 5x slower
STEPPING = (1e-4, 1e-2)
CHUNK = 500  # runs per batch


@dataclass(frozen=True, kw_only=True)
class BasinConfig:
    """Initial states at each omega, and how each is run.

    sweep: the omegas (rad/s), the run (engine, parameters, stepping, transient s, periods) and
      the orbit options (``vibro.sweeps.config.SweepConfig``; its chunk is runs per batch, its
      run.initial_state the fixed state components, param unused; settle=True, as ``vibro
      basins`` sets it, runs each periodic run until it is within the label tolerance of its
      limit, which ``identify`` asks of an attractor's runs).
    axes: map mode, two (name, values) of state components (``vibro.systems.oscillator.component``):
      the grid, first along x.
    box: fractions mode, (name, low, high) per sampled component; samples, seed: how many states,
      drawn uniformly from the box by numpy's default_rng(seed), the same at every omega.
    """

    sweep: SweepConfig
    axes: tuple[tuple[str, tuple[float, ...]], ...] = ()
    box: tuple[tuple[str, float, float], ...] = ()
    samples: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        check_types(self)
        if self.sweep.param is not None:
            raise VibroError("param: basins sweep no parameter; give fixed --param NAME=VALUE")
        if bool(self.axes) == bool(self.box):
            raise VibroError("grid: give either --grid (a basin map) or --samples with --box (fractions)")
        if self.axes:
            if len(self.omega) != 1:
                raise VibroError(f"omega: a basin map is at one omega, got {len(self.omega)}")
            if len(self.axes) != 2:
                raise VibroError(f"grid: expected two state components, got {len(self.axes)}")
            for name, values in self.axes:
                component(self.system, name, "grid")
                if len(values) < 2:
                    raise VibroError(f"grid: {name} needs at least 2 values")
                if not np.isfinite(np.asarray(values, dtype=float)).all():
                    raise VibroError(f"grid: {name} needs finite values")
            if self.axes[0][0] == self.axes[1][0]:
                raise VibroError(f"grid: {self.axes[0][0]} twice; give two different components")
        else:
            if self.samples < 1:
                raise VibroError(f"samples: must be >= 1, got {self.samples}")
            if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
                raise VibroError(f"seed: must be an integer >= 0, got {self.seed!r}")
            names = [name for name, _, _ in self.box]
            for name, low, high in self.box:
                component(self.system, name, "box")
                if not (math.isfinite(low) and math.isfinite(high) and low < high):
                    raise VibroError(f"box: {name} needs finite low < high, got {low:g}:{high:g}")
            if len(set(names)) != len(names):
                raise VibroError(f"box: each component at most once, got {', '.join(names)}")
        runs = self.runs_per_omega * len(self.omega)
        check_range(runs, f"{runs} initial states", "grid" if self.axes else "samples")

    @property
    def omega(self) -> np.ndarray:
        return np.asarray(self.sweep.omega)

    @property
    def system(self) -> ImpactOscillator:
        return self.sweep.run.make_system()

    @property
    def runs_per_omega(self) -> int:
        if self.axes:
            return len(self.axes[0][1]) * len(self.axes[1][1])
        return self.samples

    @property
    def shape(self) -> tuple[int, int]:
        """(omegas, runs per omega)."""
        return (len(self.omega), self.runs_per_omega)

    def initial_states(self) -> np.ndarray:
        """(N, d) the initial states (q1, q1', ..., qN, qN') at t = 0, the same at every omega; a
        map's run j is grid point (j // nx, j % nx), row by the second axis, column by the first."""
        n = self.runs_per_omega
        system = self.system
        states = np.tile(np.array(self.sweep.run.initial_state, dtype=float), (n, 1))
        if self.axes:
            (a, xs), (b, ys) = self.axes
            x, y = np.meshgrid(xs, ys)
            states[:, component(system, a)], states[:, component(system, b)] = x.ravel(), y.ravel()
        else:
            rng = np.random.default_rng(self.seed)
            for name, low, high in self.box:
                states[:, component(system, name)] = rng.uniform(low, high, n)
        return states

    def to_dict(self) -> dict:
        return {
            "sweep": self.sweep.to_dict(),
            "axes": [[name, list(values)] for name, values in self.axes],
            "box": [list(b) for b in self.box],
            "samples": self.samples,
            "seed": self.seed,
        }

    @classmethod
    def from_dict(cls, d: dict) -> BasinConfig:
        return cls(
            sweep=SweepConfig.from_dict(d["sweep"]),
            axes=tuple((name, tuple(values)) for name, values in d["axes"]),
            box=tuple((name, float(lo), float(hi)) for name, lo, hi in d["box"]),
            samples=int(d["samples"]),
            seed=int(d["seed"]),
        )

    def fingerprint(self) -> str:
        """Hash of everything that determines the results (resume checks it)."""
        d = self.to_dict()
        d["sweep"].pop("chunk")
        d["sweep"].pop("nthread")
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class BasinTask:
    """One batch: runs ``runs`` (k,) of omega number ``row``."""

    row: int
    runs: np.ndarray

    @property
    def index(self) -> tuple:
        return (self.row, self.runs)


@dataclass(frozen=True, kw_only=True)
class BasinResult(PointArrays):
    """Every run's results: the ``PointArrays`` of G = (omegas, runs per omega)
    (``BasinConfig.shape``) with the configuration that made them; wall_time: s."""

    config: BasinConfig
    wall_time: float

    def identification(self, row: int) -> Identification:
        """The attractors of omega number ``row`` and each run's label (``vibro.attractors.identify``)."""
        sweep = self.config.sweep
        engine = make_engine(sweep.run, self.config.omega[row : row + 1], nthread=1)
        T = float(period(engine.omega)[0])
        start = first_section(engine.omega, sweep.run.transient)[0] * T / 4  # s, the latest kept start
        return identify(
            self.poincare[row],
            self.count[row],
            self.period[row],
            self.lle[row],
            self.status[row] != "ok",
            tol=label_tolerance(engine)[0],
            error=engine.section_tolerance[0],
            scale=state_scale(engine.system),
            T=T,
            lle_tol=lle_tolerance(engine.system),
            kept=self.sim_time[row] - start,
            min_time=sweep.min_time,
            plane=engine.system.plotted,
        )

    def identifications(self) -> list[Identification]:
        return [self.identification(row) for row in range(len(self.config.omega))]

    def steps(self) -> float:
        """Simulated seconds of all runs divided by each run's fine timestep: the equivalent
        uniform-dt steps (twins of the LLE not counted)."""
        return float(np.nansum(self.sim_time / self.dt))


def run_basins(
    config: BasinConfig,
    *,
    out: Path | str | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    yes: bool = False,
) -> BasinResult:
    """Run (or resume) every run of ``config`` on ``config.sweep.nthread`` cores, checkpointing
    ``out`` atomically as batches finish (like ``vibro.sweeps.run.run_sweep``). Refused before any
    work, as ``vibro basins`` refuses it: an ``out`` that exists, but with ``force`` or ``resume``;
    an estimated cost (``vibro._plan.sweep_seconds``) above an hour of one core, but with ``yes``."""
    if not isinstance(config, BasinConfig):
        raise VibroError(f"config: expected a BasinConfig, got {type(config).__name__}")
    seconds = sweep_seconds(config.sweep, config.runs_per_omega)
    check_cost(seconds, "basins", yes=yes)
    total = int(np.prod(config.shape))
    out = Path(out) if out is not None else None
    result = resumable(config, out, resume=resume, force=force, load=load_basins, empty=_empty, kind="basins")
    tasks = [
        BasinTask(row, runs[i : i + config.sweep.chunk])
        for row in range(len(config.omega))
        for runs in [np.flatnonzero(result.status[row] == "pending")]
        for i in range(0, len(runs), config.sweep.chunk)
    ]
    start = time.perf_counter() - result.wall_time
    done = total - sum(t.runs.size for t in tasks)
    bar = progress_bar(total, done, enabled=progress, desc="basins", estimate=seconds)

    def store(done: ChunkResult) -> None:
        nonlocal result
        result.store(done)
        result = dataclasses.replace(result, wall_time=time.perf_counter() - start)

    compute = functools.partial(compute_task, config, config.initial_states())
    results = in_processes(compute, tasks, bar, nthread=config.sweep.nthread, size=lambda t: t.runs.size)
    save = None if out is None else (lambda: save_basins(result, out))
    checkpointed(results, store=store, save=save, bar=bar)
    return result


def compute_task(
    config: BasinConfig,
    states: np.ndarray,
    task: BasinTask,
    *,
    nthread: int = 1,
    on_finish=None,
) -> ChunkResult:
    """The results of one batch: runs ``task.runs`` from states (N, 4), at omega number ``task.row``."""
    omega = np.full(task.runs.size, config.omega[task.row])
    run = config.sweep.run
    return chunk_result(
        config.sweep, task, run, omega, states[task.runs], nthread=nthread, on_finish=on_finish
    )


def _empty(config: BasinConfig) -> BasinResult:
    arrays = PointArrays.pending(config.shape, config.sweep.run.periods, config.sweep.run.dim)
    return BasinResult(config=config, wall_time=0.0, **arrays)


def attractor_arrays(found: list[Identification], ids: list[np.ndarray], dim: int) -> dict[str, np.ndarray]:
    """The attractors of every omega as flat arrays, A attractors in all: omega_index, id (the
    global id across omega), kind, period, lle (1/s), runs, fraction (A,); points (A, M, dim)
    NaN-padded section points, M the most points of one; and per omega the diverged and
    unsettled fractions (W,)."""
    atts = [
        (w, int(i), a, f.fractions[j])
        for w, (f, ids_w) in enumerate(zip(found, ids, strict=True))
        for j, (a, i) in enumerate(zip(f.attractors, ids_w, strict=True))
    ]
    m = max((len(a.points) for _, _, a, _ in atts), default=0)
    points = np.full((len(atts), m, dim), np.nan)
    for j, (_, _, a, _) in enumerate(atts):
        points[j, : len(a.points)] = a.points
    return {
        "attractor_omega_index": np.array([w for w, _, _, _ in atts], dtype=np.int64),
        "attractor_id": np.array([i for _, i, _, _ in atts], dtype=np.int64),
        "attractor_kind": np.array([a.kind for _, _, a, _ in atts], dtype="<U16"),
        "attractor_period": np.array([a.period for _, _, a, _ in atts], dtype=np.int64),
        "attractor_lle": np.array([a.lle for _, _, a, _ in atts]),
        "attractor_runs": np.array([a.runs for _, _, a, _ in atts], dtype=np.int64),
        "attractor_fraction": np.array([fr for _, _, _, fr in atts]),
        "attractor_points": points,
        "diverged_fraction": np.array([f.diverged for f in found]),
        "unsettled_fraction": np.array([f.unsettled for f in found]),
    }


def global_ids(result: BasinResult, found: list[Identification]) -> list[np.ndarray]:
    """Ids of each omega's attractors, matched across omega (``continue_attractors``)."""
    engine = make_engine(result.config.sweep.run, result.config.omega[:1], nthread=1)
    return continue_attractors([f.attractors for f in found], scale=state_scale(engine.system))


def save_basins(result: BasinResult, path: Path | str) -> None:
    """Write the runs, the labels and the attractors atomically (.npz, ``meta`` JSON with the
    configuration, the seed and the version). labels: G, each run's attractor index at its omega
    (or ``vibro.attractors.identify.DIVERGED`` / ``UNSETTLED``; -3 not run yet); for a map also
    label_grid (ny, nx) and the two axes."""
    cfg = result.config
    done = ~(result.status == "pending").any(axis=1)
    found = [result.identification(w) if done[w] else None for w in range(len(cfg.omega))]
    labels = np.full(cfg.shape, -3, dtype=np.int64)
    for w, f in enumerate(found):
        if f is not None:
            labels[w] = f.labels
    complete = [f for f in found if f is not None]
    arrays = {
        "omega": cfg.omega,
        "initial_states": cfg.initial_states(),
        "labels": labels,
        **result.arrays(),
    }
    if len(complete) == len(found):
        arrays |= attractor_arrays(complete, global_ids(result, complete), cfg.sweep.run.dim)
    if cfg.axes:
        (a, xs), (b, ys) = cfg.axes
        arrays |= {"label_grid": labels[0].reshape(len(ys), len(xs)), a: np.asarray(xs), b: np.asarray(ys)}
    meta = {
        "config": cfg.to_dict(),
        "fingerprint": cfg.fingerprint(),
        "seed": cfg.seed if cfg.box else None,
        "version": __version__,
        "made_by": made_by(),
        "wall_time": result.wall_time,
    }
    write_npz(Path(path), arrays | {"meta": np.array(json.dumps(meta))})


def load_basins(path: Path | str) -> BasinResult:
    """Read a basins file: the runs with the configuration that made them."""
    a = read_npz(path, "basins file", ARRAYS)
    try:
        meta = a["meta"]
        config = BasinConfig.from_dict(meta["config"])
        result = BasinResult(config=config, wall_time=float(meta["wall_time"]), **PointArrays.read(a))
        if result.status.shape != config.shape:
            raise ValueError("array shapes do not match the configuration")
        return result
    except (ValueError, KeyError, TypeError, OverflowError) as exc:
        raise VibroError(f"basins file {str(path)!r}: corrupt or not a vibro basins file ({exc})") from None
