"""Running a sweep: its grid in chunks of frequencies, each chunk one batched engine, one chunk
per core in worker processes (``vibro.jobs.pool``) or on a cluster (``vibro.jobs.cluster``),
checkpointed as chunks finish (``vibro.jobs.checkpoint``), so an interrupted sweep keeps what it
finished and ``resume`` continues it.

Each point's runs settle as ``vibro.dynamics.settle`` describes, and a point's result depends
only on its own configuration: not on the other points of its chunk, the chunk size, the
thread count or the backend.

The confirmation pass (``SweepConfig.confirm``): once every point is settled, the points whose
label is uncertain (``vibro.sweeps.classify.uncertain``, a rule of the point's own result) run
again at exactly half their step (``refined``), chunked, checkpointed and resumed like the sweep;
their results at dt / 2 are the result's confirm arrays, and a point whose label differs there is
"step-dependent" (``vibro.sweeps.classify``).
"""

from __future__ import annotations

import dataclasses
import functools
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vibro._plan import check_cost, sweep_seconds
from vibro.dynamics.settle import orbit_points
from vibro.dynamics.simulate import RunConfig, make_engine
from vibro.engines.base import Engine, period
from vibro.errors import VibroError, VibroWarning
from vibro.jobs.checkpoint import checkpointed, progress_bar, resumable
from vibro.jobs.pool import in_processes
from vibro.sweeps.classify import uncertain
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.result import (
    ChunkResult,
    PointArrays,
    SweepResult,
    empty_result,
    load_sweep,
    save_sweep,
)

CHUNK_SPREAD = 1.25  # largest omega ratio within a chunk
CONFIRM_REFINE = 2  # the confirmation pass's steps per step of the sweep: dt / 2


@dataclass(frozen=True)
class Chunk:
    """One task of a sweep: the omega columns cols (k,) of grid row ``row`` (None: a 1-D sweep)."""

    row: int | None
    cols: np.ndarray

    @property
    def index(self) -> tuple:
        """The chunk's points in the result arrays."""
        return (self.cols,) if self.row is None else (self.row, self.cols)


def run_sweep(
    config: SweepConfig,
    *,
    out: Path | str | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    yes: bool = False,
    client=None,
) -> SweepResult:
    """Run (or resume) a sweep on ``config.nthread`` cores, or on the ``distributed.Client``
    client's cluster (``vibro.jobs.cluster``), checkpointing ``out`` as chunks finish (atomically, at
    most every CHECKPOINT_SECONDS, and when the sweep ends or is interrupted).

    Refused before any work, as ``vibro sweep`` refuses it (``vibro._plan``): an ``out`` that
    exists, but with ``force`` or ``resume``; an estimated cost above an hour of one core
    (``vibro._plan.sweep_seconds``), but with ``yes``.

    The chunks run in one single-threaded worker process per core, stored as they finish, in
    any order; a sweep of one chunk (or on one core) runs here, its batch on ``nthread`` threads.
    Either way every point's result is the same (``orbit_points``). Processes beat the batch's
    own threads on a sweep: as runs stop early a chunk's batch thins out, and its Python driver
    and small rollouts leave a second thread idle (measured on 2 cores, 66 omegas of the paper's
    range in 11 chunks: 189 s threaded, 106 s in 2 processes).
    """
    if config.follow is not None:  # each omega needs the one before: not chunks
        raise VibroError(
            f"follow: a hysteresis sweep ({config.follow}) runs with vibro.sweeps.hysteresis.follow_sweeps"
        )
    seconds = sweep_seconds(config)
    check_cost(seconds, "sweep", yes=yes)
    total = int(np.prod(config.shape))
    out = Path(out) if out is not None else None
    result = starting_result(config, out, resume=resume, force=force)
    start = time.perf_counter() - result.wall_time
    save = None if out is None else (lambda: save_sweep(result, out))

    def run_pass(
        config: SweepConfig, todo: np.ndarray, keep: Callable, desc: str, size: int, estimate: float | None
    ) -> None:
        """Compute the points todo (G bool) of ``config``, each chunk's result kept by
        ``keep(result, chunk result)`` and checkpointed; size: the pass's points, done or not;
        estimate: its cost (s of one core) to print first, or None."""

        def store(done: ChunkResult) -> None:
            nonlocal result
            keep(result, done)
            result = dataclasses.replace(result, wall_time=time.perf_counter() - start)

        chunks = sweep_chunks(config, np.flatnonzero(todo.reshape(-1)))
        bar = progress_bar(size, size - int(todo.sum()), enabled=progress, desc=desc, estimate=estimate)
        checkpointed(_computed(config, chunks, bar, client), store=store, save=save, bar=bar)

    run_pass(config, result.status == "pending", SweepResult.store, "sweep", total, seconds)
    if config.confirm:
        selected = uncertain(result)  # of each point's own result: chunking changes nothing
        todo = selected & ~result.confirmed
        run_pass(refined(config), todo, SweepResult.store_confirmed, "confirm", int(selected.sum()), None)
    return result


def refined(config: SweepConfig) -> SweepConfig:
    """The sweep at half its engine's step: every step of each point's stepping (dt and the
    coarse step) split in CONFIRM_REFINE, no confirmation pass of its own; it warns nothing that
    ``config`` did not (a step far above the system's was said once, of the sweep's own)."""
    model = config.run.model
    model = dataclasses.replace(model, refine=CONFIRM_REFINE * model.refine)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", VibroWarning)
        run = dataclasses.replace(config.run, model=model)
    return dataclasses.replace(config, run=run, confirm=False)


def starting_result(config: SweepConfig, out: Path | None, *, resume: bool, force: bool) -> SweepResult:
    """The results a sweep starts from (``resumable``)."""
    return resumable(
        config, out, resume=resume, force=force, load=load_sweep, empty=empty_result, kind="sweep"
    )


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
        arrays = PointArrays.pending((k,), periods, run.dim, status="error")
        return ChunkResult(chunk=chunk, **arrays | {"message": np.full(k, str(exc), dtype=object)})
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
