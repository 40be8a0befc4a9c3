"""Engines: a small stepping interface (``vibro.engines.base.Engine``) with two implementations.

``vibro.engines.mujoco`` steps the MJCF model in batches on all cores, and holds every piece of
MuJoCo knowledge (options, MJCF, forces); ``vibro.engines.reference`` solves the penalty-spring
ODE exactly, region by region. ``vibro.engines.registry`` declares, by name, what callers need
to know about each.
"""
