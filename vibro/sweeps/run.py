"""Parameter sweeps: Poincaré points and LLE over omega (and one more parameter).

A sweep runs in chunks of frequencies, each chunk one batched engine, one chunk
per core in worker processes (``run_sweep``). Each simulation advances one
forcing period per engine call, so the driver can stop it early:

- transient: at most ``transient`` s; it ends early once the last 4k section
  points repeat with some period k <= 8 to ``tol`` (a fraction of the system's
  state scale, ``vibro.systems.base.state_scale``);
- kept part: ``periods`` points; a run whose points repeat so and that has
  kept at least ``min_points`` points and ``min_time`` seconds (so that its LLE
  is averaged over both) stops there, its remaining points NaN;
- extension: a run still undecided after ``periods`` points (no period over them to
  the label tolerance, and an LLE so far <= the chaos threshold (``lle_tolerance``), so not
  chaotic) goes on, keeping its latest ``periods`` points, until they repeat to the
  label tolerance, its LLE passes the threshold after ``min_time`` s kept, or it has run
  ``extend`` x ``periods`` periods. Near a bifurcation an orbit converges at a rate -> 0:
  without this, a slowly converging period-2 orbit is labelled quasi-periodic (measured: the
  exact engine at omega = 2.82, 4.10 rad/s). Needs the LLE and the early stop. An LLE over
  less than ``min_time`` s does not make a run chaotic: at omega = 6 rad/s (20 s transient),
  21 of 441 basin runs had an LLE of +0.024 - +0.028 1/s over 10 kept periods; kept on, all
  21 settle on the period-1 orbit by 96 s, their LLE -0.13 - -0.15 1/s;
- settle (the basins): a periodic run stops, early or in the extension, only once its
  estimated distance to its limit (``vibro.dynamics.poincare.distance_to_limit``, contracting at its LLE
  so far plus the chaos threshold) is within the label tolerance, which ``vibro.attractors.identify``
  asks of an attractor's runs. Points that repeat to a tolerance per return bound their
  distance only through the contraction: at omega = 2.76 rad/s (multiplier -0.896), 301 of 441
  basin runs stopped as period-2 at 1e-6 m, alternating about the period-1 point, with no
  bound on how far off; settling kept them 3 % longer (168 -> 173 s simulated per run).

The period label is the smallest k whose points repeat to the label tolerance
(``vibro.dynamics.poincare.label_tolerance``: never below the engine's own error), over the
latest ``periods`` points, or, for a run that stopped early, over the points that
stopped it (so a period found by the early stop is never lost); then the shortest
period its latest 4k points show, if shorter. A period-1 orbit with a multiplier
near -1 converges alternating: over a window its points repeat with period 2 well
before they do with period 1 (measured at omega = 2.10, 2.12 rad/s: mu ~ -0.92). The LLE is the
engine's default method (``vibro.dynamics.lyapunov``) averaged over all kept periods. A run's result
depends only on its own configuration: not on the other runs of its chunk, the
chunk size or the thread count. Results are written to the output file after
every chunk, so an interrupted sweep keeps what it finished and ``resume``
continues it.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vibro._files import check_output, read_npz
from vibro._version import RESUMABLE_WITH, __version__, made_by
from vibro.dynamics.lyapunov import DEFAULT_D0, average, perturbations
from vibro.dynamics.poincare import detect_period, distance_to_limit, first_section, label_tolerance
from vibro.dynamics.simulate import RunConfig, make_engine
from vibro.engines.base import Engine, period
from vibro.engines.mujoco.options import SWEEP_PREFIX, SWEEPABLE, with_setting
from vibro.engines.registry import ENGINE_KINDS
from vibro.errors import VibroError
from vibro.systems.scales import default_min_time, lle_tolerance, state_scale

if TYPE_CHECKING:
    import xarray
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

MAX_POINTS_WITHOUT_YES = 10**6
MAX_RANGE = 10**7  # values in one start:stop:step range
MAX_RESULT_BYTES = 2**31  # the section points a sweep may hold in memory (points x periods x state)
EARLY_STOP_PERIOD = 8  # longest period that stops a run early
EARLY_STOP_REPEATS = 3  # ... once its last 4k points repeat with period k
# ... to this fraction of the state scale (1e-9 m for the paper's oscillator)
EARLY_STOP_RTOL = 3.4e-8
EXTEND = 8  # undecided runs go on to this many times ``periods`` at most
SWEEP_PERIODS = 100  # section points a sweep keeps per point at most (``vibro.sweeps.run``, ``vibro sweep``)
CHUNK_SPREAD = 1.25  # largest omega ratio within a chunk
CHECKPOINT_SECONDS = 5.0  # the longest a kill can lose (a grid of 10^5 points is a big file)
STATUS = ("pending", "ok", "diverged", "error")


def parse_range(text: str, *, name: str) -> np.ndarray:
    """``start:stop:step`` (stop included within rounding), or one number, or a comma list."""
    try:
        if ":" in text:
            start, stop, step = (float(v) for v in text.split(":"))
            if not all(map(math.isfinite, (start, stop, step))):
                raise VibroError(f"{name}: range {text!r} must be finite")
            if step <= 0:
                raise VibroError(f"{name}: step must be > 0 in start:stop:step, got {step:g}")
            if stop < start:
                raise VibroError(f"{name}: range {text!r} is inverted (stop < start)")
            count = math.floor((stop - start) / step + 1e-9) + 1
            if count > MAX_RANGE:
                raise VibroError(f"{name}: range {text!r} has {count:.3g} values; at most {MAX_RANGE:.0e}")
            return start + step * np.arange(count)
        values = np.array([float(v) for v in text.split(",")])
    except VibroError:  # a VibroError is a ValueError: its own message stands
        raise
    except (ValueError, OverflowError):
        raise VibroError(f"{name}: expected start:stop:step or a list of numbers, got {text!r}") from None
    if values.size == 0 or not np.isfinite(values).all():
        raise VibroError(f"{name}: expected finite numbers, got {text!r}")
    return values


@dataclass(frozen=True, kw_only=True)
class SweepConfig:
    """A 1-D sweep over omega (rad/s), or 2-D over omega x ``param``.

    run: everything else about each run (system, engine, parameters, model, coarse_dt,
      transient s, periods = the most points kept); its omega is ignored.
    lyapunov: compute the LLE at every point.
    early_stop, tol (a fraction of the state scale), min_points, min_time (s; None: the system's,
      ``vibro.systems.scales.default_min_time``, 30 s for the seed's oscillator): the periodic early
      stop; extend: the longest extension of undecided runs, in multiples of ``run.periods``
      (1: none); settle: periodic runs stop only once within the label tolerance of their
      limit (module docstring).
    follow: None, or "up" / "down": a hysteresis sweep (``vibro.sweeps.hysteresis``), each omega in
      that order starting from the previous one's final state.
    chunk: frequencies per batch; nthread: cores (0: all): worker processes, or the batch's
      threads when there is one chunk. Neither changes results, and neither is part of the
      ``fingerprint``.
    """

    run: RunConfig
    omega: tuple[float, ...]
    param: str | None = None
    values: tuple[float, ...] = ()
    lyapunov: bool = False
    early_stop: bool = True
    tol: float = EARLY_STOP_RTOL
    min_points: int = 8
    min_time: float | None = None
    extend: int = EXTEND
    settle: bool = False
    follow: str | None = None
    chunk: int = 64
    nthread: int = 0
    d0: float = DEFAULT_D0

    def __post_init__(self) -> None:
        omega = np.asarray(self.omega, dtype=float)
        if omega.size == 0:
            raise VibroError("omega: the range is empty")
        if not (np.isfinite(omega).all() and (omega > 0).all()):
            raise VibroError("omega: every value must be a finite number > 0 rad/s")
        names = self.run.params.names
        if self.param is not None:
            setting = self.param.startswith(SWEEP_PREFIX)
            if setting and not ENGINE_KINDS[self.run.engine].mujoco_model:
                raise VibroError(f"param {self.param}: a MuJoCo setting needs --engine mujoco")
            if not setting and self.param not in names:
                raise VibroError(
                    f"param {self.param}: unknown parameter; accepted: {', '.join(names)}, "
                    f"or {', '.join(SWEEP_PREFIX + n for n in SWEEPABLE)}"
                )
            if len(self.values) == 0:
                raise VibroError(f"param {self.param}: the range is empty")
            for v in self.values:  # each value must make a valid run
                self.run_at(float(v))
        if not (self.tol > 0 and math.isfinite(self.tol)):
            raise VibroError(f"tol: must be > 0, got {self.tol}")
        if self.min_points < 1:
            raise VibroError(f"min-points: must be >= 1, got {self.min_points}")
        if self.min_time is None:
            object.__setattr__(self, "min_time", default_min_time(self.run.make_system()))
        if not (math.isfinite(self.min_time) and self.min_time >= 0):
            raise VibroError(f"min-time: must be >= 0 s, got {self.min_time}")
        if self.follow not in (None, "up", "down"):
            raise VibroError(f"follow: {self.follow!r}; accepted: up, down")
        if self.follow and self.param is not None:
            raise VibroError("follow: a hysteresis sweep is 1-D (omega only); drop the --param range")
        if self.extend < 1:
            raise VibroError(f"extend: must be >= 1 (1: no extension), got {self.extend}")
        if self.chunk < 1:
            raise VibroError(f"chunk: must be >= 1, got {self.chunk}")
        if self.nthread < 0:
            raise VibroError(f"threads: must be >= 0 (0: all cores), got {self.nthread}")

        self.run.check_steps(float(omega.min()))
        size = math.prod(self.shape) * self.run.periods * self.run.dim * 8
        if size > MAX_RESULT_BYTES:
            raise VibroError(
                f"periods: {math.prod(self.shape)} points x {self.run.periods} periods is "
                f"{size / 2**30:.3g} GiB of section points; at most {MAX_RESULT_BYTES / 2**30:g} GiB"
            )

    def run_at(self, value: float) -> RunConfig:
        """The run of one value of the second axis: a system parameter, or a MuJoCo setting
        (``mujoco.NAME``, ``vibro.engines.mujoco.options.with_setting``); checked like any RunConfig."""
        if self.param.startswith(SWEEP_PREFIX):
            model = with_setting(self.run.model, self.param.removeprefix(SWEEP_PREFIX), value)
            return dataclasses.replace(self.run, model=model)
        return dataclasses.replace(self.run, params=self.run.params.replace(**{self.param: value}))

    @property
    def param_unit(self) -> str:
        """The unit of the second axis ('' if none or dimensionless)."""
        if self.param is None:
            return ""
        if self.param.startswith(SWEEP_PREFIX):
            return SWEEPABLE.get(self.param.removeprefix(SWEEP_PREFIX), "")
        return self.run.description.unit(self.param)

    @property
    def shape(self) -> tuple[int, ...]:
        """(n,) for 1-D, (m, n) for 2-D: m values of ``param`` by n omegas."""
        n = len(self.omega)
        return (len(self.values), n) if self.param else (n,)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["run"] = self.run.to_dict()
        d["omega"], d["values"] = list(self.omega), list(self.values)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> SweepConfig:
        d, run = dict(d), dict(d["run"])
        if "coarse_dt" in d:  # written before coarse_dt moved into the run config
            run["coarse_dt"] = d.pop("coarse_dt")
        d.setdefault("extend", 1)  # written before undecided runs were extended
        d.setdefault("follow", None)
        d["run"] = RunConfig.from_dict(run)
        d["omega"], d["values"] = tuple(d["omega"]), tuple(d["values"])
        return cls(**d)

    def fingerprint(self) -> str:
        """Hash of everything that determines the results (resume checks it)."""
        d = self.to_dict()
        d.pop("chunk")
        d.pop("nthread")
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SweepResult:
    """Sweep results; grid shape G = (n,) or (m, n) (``SweepConfig.shape``).

    poincare: G + (k, d) section points (q1, q1', ..., qN, qN'), NaN-padded.
    count: G, points kept; lle: G, 1/s (NaN when not computed or failed).
    status: G, one of STATUS; message: G, why a point failed.
    period: G, detected period k (0: none found).
    dt: G, timestep used (s; NaN for the exact reference); wall: G, s per chunk share.
    """

    config: SweepConfig
    poincare: np.ndarray
    count: np.ndarray
    lle: np.ndarray
    status: np.ndarray
    message: np.ndarray
    period: np.ndarray
    dt: np.ndarray
    sim_time: np.ndarray
    wall_time: float

    @property
    def omega(self) -> np.ndarray:
        return np.asarray(self.config.omega)

    def save(self, path: Path | str) -> None:
        """Write the sweep to ``path`` (.npz, ``save_sweep``); ``vibro.load`` reads it back."""
        save_sweep(self, path)

    def to_xarray(self) -> xarray.Dataset:
        """The results as an ``xarray.Dataset`` (the ``xarray`` extra): dims (param,) omega, point,
        state, the state named by the system's labels; the config as JSON in ``attrs``."""
        import xarray

        labels = list(self.config.run.make_system().state_labels)
        grid = (self.config.param, "omega") if self.config.param else ("omega",)
        coords = {"omega": ("omega", self.omega, {"units": "rad/s"}), "state": labels}
        if self.config.param:
            coords[self.config.param] = (self.config.param, self.values, {"units": self.config.param_unit})
        return xarray.Dataset(
            {
                "poincare": ((*grid, "point", "state"), self.poincare),
                "count": (grid, self.count),
                "lle": (grid, self.lle, {"units": "1/s"}),
                "period": (grid, self.period),
                "status": (grid, self.status),
            },
            coords=coords,
            attrs={"config": json.dumps(self.config.to_dict()), "vibro": __version__},
        )

    def plot(self, *, ax: Axes | None = None) -> Figure:
        """A 1-D sweep's bifurcation diagram (``vibro.plots.paper.bifurcation_diagram``) into ``ax``
        (None: a new Figure); a 2-D sweep is drawn by ``vibro.plots.maps.plot_map``. Returns the Figure."""
        if self.config.param is not None:
            raise VibroError("plot: a 2-D sweep is drawn as a map: vibro.plots.maps.plot_map or `vibro map`")
        from vibro.plots.results import bifurcation_diagram

        return bifurcation_diagram(self, ax=ax)

    @property
    def values(self) -> np.ndarray:
        return np.asarray(self.config.values)

    @property
    def ok(self) -> np.ndarray:
        return self.status == "ok"


@dataclass
class _Orbits:
    """Output of ``orbit_points``, all (n, ...): points (n, periods, d) the latest kept points in
    order, NaN-padded; count, the points in it; period (the label's period, 0: none), lle (1/s),
    failed, reason, sim_time (s of the run), stopped (early, as periodic), q (quarter-period index
    of the last point), kept (periods kept in all, extension included)."""

    points: np.ndarray
    count: np.ndarray
    period: np.ndarray
    lle: np.ndarray
    failed: np.ndarray
    reason: np.ndarray
    sim_time: np.ndarray
    stopped: np.ndarray
    q: np.ndarray
    kept: np.ndarray


def orbit_points(
    engine: Engine,
    state0: np.ndarray,
    *,
    transient: float,
    periods: int,
    lyapunov: bool,
    early_stop: bool = True,
    tol: float = EARLY_STOP_RTOL,
    min_points: int = 8,
    min_time: float | None = None,
    extend: int = EXTEND,
    settle: bool = False,
    d0: float = DEFAULT_D0,
    method: str | None = None,
    on_finish: Callable[[int], object] | None = None,
    q0: int | np.ndarray = 0,
) -> _Orbits:
    """Section points, period label and LLE of n runs, one forcing period per engine call.

    Each run's calls depend on nothing but its own trajectory, so its result is the same
    alone or in any batch.

    Args:
      engine: any engine with n frequencies.
      state0: (d,) or (n, d) states at t = 0.
      transient, periods, early_stop, tol, min_points, min_time, extend, settle: see the module
        docstring.
      lyapunov, method, d0: the LLE over the kept part (``vibro.dynamics.lyapunov``; method None: the
        engine's default).
      on_finish: called with the number of runs that finished after each call.
      q0: (n,) or one, where state0 is: 0 at t = 0, or 1 at the first section (phase pi / 2).
    """
    omega = engine.omega
    n = len(omega)
    T = period(omega)
    tracker = perturbations(engine, method, d0=d0) if lyapunov else None
    stop_tol = tol * state_scale(engine.system)
    lle_tol = lle_tolerance(engine.system)
    min_time = default_min_time(engine.system) if min_time is None else min_time
    dim = engine.system.dim
    state = np.array(np.broadcast_to(state0, (n, dim)), dtype=float)
    q = np.array(np.broadcast_to(q0, (n,)), dtype=np.int64)
    if not np.isin(q, (0, 1)).all():
        raise VibroError(f"q0: a run starts at t = 0 (q0 = 0) or at its first section (1), got {q0}")
    q_keep = first_section(omega, transient)
    limit = periods * (extend if early_stop and lyapunov else 1)  # the most periods a run keeps
    label_tol = label_tolerance(engine)
    points = np.full((n, periods, dim), np.nan)  # a ring: kept point j in slot j % periods
    logs = np.full((n, limit), np.nan)
    count = np.zeros(n, dtype=np.int64)
    history = np.full((n, 4 * EARLY_STOP_PERIOD, dim), np.nan)  # the latest section points
    stop_period = np.zeros(n, dtype=np.int64)
    failed = np.zeros(n, dtype=bool)
    reason = np.full(n, "", dtype=object)
    finished = np.zeros(n, dtype=bool)
    rows = np.arange(n)

    while not finished.all():
        live = ~finished
        keeping = live & (q >= q_keep)
        nq = np.where(q == 0, 1, 4)  # the first call lands every run on its first section, q = 1
        if tracker is None:
            seg, growth = engine.advance(state, q, nq, active=live), np.full(n, np.nan)
        else:
            seg, growth = tracker.advance(state, q, nq, live)
        bad = live & seg.failed
        reason[bad] = seg.reason[bad]
        failed |= bad
        q = np.where(live, q + nq, q)
        state = np.where(live[:, None], seg.last, state)

        rec = rows[keeping & ~bad]
        points[rec, count[rec] % periods] = state[rec]
        logs[rec, count[rec]] = growth[rec]
        count[rec] += 1
        history[live] = np.roll(history[live], -1, axis=1)
        history[live, -1] = state[live]

        ok = live & ~bad
        entering = ok & (q == q_keep)
        if early_stop:  # a transient that has settled ends at once
            settled = ok & (q < q_keep)
            settled[settled] = _stop_period(history[settled], stop_tol) > 0
            q_keep[settled] = q[settled]
            entering |= settled
        if tracker is not None:
            tracker.start(entering, state)

        done_now = live & (bad | (count >= limit))
        extended = rows[ok & ~done_now & (count >= periods)]
        if extended.size:  # decided: periodic to the label tolerance (and settled), or chaotic
            window = _in_order(points[extended], count[extended])
            lle_now = average(logs[extended], count[extended], omega[extended])
            k = detect_period(window, tol=label_tol[extended])
            if settle:
                k[~_settled(engine, window, k, lle_now + lle_tol, label_tol[extended], extended)] = 0
            decided = (k > 0) | ((lle_now > lle_tol) & (count[extended] * T[extended] >= min_time))
            done_now[extended[decided]] = True
        if early_stop:
            candidates = rows[ok & ~done_now & (count >= min_points) & (count * T >= min_time)]
            k = _stop_period(history[candidates], stop_tol)
            if settle:
                rate = average(logs[candidates], count[candidates], omega[candidates]) + lle_tol
                k[~_settled(engine, history[candidates], k, rate, label_tol[candidates], candidates)] = 0
            stop_period[candidates] = k
            done_now[candidates] |= k > 0
        finished |= done_now
        if on_finish is not None and done_now.any():
            on_finish(int(done_now.sum()))

    lle = average(logs, count, omega) if lyapunov else np.full(n, np.nan)
    bad_lle = lyapunov & ~failed & ~np.isfinite(lle)
    reason[bad_lle] = "Lyapunov: no finite growth over the kept part"
    failed |= bad_lle
    kept = count.copy()
    points = _in_order(points, kept)
    count = np.minimum(kept, periods)
    points[failed] = np.nan
    stopped = stop_period > 0
    found = np.zeros(n, dtype=np.int64)
    for i in rows[~failed]:
        if stopped[i]:  # the orbit that stopped the run, or a shorter one within the engine's error
            found[i] = detect_period(
                history[i], tol=label_tol[i], max_period=stop_period[i], repeats=EARLY_STOP_REPEATS
            )
        else:  # over all kept points, then the shortest period its latest points already show
            k = detect_period(points[i, : count[i]], tol=label_tol[i])
            latest = detect_period(
                points[i, : count[i]], tol=label_tol[i], max_period=k, repeats=EARLY_STOP_REPEATS
            )
            found[i] = latest or k
    sim_time = q * T / 4
    return _Orbits(points, count, found, lle, failed, reason.astype(str), sim_time, stopped, q.copy(), kept)


def _in_order(ring: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """(m, P, d) the points of rings (m, P, d) that have kept (m,) points, oldest first."""
    size = ring.shape[1]
    start = np.where(kept > size, kept % size, 0)
    return np.take_along_axis(ring, ((start[:, None] + np.arange(size)) % size)[:, :, None], axis=1)


def _settled(
    engine: Engine, points: np.ndarray, k: np.ndarray, rate: np.ndarray, tol: np.ndarray, runs: np.ndarray
) -> np.ndarray:
    """(m,) whether the period-k points (m, H, d) of runs ``runs`` (m,), contracting at rate (m,)
    1/s, are within tol (m, d) of their limit (``vibro.dynamics.poincare.distance_to_limit``)."""
    T, error = period(engine.omega[runs]), engine.section_tolerance[runs]
    return (distance_to_limit(points, k, rate, T, error) <= tol).all(axis=-1)


def _stop_period(history: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """(m,) period <= EARLY_STOP_PERIOD to which the latest points (m, H, 4) have converged, or 0."""
    return detect_period(history, tol=tol, max_period=EARLY_STOP_PERIOD, repeats=EARLY_STOP_REPEATS)


@dataclass(frozen=True)
class Chunk:
    """One task of a sweep: the omega columns cols (k,) of grid row ``row`` (None: a 1-D sweep)."""

    row: int | None
    cols: np.ndarray

    @property
    def index(self) -> tuple:
        """The chunk's points in the result arrays."""
        return (self.cols,) if self.row is None else (self.row, self.cols)


@dataclass(frozen=True)
class ChunkResult:
    """``SweepResult``'s arrays for the k points of ``chunk``, each (k, ...); chunk: a ``Chunk``, or
    any task with an ``index`` into the result arrays."""

    chunk: Any
    poincare: np.ndarray
    count: np.ndarray
    lle: np.ndarray
    status: np.ndarray
    message: np.ndarray
    period: np.ndarray
    dt: np.ndarray
    sim_time: np.ndarray


def run_sweep(
    config: SweepConfig,
    *,
    out: Path | str | None = None,
    resume: bool = False,
    progress: bool = True,
    yes: bool = False,
    client=None,
) -> SweepResult:
    """Run (or resume) a sweep on ``config.nthread`` cores, or on the ``distributed.Client``
    client's cluster (``vibro.jobs.cluster``), checkpointing ``out`` as chunks finish (atomically, at
    most every CHECKPOINT_SECONDS, and when the sweep ends or is interrupted).

    The chunks run in one single-threaded worker process per core, stored as they finish, in
    any order; a sweep of one chunk (or on one core) runs here, its batch on ``nthread`` threads.
    Either way every point's result is the same (``orbit_points``). Processes beat the batch's
    own threads on a sweep: as runs stop early a chunk's batch thins out, and its Python driver
    and small rollouts leave a second thread idle (measured on 2 cores, 66 omegas of the paper's
    range in 11 chunks: 189 s threaded, 106 s in 2 processes).
    """
    if config.follow is not None:  # each omega needs the one before: not chunks
        raise VibroError(
            f"follow: a hysteresis sweep ({config.follow}) runs with vibro.hysteresis.follow_sweeps"
        )
    total = int(np.prod(config.shape))
    if total > MAX_POINTS_WITHOUT_YES and not yes:
        raise VibroError(f"sweep: {total} points is more than {MAX_POINTS_WITHOUT_YES}; pass --yes to run it")
    out = Path(out) if out is not None else None
    result = starting_result(config, out, resume=resume)

    chunks = sweep_chunks(config, np.flatnonzero(result.status.reshape(-1) == "pending"))
    start = time.perf_counter() - result.wall_time
    bar = progress_bar(total, total - sum(c.cols.size for c in chunks), enabled=progress)

    def store(done: ChunkResult) -> None:
        nonlocal result
        store_chunk(result, done)
        result = dataclasses.replace(result, wall_time=time.perf_counter() - start)

    save = None if out is None else (lambda: save_sweep(result, out))
    checkpointed(_computed(config, chunks, bar, client), store=store, save=save, bar=bar)
    return result


def starting_result(config: SweepConfig, out: Path | None, *, resume: bool) -> SweepResult:
    """The results a sweep starts from (``resumable``)."""
    return resumable(config, out, resume=resume, load=load_sweep, empty=empty_result, kind="sweep")


def resumable(config, out: Path | None, *, resume: bool, load: Callable, empty: Callable, kind: str):
    """What a checkpointed job starts from: ``load(out)`` when resuming (it must have been made by
    this configuration: the same ``fingerprint()``), else ``empty(config)``; ``out`` must be
    writable. kind names the file in the errors ("sweep", "basins")."""
    if resume:
        if out is None or not out.exists():
            raise VibroError(f"resume: no {kind} file {str(out)!r} to resume")
        result = load(out)
        if result.config.fingerprint() != config.fingerprint():
            raise VibroError(f"resume: {str(out)!r} was made by a different {kind} configuration")
        theirs, here = read_npz(out, f"{kind} file", ())["meta"].get("made_by", {}), made_by()
        for package in RESUMABLE_WITH:
            if theirs.get(package) != here[package]:
                raise VibroError(
                    f"resume: {str(out)!r} was made with {package} {theirs.get(package, 'unknown')}, this is "
                    f"{here[package]}: its points would mix two versions' results; start it afresh"
                )
    else:
        result = empty(config)
    if out is not None:
        check_writable(out)
    return result


def sweep_chunks(config: SweepConfig, todo: np.ndarray) -> list[Chunk]:
    """The chunks of the flat grid indices ``todo`` (``balanced_chunks`` within each grid row),
    the longest first: a chunk's longest run lasts its transient plus its kept periods at its
    lowest omega, and starting those first keeps every core busy to the end."""
    n = len(config.omega)
    omega = np.asarray(config.omega)
    chunks = []
    for row in range(len(config.values) if config.param else 1):
        row_todo = todo[(todo // n) == row] % n
        for cols in balanced_chunks(omega[row_todo], config.chunk):
            chunks.append(Chunk(row if config.param else None, row_todo[cols]))
    longest = [config.run.transient + config.run.periods * period(omega[c.cols].min()) for c in chunks]
    return [chunks[i] for i in np.argsort(longest, kind="stable")[::-1]]


def _computed(config: SweepConfig, chunks: list[Chunk], bar, client):
    """Yield the chunks' results as they finish: here, in worker processes, or on a cluster."""
    if client is not None:
        from vibro.jobs.cluster import computed_on

        fingerprint = config.fingerprint()
        compute = functools.partial(compute_chunk, config, nthread=1)

        def key(c: Chunk) -> str:
            return f"vibro-{fingerprint}-{c.row}-{c.cols[0]}-{c.cols.size}"

        for done in computed_on(client, compute, chunks, key=key):
            bar.update(done.chunk.cols.size)
            yield done
        return
    compute = functools.partial(compute_chunk, config)
    yield from in_processes(compute, chunks, bar, nthread=config.nthread, size=lambda c: c.cols.size)


def checkpointed(
    results: Iterable[Any],
    *,
    store: Callable[[Any], object],
    save: Callable[[], object] | None,
    bar,
    every: float = CHECKPOINT_SECONDS,
) -> None:
    """Store each finished task's result, calling ``save`` (an atomic write) at most every
    ``every`` s and once more at the end, also when interrupted (Ctrl-C, a kill, an error)."""
    saved, unsaved = -math.inf, False
    try:
        for done in results:
            store(done)
            unsaved = True
            if save is not None and time.monotonic() - saved >= every:
                save()
                saved, unsaved = time.monotonic(), False
    finally:
        if save is not None and unsaved:
            save()
        bar.close()


def in_processes(
    compute: Callable[..., Any],
    tasks: list[Any],
    bar,
    *,
    nthread: int,
    size: Callable[[Any], int],
):
    """Yield ``compute(task, nthread=..., on_finish=...)`` for each task as it finishes: here (one
    task, or one core: the engine on ``nthread`` threads), else in one single-threaded worker
    process per core, which a Ctrl-C or a kill terminates at once. ``size(task)``: its points,
    for the progress bar."""
    workers = min(nthread or os.cpu_count() or 1, len(tasks))
    if workers <= 1:
        for task in tasks:
            yield compute(task, nthread=nthread, on_finish=bar.update)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # fork (Linux) needs no ``if __name__ == "__main__"`` guard in the caller's script
    context = multiprocessing.get_context("fork" if sys.platform == "linux" else "spawn")
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_worker_init, initargs=(os.getpid(),))
    try:
        futures = {pool.submit(compute, task, nthread=1): task for task in tasks}
        for future in as_completed(futures):
            done = future.result()
            bar.update(size(futures[future]))
            yield done
    except BaseException:  # Ctrl-C, a kill, an error: stop the tasks in flight now
        _terminate(pool)
        raise
    pool.shutdown(wait=True)


def _terminate(pool) -> None:
    """Kill a ProcessPoolExecutor's workers (``terminate_workers`` from Python 3.14) without
    waiting for their chunks, then join its manager thread."""
    from concurrent.futures import process as futures_process

    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=2.0)
        if process.is_alive():
            process.kill()
    if manager is not None:
        manager.join(timeout=5.0)
        if not manager.is_alive():
            # Python < 3.14 wakes every pool's manager at exit through a pipe that a pool whose
            # workers were killed may have closed ("Exception ignored ... Bad file descriptor")
            futures_process._threads_wakeups.pop(manager, None)


def _worker_init(coordinator: int) -> None:
    """Worker processes leave Ctrl-C to the coordinator, which keeps what has finished, die at
    once when it terminates them (not its handlers: the default SIGTERM), and die with it, even
    of a SIGKILL (Linux: the kernel's parent-death signal)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform == "linux":
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != coordinator:  # it died before the signal was armed
        os._exit(1)


def compute_chunk(
    config: SweepConfig,
    chunk: Chunk,
    *,
    nthread: int = 1,
    on_finish: Callable[[int], object] | None = None,
) -> ChunkResult:
    """The results of one chunk's points: a function of the configuration and the chunk alone
    (nthread, the batch's threads, changes nothing but the speed)."""
    run = config.run if chunk.row is None else config.run_at(config.values[chunk.row])
    omega = np.asarray(config.omega)[chunk.cols]
    return chunk_result(
        config, chunk, run, omega, np.array(run.initial_state), nthread=nthread, on_finish=on_finish
    )


def chunk_result(
    config: SweepConfig,
    chunk: Any,
    run: RunConfig,
    omega: np.ndarray,
    state0: np.ndarray,
    *,
    nthread: int = 1,
    on_finish: Callable[[int], object] | None = None,
) -> ChunkResult:
    """``orbit_points`` of k runs of ``run`` at omega (k,) rad/s from state0 ((d,) or (k, d), at
    t = 0), with ``config``'s orbit options, as the ChunkResult of the task ``chunk`` (an engine
    that cannot be built fails all k runs with status "error")."""
    k, periods = len(omega), run.periods
    try:
        engine = make_engine(run, omega, nthread=nthread)
    except VibroError as exc:
        if on_finish is not None:
            on_finish(k)
        return ChunkResult(
            chunk=chunk,
            poincare=np.full((k, periods, run.dim), np.nan),
            count=np.zeros(k, dtype=np.int64),
            lle=np.full(k, np.nan),
            status=np.full(k, "error"),
            message=np.full(k, str(exc)),
            period=np.zeros(k, dtype=np.int64),
            dt=np.full(k, np.nan),
            sim_time=np.zeros(k),
        )
    return sweep_orbits(config, run, engine, chunk, state0, on_finish=on_finish)


def sweep_orbits(
    config: SweepConfig,
    run: RunConfig,
    engine: Engine,
    chunk: Any,
    state0: np.ndarray,
    *,
    q0: int | np.ndarray = 0,
    on_finish: Callable[[int], object] | None = None,
) -> ChunkResult:
    """``orbit_points`` of the chunk's points with ``config``'s orbit options and ``run``'s
    transient and periods, from state0 (d,) or (k, d) at q0 (``orbit_points``), as a
    ``ChunkResult``."""
    orbits = orbit_points(
        engine,
        state0,
        transient=run.transient,
        periods=run.periods,
        lyapunov=config.lyapunov,
        early_stop=config.early_stop,
        tol=config.tol,
        min_points=config.min_points,
        min_time=config.min_time,
        extend=config.extend,
        settle=config.settle,
        d0=config.d0,
        on_finish=on_finish,
        q0=q0,
    )
    return ChunkResult(
        chunk=chunk,
        poincare=orbits.points,
        count=orbits.count,
        lle=orbits.lle,
        status=np.where(orbits.failed, "diverged", "ok"),
        message=orbits.reason,
        period=orbits.period,
        dt=np.asarray(engine.dt, dtype=float),
        sim_time=orbits.sim_time,
    )


def store_chunk(result: Any, done: ChunkResult) -> None:
    """Write a chunk's arrays into a result's (arrays of the same names, at ``done.chunk.index``)."""
    index = done.chunk.index
    for name in ("poincare", "count", "lle", "status", "message", "period", "dt", "sim_time"):
        getattr(result, name)[index] = getattr(done, name)


def balanced_chunks(omega: np.ndarray, size: int, *, spread: float = CHUNK_SPREAD) -> list[np.ndarray]:
    """Split indices of omega (n,) into chunks of <= size with max/min omega <= spread.

    Every simulation of a chunk advances one period per engine call, so the
    chunk moves at the pace of its slowest period; similar periods keep all
    simulations busy. Chunks hold consecutive frequencies in sorted order.
    """
    order = np.argsort(omega, kind="stable")
    chunks, current = [], []
    for i in order:
        if current and (len(current) == size or omega[i] > spread * omega[current[0]]):
            chunks.append(np.array(current))
            current = []
        current.append(i)
    if current:
        chunks.append(np.array(current))
    return chunks


def empty_result(config: SweepConfig) -> SweepResult:
    """A result with every point pending."""
    g = config.shape
    return SweepResult(
        config=config,
        poincare=np.full(g + (config.run.periods, config.run.dim), np.nan),
        count=np.zeros(g, dtype=np.int64),
        lle=np.full(g, np.nan),
        status=np.full(g, "pending", dtype="<U8"),
        message=np.full(g, "", dtype=object),
        period=np.zeros(g, dtype=np.int64),
        dt=np.full(g, np.nan),
        sim_time=np.zeros(g),
        wall_time=0.0,
    )


def save_sweep(result: SweepResult, path: Path | str) -> None:
    """Write the results atomically (a kill leaves the previous complete file)."""
    path = Path(path)
    cfg = result.config
    mujoco_model = ENGINE_KINDS[cfg.run.engine].mujoco_model
    meta = {
        "config": cfg.to_dict(),
        "fingerprint": cfg.fingerprint(),
        "system": cfg.run.system,
        "engine": cfg.run.engine,
        "obstacle": cfg.run.model.obstacle if mujoco_model else None,
        "obstacle_force": cfg.run.obstacle_force,
        "dt": cfg.run.model.timestep if mujoco_model else None,
        "integrator": cfg.run.model.integrator if mujoco_model else None,
        "params": cfg.run.params.to_dict(),
        "param": cfg.param,
        "version": __version__,
        "made_by": made_by(),
        "seed": None,  # nothing is random: the twin starts at d0 along (1, ..., 1) / sqrt(d)
        "wall_time": result.wall_time,
    }
    arrays = dict(
        omega=np.asarray(cfg.omega),
        poincare=result.poincare,
        count=result.count,
        lle=result.lle,
        status=result.status.astype("<U8"),
        message=result.message.astype(str),
        period=result.period,
        dt=result.dt,
        sim_time=result.sim_time,
        meta=np.array(json.dumps(meta)),
    )
    if cfg.param:
        arrays[cfg.param] = np.asarray(cfg.values)
        arrays["values"] = np.asarray(cfg.values)
    write_npz(path, arrays)


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write an .npz atomically: to ``path.partial``, then renamed (a kill leaves the previous file)."""
    tmp = path.with_name(path.name + ".partial")
    try:
        with tmp.open("wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    except OSError as exc:
        raise VibroError(f"out: cannot write {str(path)!r}: {exc.strerror}") from None


def load_sweep(path: Path | str) -> SweepResult:
    """Read a sweep file: the results with the configuration that made them."""
    a = read_npz(path, "sweep file")
    try:
        meta = a["meta"]
        config = SweepConfig.from_dict(meta["config"])
        result = SweepResult(
            config=config,
            poincare=a["poincare"],
            count=a["count"],
            lle=a["lle"],
            status=a["status"].astype("<U8"),
            message=a["message"].astype(object),
            period=a["period"],
            dt=a["dt"],
            sim_time=a["sim_time"],
            wall_time=float(meta["wall_time"]),
        )
        if result.status.shape != config.shape or result.poincare.shape[:-2] != config.shape:
            raise ValueError("array shapes do not match the configuration")
        return result
    except (ValueError, KeyError, TypeError, OverflowError) as exc:
        raise VibroError(f"sweep file {str(path)!r}: corrupt or not a vibro sweep ({exc})") from None


def check_writable(path: Path) -> None:
    check_output(path, "out", "npz")


def progress_bar(total: int, initial: int, *, enabled: bool, desc: str = "sweep"):
    """A ``tqdm.auto`` bar: a widget in a notebook, else on stderr when it is a terminal; off
    unless enabled."""
    import tqdm as std
    from tqdm.auto import tqdm

    shown = enabled and (tqdm is not std.tqdm or sys.stderr.isatty())
    return tqdm(total=total, initial=initial, unit="pt", desc=desc, file=sys.stderr, disable=not shown)
