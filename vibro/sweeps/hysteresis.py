"""Hysteresis sweeps: each frequency starts from the previous one's final state.

An up sweep runs omega in increasing order, a down sweep in decreasing order. The first
frequency starts from ``run.initial_state`` at t = 0. Every later one starts at its first
section (phase pi/2) from the last section point of the one before, which was taken at the
same forcing phase. A run that failed hands on nothing: the next one starts from
``run.initial_state`` at t = 0 again. Where the up and down sweeps end on different attractors
(``vibro.sweeps.classify.agreement``), the system is multistable there.

A sweep in one direction cannot be batched across omega: each run needs the one before it.
The up and down sweeps therefore run together, as one batch of 2 simulations per step, on one
core. Each run is one ``vibro.dynamics.settle.orbit_points`` call with the sweep's transient, early stop
and extension, so it ends as soon as it has settled. Each file is checkpointed as the sweep
goes, and ``resume`` continues both sweeps from their last finished frequency.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from vibro._plan import check_cost, sweep_seconds
from vibro.dynamics.simulate import make_engine
from vibro.jobs.checkpoint import CHECKPOINT_SECONDS, progress_bar
from vibro.sweeps.classify import agreement, windows
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.result import SweepResult, save_sweep
from vibro.sweeps.run import Chunk, starting_result, sweep_orbits


def follow_sweeps(
    config: SweepConfig,
    outs: dict[str, Path | str | None],
    *,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    yes: bool = False,
) -> dict[str, SweepResult]:
    """Run (or resume) hysteresis sweeps of ``config`` in the directions of ``outs`` (direction:
    output file or None), batched together; returns direction -> result (``follow`` set). Refused
    before any work like ``vibro.sweeps.run.run_sweep`` (an existing output without ``force``, a
    cost above the limit without ``yes``)."""
    seconds = len(outs) * sweep_seconds(config)
    check_cost(seconds, "sweep", yes=yes)
    configs = {d: dataclasses.replace(config, follow=d) for d in outs}
    paths = {d: Path(p) if p is not None else None for d, p in outs.items()}
    results = {d: starting_result(configs[d], paths[d], resume=resume, force=force) for d in outs}
    n = len(config.omega)
    order = {d: np.argsort(config.omega, kind="stable")[:: 1 if d == "up" else -1] for d in outs}
    step = {d: int((results[d].status != "pending").sum()) for d in outs}
    start = time.perf_counter() - max(r.wall_time for r in results.values())
    bar = progress_bar(n * len(outs), sum(step.values()), enabled=progress, estimate=seconds)
    saved = -math.inf
    try:
        while True:
            going = [d for d in outs if step[d] < n]
            if not going:
                break
            index = [int(order[d][step[d]]) for d in going]
            state, q0 = zip(*(_handed_on(results[d], order[d], step[d]) for d in going), strict=True)
            engine = make_engine(config.run, np.asarray(config.omega)[index], nthread=config.nthread)
            chunk = Chunk(None, np.array(index))
            done = sweep_orbits(config, config.run, engine, chunk, np.array(state), q0=np.array(q0))
            for j, d in enumerate(going):
                one = dataclasses.replace(
                    done,
                    chunk=Chunk(None, np.array([index[j]])),
                    **{f: getattr(done, f)[j : j + 1] for f in _FIELDS},
                )
                results[d].store(one)
                step[d] += 1
            bar.update(len(going))
            wall = time.perf_counter() - start
            results = {d: dataclasses.replace(r, wall_time=wall) for d, r in results.items()}
            if time.monotonic() - saved >= CHECKPOINT_SECONDS:
                _save(results, paths)
                saved = time.monotonic()
    finally:
        _save(results, paths)
        bar.close()
    return results


_FIELDS = ("poincare", "count", "lle", "status", "message", "period", "dt", "sim_time")


def _handed_on(result: SweepResult, order: np.ndarray, step: int) -> tuple[np.ndarray, int]:
    """(state (4,), q0) a sweep's run number ``step`` starts from (module docstring)."""
    if step > 0:
        before = int(order[step - 1])
        if result.status[before] == "ok":
            return result.poincare[before, result.count[before] - 1], 1
    return np.array(result.config.run.initial_state, dtype=float), 0


def _save(results: dict[str, SweepResult], paths: dict[str, Path | None]) -> None:
    for d, result in results.items():
        if paths[d] is not None:
            save_sweep(result, paths[d])


def multistable_windows(up: SweepResult, down: SweepResult) -> list[tuple[float, float, int]]:
    """(first omega, last omega, points) of each run of neighbouring frequencies where the up and
    down sweeps end on different attractors (labels differ at their common resolution, or the
    same period's section points differ by more than the label tolerance)."""
    same = agreement(up, down).same & _same_points(up, down)
    labels = np.where(same, "same", "different")
    return [(w.start, w.stop, w.count) for w in windows(up.omega, labels) if w.label == "different"]


def _same_points(up: SweepResult, down: SweepResult) -> np.ndarray:
    """(n,) True where two periodic runs end on the same orbit: the last point of one is among
    the other's last k points (k its period) to the label tolerance, or the runs are not periodic."""
    from vibro.dynamics.poincare import label_tolerance

    tol = label_tolerance(make_engine(up.config.run, up.omega[:1])).max(axis=0)
    same = np.ones(len(up.omega), dtype=bool)
    for i in np.flatnonzero((up.period > 0) & (up.period == down.period)):
        k = up.period[i]
        last = up.poincare[i, up.count[i] - 1]
        others = down.poincare[i, : down.count[i]][-k:]
        same[i] = bool((np.abs(others - last) < tol).all(axis=1).any())
    return same
