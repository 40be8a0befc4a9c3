"""vibro's version: pyproject.toml's, the one place it is written."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("vibro")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0+unknown"
