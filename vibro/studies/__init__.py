"""vibro.studies."""
