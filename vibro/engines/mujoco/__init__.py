"""vibro.engines.mujoco."""
