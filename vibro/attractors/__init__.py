"""vibro.attractors."""
