"""A sweep's configuration (``SweepConfig``): the grid over omega (and one more parameter or
MuJoCo setting), the run of each point, and how its orbits settle; ranges as ``start:stop:step``."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vibro._kinds import check_types
from vibro._plan import MAX_PERIODS, check_range, check_result_size, check_steps
from vibro.dynamics.lyapunov import DEFAULT_D0
from vibro.dynamics.settle import EARLY_STOP_RTOL, EXTEND
from vibro.dynamics.simulate import RunConfig
from vibro.engines.mujoco.options import CATEGORICAL, SWEEP_PREFIX, SWEEPABLE, with_setting
from vibro.engines.registry import ENGINE_KINDS
from vibro.errors import VibroError
from vibro.systems.scales import default_min_time

SWEEP_PERIODS = 100  # section points a sweep keeps per point at most (``vibro.sweep``, ``vibro sweep``)


def _fields(text: str, name: str, form: str) -> list[float]:
    """The finite numbers of ``text``, ``form`` ("start:stop:step", "LO:HI") joined by colons."""
    try:
        values = [float(v) for v in text.split(":")]
    except ValueError:
        values = []
    if len(values) != form.count(":") + 1:
        raise VibroError(f"{name}: expected {form}, got {text!r}")
    if not all(map(math.isfinite, values)):
        raise VibroError(f"{name}: range {text!r} must be finite")
    return values


def parse_range(text: str, *, name: str) -> np.ndarray:
    """``start:stop:step`` (stop included within rounding), or one number, or a comma list."""
    if ":" in text:
        start, stop, step = _fields(text, name, "start:stop:step")
        if step <= 0:
            raise VibroError(f"{name}: step must be > 0 in start:stop:step, got {step:g}")
        if stop < start:
            raise VibroError(f"{name}: range {text!r} is inverted (stop < start)")
        count = math.floor((stop - start) / step + 1e-9) + 1
        check_range(count, text, name)
        return start + step * np.arange(count)
    try:
        values = np.array([float(v) for v in text.split(",")])
    except (ValueError, OverflowError):
        raise VibroError(f"{name}: expected start:stop:step or a list of numbers, got {text!r}") from None
    if values.size == 0 or not np.isfinite(values).all():
        raise VibroError(f"{name}: expected finite numbers, got {text!r}")
    return values


def axis_values(param: str, values: str | Sequence) -> tuple[tuple[float, ...], tuple[str, ...]]:
    """(values, categories) of the second sweep axis ``param`` from a text or a sequence: for a
    categorical MuJoCo setting (``mujoco.integrator``), its names ("Euler,RK4") as categories and
    their indices as values; else numbers (``parse_range`` of a text) and no categories."""
    setting = param.removeprefix(SWEEP_PREFIX)
    if param.startswith(SWEEP_PREFIX) and setting in CATEGORICAL:
        names = values.split(",") if isinstance(values, str) else values
        names = tuple(str(n).strip() for n in names)
        accepted = CATEGORICAL[setting]
        for name in names:
            if name not in accepted:
                raise VibroError(
                    f"param {param}: unknown {name!r}; accepted: a comma list of {', '.join(accepted)}"
                )
            if names.count(name) > 1:
                raise VibroError(f"param {param}: {name} is given twice")
        return tuple(float(i) for i in range(len(names))), names
    if isinstance(values, str):
        return tuple(parse_range(values, name=f"param {param}").tolist()), ()
    return tuple(np.atleast_1d(np.asarray(values, dtype=float)).tolist()), ()


def parse_bounds(text: str, *, name: str, positive: bool = False) -> tuple[float, float]:
    """``LO:HI``, an interval with no step (a continuation's or a sampling box's), LO < HI
    (positive: 0 < LO)."""
    low, high = _fields(text, name, "LO:HI")
    if not low < high or (positive and not low > 0):
        raise VibroError(f"{name}: expected {'0 < ' if positive else ''}LO < HI, got {text!r}")
    return low, high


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
    categories: the names of a categorical second axis (``mujoco.integrator``,
      ``vibro.engines.mujoco.options.CATEGORICAL``), in the sweep's order; its values are then the
      indices 0, 1, ... into them (``axis_values``).
    confirm: re-run the points whose label is uncertain at half the engine's step, and label
      those whose label changes "step-dependent" (the confirmation pass, ``vibro.sweeps.run``).
      Only a stepped engine's sweep that is not a hysteresis sweep has one: elsewhere (the exact
      engine has no step, and a hysteresis sweep's points start from each other) it is set False.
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
    categories: tuple[str, ...] = ()
    lyapunov: bool = False
    early_stop: bool = True
    tol: float = EARLY_STOP_RTOL
    min_points: int = 8
    min_time: float | None = None
    extend: int = EXTEND
    settle: bool = False
    confirm: bool = True
    follow: str | None = None
    chunk: int = 64
    nthread: int = 0
    d0: float = DEFAULT_D0

    def __post_init__(self) -> None:
        check_types(self)
        omega = np.asarray(self.omega, dtype=float)
        if omega.size == 0:
            raise VibroError("omega: the range is empty")
        check_range(omega.size, f"{omega.size} values", "omega")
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
                    f"or {', '.join(SWEEP_PREFIX + n for n in [*SWEEPABLE, *CATEGORICAL])}"
                )
            if len(self.values) == 0:
                raise VibroError(f"param {self.param}: the range is empty")
            check_range(len(self.values), f"{len(self.values)} values", f"param {self.param}")
            object.__setattr__(self, "categories", tuple(self.categories))
            categorical = self.param.removeprefix(SWEEP_PREFIX) in CATEGORICAL and setting
            if categorical and tuple(self.values) != tuple(range(len(self.categories))):
                raise VibroError(
                    f"param {self.param}: a categorical axis: its values are the indices 0, 1, ... of its "
                    f"categories {self.categories} (vibro.sweeps.config.axis_values), got {self.values}"
                )
            if self.categories and not categorical:
                raise VibroError(f"param {self.param}: takes numbers, not categories {self.categories}")
            for v in self.values:  # each value must make a valid run, of a length one run may have
                check_steps(self.run_at(float(v)), float(omega.min()))
        elif self.categories:
            raise VibroError("categories: a 1-D sweep has no second axis to name")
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
        if ENGINE_KINDS[self.run.engine].exact or self.follow is not None:  # no step, or no pass
            object.__setattr__(self, "confirm", False)
        if self.extend < 1:
            raise VibroError(f"extend: must be >= 1 (1: no extension), got {self.extend}")
        if self.extend * self.run.periods > MAX_PERIODS:
            raise VibroError(
                f"extend: {self.extend} x {self.run.periods} periods is {self.extend * self.run.periods:.3g} "
                f"periods of one run; at most {MAX_PERIODS:.0e}"
            )
        if not (math.isfinite(self.d0) and self.d0 > 0):
            raise VibroError(f"d0: the LLE's initial separation must be > 0, got {self.d0}")
        if self.chunk < 1:
            raise VibroError(f"chunk: must be >= 1, got {self.chunk}")
        if self.nthread < 0:
            raise VibroError(f"threads: must be >= 0 (0: all cores), got {self.nthread}")

        check_steps(self.run, float(omega.min()))
        check_result_size(math.prod(self.shape), self.run.periods, self.run.dim)

    def run_at(self, value: float) -> RunConfig:
        """The run of one value of the second axis: a system parameter, or a MuJoCo setting
        (``mujoco.NAME``, ``vibro.engines.mujoco.options.with_setting``; of a categorical one, the index
        of its category); checked like any RunConfig."""
        if self.param.startswith(SWEEP_PREFIX):
            setting = self.categories[int(value)] if self.categories else value
            model = with_setting(self.run.model, self.param.removeprefix(SWEEP_PREFIX), setting)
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
        d["omega"], d["values"], d["categories"] = list(self.omega), list(self.values), list(self.categories)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> SweepConfig:
        d, run = dict(d), dict(d["run"])
        if "coarse_dt" in d:  # written before coarse_dt moved into the run config
            run["coarse_dt"] = d.pop("coarse_dt")
        d.setdefault("extend", 1)  # written before undecided runs were extended
        d.setdefault("follow", None)
        d.setdefault("confirm", False)  # written before the confirmation pass
        d["run"] = RunConfig.from_dict(run)
        d["omega"], d["values"] = tuple(d["omega"]), tuple(d["values"])
        d["categories"] = tuple(d.get("categories", ()))  # written before categorical axes
        return cls(**d)

    def fingerprint(self) -> str:
        """Hash of everything that determines the results (resume checks it)."""
        d = self.to_dict()
        d.pop("chunk")
        d.pop("nthread")
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
