"""A sweep's results (``SweepResult``): the grid's arrays with the configuration that made them,
written atomically and read back with one-line errors."""

from __future__ import annotations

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


def store_chunk(result: Any, done: ChunkResult) -> None:
    """Write a chunk's arrays into a result's (arrays of the same names, at ``done.chunk.index``)."""
    index = done.chunk.index
    for name in ("poincare", "count", "lle", "status", "message", "period", "dt", "sim_time"):
        getattr(result, name)[index] = getattr(done, name)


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
