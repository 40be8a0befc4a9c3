"""The plan phase: every rule a command's inputs must meet before any work, one place for the CLI
(every subcommand) and the Python API (``vibro._api``, ``run_sweep``, ``run_basins``).

- outputs (``check_outputs``): writable, not a folder where a file goes, the right suffix, and
  none that exists written over without ``force`` (or ``resume``, which writes it again);
- sizes: values in one range, periods of one run, MuJoCo steps of one run, the section points and
  the trajectory held in memory;
- the run's cost (``sweep_seconds``): estimated seconds of one core, refused above
  MAX_SECONDS_WITHOUT_YES without ``yes`` (``check_cost``);
- NAME=VALUE inputs (``assignments``): parameter overrides and state components, by name;
- the kinds of a config's fields: ``vibro._kinds.check_types`` (a module of its own, which the
  config types import without the engines this one imports).

The config types (``RunConfig``, ``SweepConfig``, ``BasinConfig``, ``ModelOptions``) call the
size and kind rules in their checks, so that a config that exists is one these rules accept.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vibro._kinds import path_of
from vibro.engines.registry import ENGINE_KINDS
from vibro.errors import VibroError
from vibro.systems.oscillator import component

if TYPE_CHECKING:
    from vibro.dynamics.simulate import RunConfig
    from vibro.sweeps.config import SweepConfig
    from vibro.systems.oscillator import ImpactOscillator

# -- outputs ----------------------------------------------------------------------------------
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
SUFFIXES = {"npz": (".npz",), "figure": FIGURE_SUFFIXES, "csv": (".csv",), "rrd": (".rrd",)}


@dataclass(frozen=True)
class Output:
    """One output of a command: the option or argument naming it (``field``), its path (None: no
    output), its kind ("npz", "figure", "csv", "rrd"; "dir": a folder, created if missing), for a
    folder the names of the files written into it (None: any file in it, the folder is the
    command's own), and whether ``resume`` continues it (the refusal then says so)."""

    field: str
    path: Path | str | None
    kind: str
    files: Iterable[str] | None = None
    resumable: bool = False


def check_outputs(outputs: Iterable[Output], *, force: bool = False, resume: bool = False) -> None:
    """Refuse, in one line, any of ``outputs`` that cannot be written (``check_output``), or that
    exists (or for a folder, any file it would write that exists) but with ``force`` or
    ``resume``."""
    for out in outputs:
        check_output(out.path, out.field, out.kind)
        if out.path is None:
            continue
        path = Path(out.path).expanduser()
        if out.kind != "dir":
            paths = [path]
        elif out.files is not None:
            paths = [path / name for name in out.files]
        else:
            paths = sorted(path.iterdir()) if path.is_dir() else []
        check_new(paths, out.field, force=force, resume=resume, resumable=out.resumable)


def check_output(path: Path | str | None, field: str, kind: str) -> None:
    """Refuse, in one line naming ``field``, an output that cannot be written: an empty path, a
    folder where a file goes (or a file where a folder goes), a missing or read-only parent, a
    read-only file, or a suffix other than ``kind``'s (``Output``). None: no output."""
    if path is None:
        return
    path_of(path, field)
    if str(path).strip() == "":
        raise VibroError(f"{field}: an empty path; give a file name")
    try:
        _check_writable(Path(path).expanduser(), str(path), field, kind)
    except OSError as exc:  # a name the file system refuses (too long, ...)
        raise VibroError(f"{field}: cannot write {str(path)[:60]!r}: {exc.strerror}") from None


def _check_writable(p: Path, path: str, field: str, kind: str) -> None:
    """``check_output``'s checks of the path ``p`` (given as ``path``); the file system's own
    refusals raise OSError."""
    if kind == "dir":
        if p.exists() and not p.is_dir():
            raise VibroError(f"{field}: cannot write in {path!r}: it is a file, not a folder")
    elif p.is_dir():
        raise VibroError(f"{field}: cannot write {path!r}: it is a folder")
    elif p.suffix.lower() not in SUFFIXES[kind]:
        raise VibroError(f"{field}: {path!r} must end in {', '.join(SUFFIXES[kind])}")
    parent = p.resolve().parent
    if not parent.is_dir():
        raise VibroError(f"{field}: cannot write {path!r}: folder {str(parent)!r} does not exist")
    if p.exists() and not p.is_dir():
        writable = os.access(p, os.W_OK)
    else:  # a file made in its folder tells what permissions alone do not (root, /proc, read-only mounts)
        try:
            with tempfile.TemporaryFile(dir=p if p.is_dir() else parent):
                writable = True
        except OSError:
            writable = False
    if not writable:
        raise VibroError(f"{field}: cannot write {path!r}: its folder is not writable")


def check_new(
    paths: Iterable[Path], field: str, *, force: bool, resume: bool = False, resumable: bool = False
) -> None:
    """Refuse, in one line naming ``field`` and the path, the first of ``paths`` that exists, unless
    ``force`` or ``resume`` (a resumed run writes its outputs again); ``resumable``: the file is
    one a resume continues, and the line says so. Its words are the CLI's, as every message's:
    --force is ``force=True`` in Python, --resume ``resume=True``."""
    if force or resume:
        return
    for path in paths:
        if Path(path).exists():
            how = "--resume to continue it or --force" if resumable else "--force"
            raise VibroError(f"{field}: {str(path)!r} exists; give {how} to write over it")


# -- sizes --------------------------------------------------------------------------------------
MAX_RANGE = 10**7  # values in one start:stop:step range
MAX_PERIODS = 10**7  # kept forcing periods of one run
MAX_STEPS = 1e10  # MuJoCo steps of one run at dt, at most (hours of stepping)
MAX_RESULT_BYTES = 2**31  # the section points a sweep may hold in memory (points x periods x state)
MAX_TRAJECTORY_BYTES = 2**31  # the kept trajectory of one run in memory


def check_range(count: int, text: str, name: str) -> None:
    """Refuse a range ``text`` of ``count`` values, more than MAX_RANGE."""
    if count > MAX_RANGE:
        raise VibroError(f"{name}: range {text!r} has {count:.3g} values; at most {MAX_RANGE:.0e}")


def check_periods(periods: Any) -> None:
    """Refuse kept periods that are not an integer from 1 to MAX_PERIODS."""
    if isinstance(periods, bool) or not isinstance(periods, int) or not 1 <= periods <= MAX_PERIODS:
        raise VibroError(f"periods: must be an integer from 1 to {MAX_PERIODS:.0e}, got {periods!r}")


def check_steps(run: RunConfig, omega: float) -> None:
    """Refuse a run of ``run`` at omega (rad/s) whose simulated time (transient, kept periods and
    LLE time) takes more than MAX_STEPS MuJoCo steps (of dt, or of a quarter period where that is
    shorter: the fewest samples a period has), or, with the exact engine, more than MAX_PERIODS
    forcing periods; or whose coarse MuJoCo step is longer than a forcing period."""
    period = 2 * math.pi / omega
    parts = {"transient": run.transient, "periods": run.periods * period, "lyapunov-time": run.lyapunov_time}
    simulated = sum(parts.values())
    field = max(parts, key=parts.__getitem__)  # the longest part is the one to shorten
    if ENGINE_KINDS[run.engine].exact and simulated / period > MAX_PERIODS:
        raise VibroError(
            f"{field}: {simulated:.3g} s simulated is {simulated / period:.2g} forcing periods at "
            f"omega = {omega:g} rad/s; at most {MAX_PERIODS:.0e}"
        )
    if not ENGINE_KINDS[run.engine].mujoco_model:
        return
    if isinstance(run.coarse_dt, int | float) and run.coarse_dt > period:
        raise VibroError(
            f"coarse-dt: {run.coarse_dt:g} s is longer than a forcing period at omega = {omega:g} rad/s, "
            f"{period:.3g} s"
        )
    step = min(run.model.timestep, period / 4)
    steps = simulated / step
    if steps > MAX_STEPS:
        where = "dt" if step == run.model.timestep else "omega"
        raise VibroError(
            f"{where}: {simulated:.3g} s simulated in steps of {step:.3g} s is {steps:.2g} steps; "
            f"at most {MAX_STEPS:.0e}"
        )


def check_result_size(points: int, periods: int, dim: int) -> None:
    """Refuse a sweep whose section points ``points`` x ``periods`` x ``dim`` floats exceed
    MAX_RESULT_BYTES."""
    size = points * periods * dim * 8
    if size > MAX_RESULT_BYTES:
        raise VibroError(
            f"periods: {points} points x {periods} periods is {size / 2**30:.3g} GiB of section "
            f"points; at most {MAX_RESULT_BYTES / 2**30:g} GiB"
        )


def check_trajectory_size(run: RunConfig) -> None:
    """Refuse a run whose samples are more than a forcing period apart, or whose kept trajectory
    (its periods sampled every sample_dt s) exceeds MAX_TRAJECTORY_BYTES."""
    period = 2 * math.pi / run.omega
    if run.sample_dt > period:  # a period has 4 samples at least: T / 4 is the longest spacing
        raise VibroError(
            f"sample-dt: {run.sample_dt:g} s is longer than a forcing period at omega = {run.omega:g} rad/s, "
            f"{period:.3g} s"
        )
    samples = run.periods * period / run.sample_dt
    if samples * (run.dim + 2) * 8 > MAX_TRAJECTORY_BYTES:
        raise VibroError(
            f"periods: {run.periods} periods every {run.sample_dt:g} s is {samples:.3g} samples; "
            f"at most {MAX_TRAJECTORY_BYTES / 2**30:g} GiB of trajectory (fewer periods, larger sample-dt)"
        )


# -- the run's cost -----------------------------------------------------------------------------
# s of one core per step, measured here (2 cores shared with other jobs, load 0.6-2.7) by
# orbit_points on one batch of the paper's oscillator from rest, omega in 2-6 rad/s, no early
# stop, no LLE, nthread 1: wall time over (simulated time / step), /tmp timings of 0.2-2.3 s each:
# - MuJoCo, impact-refined (dt 2.5e-5 s, coarse 3e-3 s): 2.6e-5 (4 runs of 20 s + 10 periods,
#   twice), 2.4e-5 (16 runs of 10 s + 5 periods) s per coarse step, its impacts' fine steps included;
STEP_SECONDS_COARSE = 2.5e-5
# - MuJoCo, dt throughout (coarse dt none, dt 1e-4 s, Euler): 2.6e-6, 2.7e-6 (4 runs of 2 s + 4
#   periods), 2.5e-6 (16 runs of 1 s + 2 periods) s per step;
STEP_SECONDS = 2.6e-6
# - the exact engine: per forcing period of one run 1.5e-4 s in a batch of 64 runs (the sweeps'
#   chunk; 1588 periods in 0.24 s), 7.1e-5 s in one of 500 (the basins'), 1.1e-3 s in one of 4: its
#   batches are vectorised, so the cost per run falls with the batch; the sweeps' is taken.
PERIOD_SECONDS_EXACT = 1.5e-4
MAX_SECONDS_WITHOUT_YES = 3600.0  # one hour of one core: more needs --yes (yes=True)


def run_seconds(run: RunConfig, omega: np.ndarray) -> np.ndarray:
    """(n,) estimated seconds of one core of runs of ``run`` at omega (n,) rad/s: the simulated time
    (transient + kept periods, s) over the engine's step (MuJoCo: coarse dt where the run has one,
    else dt; exact: a forcing period), times the step's measured cost. Runs of the full length: early
    stops make them shorter (the basin maps of docs/basins.md: 3x with MuJoCo, 3x with the exact
    engine), extensions, the LLE's twin and RK4 longer; an estimate to a factor of a few."""
    period = 2 * math.pi / np.asarray(omega, dtype=float)
    simulated = run.transient + run.periods * period
    if ENGINE_KINDS[run.engine].exact:
        return simulated / period * PERIOD_SECONDS_EXACT
    if run.coarse_dt is None:
        return simulated / run.model.timestep * STEP_SECONDS
    return simulated / run.coarse_dt * STEP_SECONDS_COARSE


def sweep_seconds(config: SweepConfig, runs_per_point: int = 1) -> float:
    """Estimated seconds of one core of every point of ``config`` (``run_seconds``; each row of a
    2-D sweep its own run), ``runs_per_point`` runs at each (a basin map's states)."""
    rows = [config.run] if config.param is None else [config.run_at(float(v)) for v in config.values]
    omega = np.asarray(config.omega)
    return runs_per_point * float(sum(run_seconds(run, omega).sum() for run in rows))


def core_time(seconds: float) -> str:
    """``seconds`` of one core as text: "40 s", "12.5 min", "3.1 h"."""
    if seconds < 60:
        return f"{seconds:.2g} s"
    if seconds < 3600:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


def cost_line(seconds: float) -> str:
    """The estimate as the CLI's progress output prints it."""
    limit = core_time(MAX_SECONDS_WITHOUT_YES)
    return f"estimated {core_time(seconds)} of one core (without --yes at most {limit})"


def check_cost(seconds: float, what: str, *, yes: bool) -> None:
    """Refuse a job (``what``: "sweep", "basins") of an estimated ``seconds`` of one core above
    MAX_SECONDS_WITHOUT_YES, unless ``yes``."""
    if seconds > MAX_SECONDS_WITHOUT_YES and not yes:
        raise VibroError(
            f"{what}: estimated {core_time(seconds)} of one core, above the "
            f"{core_time(MAX_SECONDS_WITHOUT_YES)} run without --yes; give --yes to run it, "
            "or fewer points"
        )


# -- a continuation --------------------------------------------------------------------------
def check_continuation(
    *, period: Any, max_period: Any, max_step: Any, bounds: Any, max_points: Any = 1, positive: bool = False
) -> tuple[float, float]:
    """Refuse a continuation's options that are not: integers 1 <= period <= max_period, a finite
    max_step > 0, an integer max_points >= 1, and bounds two finite numbers LO < HI (returned;
    ``positive``, a continuation in omega: 0 < LO)."""
    for name, value, low in (
        ("period", period, 1),
        ("max-period", max_period, period),
        ("max-points", max_points, 1),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise VibroError(f"{name}: must be an integer >= {low}, got {value!r}")
    if (
        isinstance(max_step, bool)
        or not isinstance(max_step, int | float)
        or not (math.isfinite(max_step) and max_step > 0)
    ):
        raise VibroError(f"max-step: must be a finite number > 0, got {max_step!r}")
    try:
        low, high = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise VibroError(f"bounds: expected (LO, HI), got {bounds!r}") from None
    if not (math.isfinite(low) and math.isfinite(high) and low < high) or (positive and not low > 0):
        raise VibroError(f"bounds: expected finite {'0 < ' if positive else ''}LO < HI, got {bounds!r}")
    return low, high


# -- NAME=VALUE inputs --------------------------------------------------------------------------
def assignments(
    items: Iterable[str | tuple[str, Any]],
    field: str,
    key: Callable[[str], Any],
    value: Callable[[Any], Any] = float,
) -> dict[Any, Any]:
    """NAME=VALUE items (text, or (name, value) pairs) as {key(NAME): value(VALUE)}: ``key`` refuses
    an unknown name in one line (with the accepted ones); one line naming ``field`` for an item
    with no "=", a name given twice, or a value ``value`` refuses."""
    out: dict[Any, Any] = {}
    for item in items:
        if isinstance(item, str):
            name, sep, given = (part.strip() for part in item.partition("="))
            if not sep or not name:
                raise VibroError(f"{field}: expected NAME=VALUE, got {item!r}")
        else:
            name, given = item
        k = key(name)
        if k in out:
            raise VibroError(f"{field}: {name} given twice")
        try:
            out[k] = value(given)
        except (TypeError, ValueError):
            raise VibroError(f"{field} {name}: expected a number, got {given!r}") from None
    return out


def state_components(
    given: str | Mapping[str, float], system: ImpactOscillator, field: str = "initial-state"
) -> dict[int, float]:
    """The state components (index -> m or m/s) that ``given`` names: NAME=VALUE,... text or a
    mapping, by the names of ``vibro.systems.oscillator.component_names``; or text of all
    ``system.dim`` values in state order."""
    if isinstance(given, Mapping):
        return assignments(given.items(), field, lambda name: component(system, name, field))
    items = [t.strip() for t in given.split(",")]
    if any("=" in item for item in items):
        return assignments(filter(None, items), field, lambda name: component(system, name, field))
    try:
        values = [float(v) for v in items]
    except ValueError:
        values = []
    if len(values) != system.dim:
        labels = ",".join(system.state_labels)
        raise VibroError(f"{field}: expected NAME=VALUE,... or {system.dim} numbers {labels}, got {given!r}")
    return dict(enumerate(values))


def initial_state(
    given: str | Mapping[str, float] | Sequence[float] | None, system: ImpactOscillator
) -> tuple[float, ...] | None:
    """The state at t = 0 that ``given`` names (``state_components``; the components it does not
    name 0), all its values (a sequence, as is), or None without one."""
    if given is None or not isinstance(given, str | Mapping):
        if given is None:
            return None
        try:
            return tuple(given)
        except TypeError:
            raise VibroError(
                f"initial-state: expected NAME=VALUE,..., a mapping or values, got {given!r}"
            ) from None
    state = [0.0] * system.dim
    for i, value in state_components(given, system).items():
        state[i] = value
    return tuple(state)
