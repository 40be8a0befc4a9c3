"""The modelled systems, each a ``System`` (see ``vibro.systems.base``)."""

from vibro.systems.base import Surface, System
from vibro.systems.quarter_car import QuarterCar
from vibro.systems.vibro_impact import VibroImpact

SYSTEMS = {"vibro-impact": VibroImpact, "quarter-car": QuarterCar}

__all__ = ["SYSTEMS", "QuarterCar", "Surface", "System", "VibroImpact"]
