"""The modelled systems, each a ``System`` (see ``vibro.systems.base``), and their registry."""

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from vibro.params import QuarterCarParams, VibroImpactParams
from vibro.systems.base import Surface, System
from vibro.systems.quarter_car import QuarterCar
from vibro.systems.vibro_impact import VibroImpact


@dataclass(frozen=True)
class SystemKind:
    """A system as configurations name it.

    system: its class (class attributes: ``state_labels``, ``mujoco_stepping``, ...).
    params: its parameter class; ``params()`` holds the paper's values.
    build: (params, obstacle_force) -> the System; only the vibro-impact system has a form other
      than "offset".
    """

    system: type
    params: type
    build: Callable[[Any, str], System]


SYSTEMS: dict[str, SystemKind] = {
    VibroImpact.name: SystemKind(VibroImpact, VibroImpactParams, VibroImpact),
    QuarterCar.name: SystemKind(QuarterCar, QuarterCarParams, lambda params, _force: QuarterCar(params)),
}

__all__ = ["SYSTEMS", "QuarterCar", "Surface", "System", "SystemKind", "VibroImpact"]
