"""vibro: a MuJoCo toolkit for impact (non-smooth) dynamics."""

__version__ = "0.1.0"
