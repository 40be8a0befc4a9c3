"""vibro.sweeps."""
