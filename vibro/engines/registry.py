"""The engines by name, each with what the rest of vibro needs to know about it.

Callers look these fields up instead of comparing engine names, so a new engine is
one more ``EngineKind`` here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from vibro.engines.base import Engine
from vibro.engines.mujoco.engine import MujocoEngine
from vibro.engines.reference import ReferenceEngine
from vibro.systems.base import System

if TYPE_CHECKING:
    from vibro.dynamics.simulate import RunConfig


@dataclass(frozen=True, kw_only=True)
class EngineKind:
    """One engine, declared.

    name: its registry name (``RunConfig.engine``, ``--engine``).
    title: how labels name it ("MuJoCo", "reference").
    build: (system, omega (n,), run config, samples_per_period, nthread) -> the engine.
    lyapunov_methods: the engine class's own (the default first).
    exact: no timestep (dt NaN): sampled at a chosen spacing, and drawn as the reference the
      stepped engines are measured against.
    mujoco_model: steps the MJCF model, so RunConfig.model (obstacle, integrator, timestep) and
      coarse_dt apply and the obstacle force is c3 (x2 - B) only; otherwise the system's penalty
      law is solved, in the form RunConfig.obstacle_force.
    """

    name: str
    title: str
    build: Callable[[System, np.ndarray, RunConfig, int, int], Engine]
    lyapunov_methods: tuple[str, ...]
    exact: bool
    mujoco_model: bool

    @property
    def lyapunov_method(self) -> str:
        """The default LLE method."""
        return self.lyapunov_methods[0]


def _mujoco(system: System, omega: np.ndarray, run: RunConfig, samples_per_period: int, nthread: int):
    return MujocoEngine(
        system,
        omega,
        options=run.model,
        samples_per_period=samples_per_period,
        coarse_dt=run.coarse_dt,
        model_path=run.model_path,
        nthread=nthread,
    )


def _reference(system: System, omega: np.ndarray, run: RunConfig, samples_per_period: int, nthread: int):
    return ReferenceEngine(system, omega)


ENGINE_KINDS: dict[str, EngineKind] = {
    kind.name: kind
    for kind in (
        EngineKind(
            name=MujocoEngine.name,
            title="MuJoCo",
            build=_mujoco,
            lyapunov_methods=MujocoEngine.lyapunov_methods,
            exact=False,
            mujoco_model=True,
        ),
        EngineKind(
            name=ReferenceEngine.name,
            title="reference",
            build=_reference,
            lyapunov_methods=ReferenceEngine.lyapunov_methods,
            exact=True,
            mujoco_model=False,
        ),
    )
}
ENGINES = tuple(ENGINE_KINDS)
