"""Visualisation back ends. ``vibro.viz.rerun`` replays runs in the Rerun viewer (imported on demand)."""
