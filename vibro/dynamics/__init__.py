"""vibro.dynamics."""
