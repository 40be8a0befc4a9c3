"""Engines: a small stepping interface (``Engine``) with two implementations.

``MujocoEngine`` steps the MJCF model in batches on all cores; ``ReferenceEngine``
solves the penalty-spring ODE exactly, region by region. The analyses in
``vibro.poincare`` and ``vibro.lyapunov`` run on either.
"""

from vibro.engines.base import Engine, Segment
from vibro.engines.mujoco import MujocoEngine
from vibro.engines.reference import ReferenceEngine

ENGINES = ("mujoco", "reference")

__all__ = ["ENGINES", "Engine", "MujocoEngine", "ReferenceEngine", "Segment"]
