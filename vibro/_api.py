"""vibro's Python entry points: a system, a function, keyword options (``vibro.__init__``).

Each function builds the same config types the CLI builds, from the same defaults, so that
``vibro.dynamics.simulate(omega=6)`` is ``vibro simulate --omega 6`` bit for bit, and is refused
before any work by the same rules (``vibro._plan``): an existing output without ``force=True``
(``--force``), a run estimated above an hour of one core without ``yes=True`` (``--yes``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vibro._files import read_npz
from vibro._kinds import path_of
from vibro._plan import check_range, initial_state
from vibro.dynamics.simulate import DEFAULT_LYAPUNOV_TIME, RunConfig, RunResult, load_run
from vibro.dynamics.simulate import simulate as _simulate
from vibro.engines.mujoco.options import ModelOptions
from vibro.errors import VibroError
from vibro.sweeps.config import SWEEP_PERIODS, SweepConfig, axis_values, parse_range
from vibro.sweeps.result import SweepResult, load_sweep
from vibro.sweeps.run import run_sweep
from vibro.systems.description import Parameters
from vibro.systems.oscillator import ImpactOscillator
from vibro.systems.registry import load_system

_MODEL_OPTIONS = ("obstacle", "dt", "integrator", "solref", "solimp", "stop_solref", "stop_solimp")


def simulate(
    system: str | Path = "vibro-impact",
    *,
    omega: float,
    engine: str = "mujoco",
    params: Mapping[str, float] | None = None,
    lyapunov: bool = False,
    lyapunov_time: float = DEFAULT_LYAPUNOV_TIME,
    **options: Any,
) -> RunResult:
    """One run at ``omega`` (rad/s): the kept trajectory, its section points and, with
    ``lyapunov``, the LLE averaged over ``lyapunov_time`` s (default 200 s; ``vibro simulate``).

    system: a shipped system's name or a system file's path; params: overrides of its
    parameters (SI). options: MuJoCo's ``obstacle``, ``dt`` (s), ``integrator``, ``solref``,
    ``solimp``, ``stop_solref`` and ``stop_solimp`` (stop name -> values), and any other
    ``RunConfig`` field (transient s, periods, coarse_dt s, sample_dt s, obstacle_force,
    lyapunov_method, initial_state: all 2N values, or state components by the names
    ``--initial-state`` takes, {"x2": 0.01, "v2": 0.1} or "x2=0.01,v2=0.1", the others 0).
    Omitted, each is the CLI's default.
    """
    lle_time = lyapunov_time if lyapunov else 0.0
    run = _run_config(system, engine, params, options, omega=omega, lyapunov_time=lle_time)
    return _simulate(run)


def sweep(
    system: str | Path = "vibro-impact",
    *,
    omega: str | Sequence[float] | np.ndarray,
    engine: str = "mujoco",
    params: Mapping[str, float] | None = None,
    param: str | None = None,
    values: str | Sequence[float] | np.ndarray = (),
    periods: int = SWEEP_PERIODS,
    out: Path | str | None = None,
    resume: bool = False,
    force: bool = False,
    yes: bool = False,
    progress: bool = True,
    client: Any = None,
    **options: Any,
) -> SweepResult:
    """Section points, period labels and (with ``lyapunov=True``) LLEs over ``omega`` (rad/s:
    "start:stop:step" or values), and over ``values`` of the parameter ``param`` for a 2-D sweep
    (``vibro sweep``; a MuJoCo setting ``mujoco.NAME``, the integrator's by names: "Euler,RK4").

    periods: the most section points kept per point (default 100); out: checkpointed there as chunks finish,
    and resumed with ``resume``; an ``out`` that exists is refused unless ``force`` (``--force``)
    or ``resume``; a sweep estimated above an hour of one core (``vibro._plan.sweep_seconds``) is
    refused unless ``yes`` (``--yes``), as the CLI refuses them; progress: the bar and the
    estimate on stderr; client: a ``distributed.Client`` to run the chunks on.
    options: the ``SweepConfig`` fields (lyapunov, early_stop, tol, min_points, min_time s,
    extend, confirm (default on: MuJoCo's uncertain points re-run at dt/2), follow, chunk, nthread)
    and the per-run options of ``simulate``.
    """
    sweep_fields = set(SweepConfig.__dataclass_fields__) - {"run", "omega", "param", "values", "categories"}
    swept = {k: options.pop(k) for k in list(options) if k in sweep_fields}
    run = _run_config(system, engine, params, {"periods": periods, **options}, omega=1.0)
    if param is not None and not isinstance(param, str):
        raise VibroError(f"param: expected a parameter's name, got {type(param).__name__}")
    if out is not None:
        path_of(out, "out")
    if param is None and len(values):
        raise VibroError("values: given without param, the parameter they are values of")
    axis = axis_values(param, values) if param is not None else ((), ())
    config = SweepConfig(
        run=run,
        omega=tuple(_values(omega, "omega")),
        param=param,
        values=axis[0],
        categories=axis[1],
        **swept,
    )
    if client is not None and not callable(getattr(client, "submit", None)):
        raise VibroError(f"client: expected a distributed.Client, got {type(client).__name__}")
    plan = {"resume": resume, "force": force, "progress": progress, "yes": yes}
    if config.follow is not None:
        from vibro.sweeps.hysteresis import follow_sweeps

        if client is not None:
            raise VibroError("follow: a hysteresis sweep runs here (each omega needs the one before)")
        return follow_sweeps(config, {config.follow: out}, **plan)[config.follow]
    return run_sweep(config, out=out, client=client, **plan)


def load(path: Path | str) -> RunResult | SweepResult | Any:
    """Any vibro result file as its typed result: a run (``simulate``), a sweep (``sweep``), or
    basins (``vibro basins``)."""
    from vibro.attractors.basins import load_basins

    kind = _kind(path_of(path, "result file"))
    if kind == "run":
        return load_run(path)
    if kind == "basins":
        return load_basins(path)
    return load_sweep(path)


def _kind(path: Path) -> str:
    """'run', 'sweep' or 'basins', from the file's meta; one line if it is not a vibro result."""
    meta = read_npz(path, "result file", ())["meta"]
    config = meta.get("config") if isinstance(meta, dict) else None
    if not isinstance(config, dict):
        raise VibroError(f"result file {str(path)!r}: not a vibro result file (no config)")
    if "sweep" in config:
        return "basins"
    return "sweep" if "run" in config else "run"


def _run_config(
    system: str | Path,
    engine: str,
    params: Mapping[str, float] | None,
    options: dict[str, Any],
    **fields: Any,
) -> RunConfig:
    """The RunConfig of ``system`` with parameter overrides and options (MuJoCo's folded into
    ``model``, or given whole as ``model=ModelOptions(...)``); unknown option names are refused in
    one line."""
    options = dict(options)
    fields_given = {k: options.pop(k) for k in _MODEL_OPTIONS if k in options}
    if "dt" in fields_given:
        fields_given["timestep"] = fields_given.pop("dt")
    model = options.pop("model", None)
    if model is None:
        model = ModelOptions(**fields_given)
    elif not isinstance(model, ModelOptions):
        raise VibroError(f"model: expected a ModelOptions, got {type(model).__name__}")
    elif fields_given:
        raise VibroError(
            f"model: given whole and by its fields ({', '.join(sorted(fields_given))}): one of them"
        )
    unknown = set(options) - (set(RunConfig.__dataclass_fields__) - {"description", *fields})
    if unknown:
        raise VibroError(f"{sorted(unknown)[0]}: unknown option")
    name = str(system)
    description = load_system(system)
    if params is not None and not isinstance(params, Mapping):
        raise VibroError(f"params: expected a mapping name -> value, got {type(params).__name__}")
    parameters: Parameters = description.parameters.replace(**dict(params or {}))
    if "initial_state" in options:  # by name as --initial-state NAME=VALUE takes them, or all values
        options["initial_state"] = initial_state(
            options["initial_state"], ImpactOscillator(description, parameters)
        )
    return RunConfig(
        system=name,
        description=description,
        engine=engine,
        params=parameters,
        model=model,
        **fields,
        **options,
    )


def _values(values: str | Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    """(n,) floats from "start:stop:step", "a,b,c", one number or a sequence."""
    if isinstance(values, str):
        return parse_range(values, name=name)
    try:
        out = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        out = np.zeros((0, 0))
    if out.ndim != 1:
        raise VibroError(f"{name}: expected numbers, start:stop:step or a,b,c, got {values!r:.60}")
    check_range(out.size, f"{out.size} values", name)
    return out
