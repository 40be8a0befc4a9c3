"""The modelled systems, each a ``System`` (see ``vibro.systems.base``)."""

from vibro.systems.base import Surface, System
from vibro.systems.vibro_impact import VibroImpact

SYSTEMS = {"vibro-impact": VibroImpact}

__all__ = ["SYSTEMS", "Surface", "System", "VibroImpact"]
