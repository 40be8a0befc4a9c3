"""vibro.orbits."""
