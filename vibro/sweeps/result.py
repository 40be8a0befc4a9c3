"""A sweep's results (``SweepResult``): the grid's arrays with the configuration that made them,
written atomically and read back with one-line errors."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vibro._files import read_npz, write_npz
from vibro._version import __version__, made_by
from vibro.engines.registry import ENGINE_KINDS
from vibro.errors import VibroError
from vibro.sweeps.config import SweepConfig

if TYPE_CHECKING:
    import xarray
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

STATUS = ("pending", "ok", "diverged", "error")


@dataclass(frozen=True, kw_only=True)
class PointArrays:
    """The arrays of settled runs over a grid G: a sweep's, a basin map's or one chunk's.

    poincare: G + (k, d) section points (q1, q1', ..., qN, qN'), NaN-padded.
    count: G, points kept; lle: G, 1/s (NaN when not computed or failed).
    status: G, one of STATUS; message: G, why a point failed.
    period: G, detected period k (0: none found).
    dt: G, timestep used (s; NaN for the exact reference); sim_time: G, s simulated.
    """

    poincare: np.ndarray
    count: np.ndarray
    lle: np.ndarray
    status: np.ndarray
    message: np.ndarray
    period: np.ndarray
    dt: np.ndarray
    sim_time: np.ndarray

    @staticmethod
    def pending(grid: tuple[int, ...], periods: int, dim: int, *, status: str = "pending") -> dict:
        """The arrays of a grid whose every point has ``status``, by field name."""
        return dict(
            poincare=np.full(grid + (periods, dim), np.nan),
            count=np.zeros(grid, dtype=np.int64),
            lle=np.full(grid, np.nan),
            status=np.full(grid, status, dtype="<U8"),
            message=np.full(grid, "", dtype=object),
            period=np.zeros(grid, dtype=np.int64),
            dt=np.full(grid, np.nan),
            sim_time=np.zeros(grid),
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays as a result file holds them, by field name."""
        out = {name: getattr(self, name) for name in ARRAYS}
        return out | {"status": self.status.astype("<U8"), "message": self.message.astype(str)}

    @staticmethod
    def read(file: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The arrays of a result file (``read_npz``), by field name."""
        out = {name: file[name] for name in ARRAYS}
        return out | {"status": out["status"].astype("<U8"), "message": out["message"].astype(object)}

    def store(self, done: ChunkResult) -> None:
        """Write a chunk's arrays into these, at ``done.chunk.index``."""
        for name in ARRAYS:
            getattr(self, name)[done.chunk.index] = getattr(done, name)


ARRAYS = tuple(f.name for f in dataclasses.fields(PointArrays))


# the confirmation pass's arrays (``SweepResult``): confirm_NAME holds a chunk's NAME at dt / 2
CONFIRMED = ("status", "period", "lle", "dt", "sim_time")
CONFIRM_ARRAYS = tuple(f"confirm_{name}" for name in CONFIRMED)


@dataclass(frozen=True, kw_only=True)
class SweepResult(PointArrays):
    """Sweep results: the ``PointArrays`` of grid G = (n,) or (m, n) (``SweepConfig.shape``) with
    the configuration that made them; wall_time: s of the whole sweep.

    confirm_status, confirm_period, confirm_lle, confirm_dt, confirm_sim_time: G, each uncertain
    point's run at half the step (the confirmation pass, ``vibro.sweeps.run``): its status ("" where
    not confirmed), period (0: none found, or not confirmed), LLE (1/s; NaN), dt (s; NaN) and s
    simulated (0). None: no point confirmed.
    """

    config: SweepConfig
    wall_time: float
    confirm_status: np.ndarray | None = None
    confirm_period: np.ndarray | None = None
    confirm_lle: np.ndarray | None = None
    confirm_dt: np.ndarray | None = None
    confirm_sim_time: np.ndarray | None = None

    def __post_init__(self) -> None:
        unconfirmed = PointArrays.pending(self.status.shape, 0, 0, status="")
        for name in CONFIRMED:
            if getattr(self, f"confirm_{name}") is None:
                object.__setattr__(self, f"confirm_{name}", unconfirmed[name])

    @property
    def confirmed(self) -> np.ndarray:
        """G bool: the points the confirmation pass has re-run at dt / 2."""
        return self.confirm_status != ""

    def store_confirmed(self, done: ChunkResult) -> None:
        """Write a chunk's arrays at dt / 2 into the confirm arrays, at ``done.chunk.index``."""
        for name in CONFIRMED:
            getattr(self, f"confirm_{name}")[done.chunk.index] = getattr(done, name)

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays as a result file holds them, the confirmation's included, by field name."""
        confirm = {name: getattr(self, name) for name in CONFIRM_ARRAYS}
        return super().arrays() | confirm | {"confirm_status": self.confirm_status.astype("<U8")}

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
            names = (
                np.asarray(self.config.categories)[self.values.astype(int)]
                if self.config.categories
                else None
            )
            values = self.values if names is None else names
            coords[self.config.param] = (self.config.param, values, {"units": self.config.param_unit})
        return xarray.Dataset(
            {
                "poincare": ((*grid, "point", "state"), self.poincare),
                "count": (grid, self.count),
                "lle": (grid, self.lle, {"units": "1/s"}),
                "period": (grid, self.period),
                "status": (grid, self.status),
                "confirm_period": (grid, self.confirm_period),
                "confirm_lle": (grid, self.confirm_lle, {"units": "1/s"}),
            },
            coords=coords,
            attrs={"config": json.dumps(self.config.to_dict()), "vibro": __version__},
        )

    def plot(self, *, ax: Axes | None = None) -> Figure:
        """A 1-D sweep's bifurcation diagram (``vibro.plots.results.bifurcation_diagram``) into ``ax``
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


@dataclass(frozen=True, kw_only=True)
class ChunkResult(PointArrays):
    """The ``PointArrays`` of the k points of ``chunk``, each (k, ...); chunk: a ``Chunk``, or any
    task with an ``index`` into a result's arrays."""

    chunk: Any


def empty_result(config: SweepConfig) -> SweepResult:
    """A result with every point pending."""
    arrays = PointArrays.pending(config.shape, config.run.periods, config.run.dim)
    return SweepResult(config=config, wall_time=0.0, **arrays)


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
    arrays = dict(omega=np.asarray(cfg.omega), **result.arrays(), meta=np.array(json.dumps(meta)))
    if cfg.param:
        arrays[cfg.param] = np.asarray(cfg.values)
        arrays["values"] = np.asarray(cfg.values)
    write_npz(path, arrays)


def load_sweep(path: Path | str) -> SweepResult:
    """Read a sweep file: the results with the configuration that made them."""
    a = read_npz(path, "sweep file")
    try:
        meta = a["meta"]
        config = SweepConfig.from_dict(meta["config"])
        confirm = {name: a[name] for name in CONFIRM_ARRAYS if name in a}  # none before 0.3.0
        if "confirm_status" in confirm:
            confirm["confirm_status"] = confirm["confirm_status"].astype("<U8")
        result = SweepResult(
            config=config, wall_time=float(meta["wall_time"]), **PointArrays.read(a), **confirm
        )
        shapes = {result.status.shape, result.poincare.shape[:-2], result.confirm_status.shape}
        if shapes != {config.shape}:
            raise ValueError("array shapes do not match the configuration")
        return result
    except (ValueError, KeyError, TypeError, OverflowError) as exc:
        raise VibroError(f"sweep file {str(path)!r}: corrupt or not a vibro sweep ({exc})") from None
