"""vibro's version: pyproject.toml's, the one place it is written."""

from importlib.metadata import PackageNotFoundError, version

RESUMABLE_WITH = ("vibro", "mujoco")  # a checkpoint resumes only with the versions that made it

try:
    __version__ = version("vibro")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0+unknown"


def made_by() -> dict[str, str]:
    """What made a result file: the vibro, MuJoCo, NumPy and Python versions and the platform."""
    import platform
    from importlib.metadata import version as installed

    return {
        "vibro": __version__,
        "mujoco": installed("mujoco"),
        "numpy": installed("numpy"),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }
