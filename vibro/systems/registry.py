"""The shipped systems, by name (``SYSTEM_FILES``), and ``load_system``, which also takes the
path of any system file."""

from __future__ import annotations

from pathlib import Path

from vibro._kinds import path_of
from vibro.errors import VibroError
from vibro.systems.description import SystemDescription, load_system_file

_HERE = Path(__file__).resolve().parent
SYSTEM_FILES: dict[str, Path] = {
    "vibro-impact": _HERE / "vibro_impact.toml",
    "quarter-car": _HERE / "quarter_car.toml",
}


def load_system(name_or_path: str | Path) -> SystemDescription:
    """A shipped system by name, or a system file by path."""
    path_of(name_or_path, "system")
    if str(name_or_path) in SYSTEM_FILES:
        return load_system_file(SYSTEM_FILES[str(name_or_path)])
    path = Path(name_or_path)
    try:
        exists = path.exists()
    except OSError as exc:  # a name the file system refuses (too long, ...)
        raise VibroError(f"system: cannot read {str(name_or_path)[:60]!r}...: {exc.strerror}") from None
    if path.suffix != ".toml" and not exists:
        raise VibroError(
            f"system: unknown {str(name_or_path)!r}; accepted: {', '.join(SYSTEM_FILES)} "
            "or a system .toml file"
        )
    if exists and not path.is_file():  # a folder, a device (/dev/zero never ends), a pipe
        raise VibroError(f"system: {str(name_or_path)!r} is not a file")
    return load_system_file(path)
