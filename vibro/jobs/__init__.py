"""vibro.jobs."""
