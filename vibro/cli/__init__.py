"""vibro.cli."""
