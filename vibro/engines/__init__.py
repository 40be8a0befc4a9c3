"""Engines: a small stepping interface (``Engine``) with two implementations.

``MujocoEngine`` steps the MJCF model in batches on all cores; ``ReferenceEngine``
solves the penalty-spring ODE exactly, region by region. The analyses in
``vibro.poincare`` and ``vibro.lyapunov`` run on either. ``ENGINE_KINDS`` declares,
by name, what callers need to know about each (``vibro.engines.registry``).
"""

from vibro.engines.base import Engine, Segment
from vibro.engines.mujoco import MujocoEngine
from vibro.engines.reference import ReferenceEngine
from vibro.engines.registry import ENGINE_KINDS, ENGINES, EngineKind

__all__ = ["ENGINES", "ENGINE_KINDS", "Engine", "EngineKind", "MujocoEngine", "ReferenceEngine", "Segment"]
