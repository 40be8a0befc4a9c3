"""Result files: outputs checked before any work, and .npz files read with one-line errors.

Every command's outputs go through ``check_output`` before a simulation starts (``vibro.cli.main``
checks them all in one place), and every loader reads through ``read_npz``.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
import zlib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from vibro.errors import VibroError

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
SUFFIXES = {"npz": (".npz",), "figure": FIGURE_SUFFIXES, "csv": (".csv",), "rrd": (".rrd",)}


def check_output(path: Path | str | None, field: str, kind: str) -> None:
    """Refuse, in one line naming ``field``, an output that cannot be written: an empty path, a
    folder where a file goes (or a file where a folder goes), a missing or read-only parent, a
    read-only file, or a suffix other than ``kind``'s ("npz", "figure", "csv", "rrd"; "dir": a
    folder, created if missing). None: no output."""
    if path is None:
        return
    if str(path).strip() == "":
        raise VibroError(f"{field}: an empty path; give a file name")
    p = Path(path).expanduser()
    if kind == "dir":
        if p.exists() and not p.is_dir():
            raise VibroError(f"{field}: cannot write in {str(path)!r}: it is a file, not a folder")
    elif p.is_dir():
        raise VibroError(f"{field}: cannot write {str(path)!r}: it is a folder")
    elif p.suffix.lower() not in SUFFIXES[kind]:
        raise VibroError(f"{field}: {str(path)!r} must end in {', '.join(SUFFIXES[kind])}")
    parent = p.resolve().parent
    if not parent.is_dir():
        raise VibroError(f"{field}: cannot write {str(path)!r}: folder {str(parent)!r} does not exist")
    if p.exists() and not p.is_dir():
        writable = os.access(p, os.W_OK)
    else:  # a file made in its folder tells what permissions alone do not (root, /proc, read-only mounts)
        try:
            with tempfile.TemporaryFile(dir=p if p.is_dir() else parent):
                writable = True
        except OSError:
            writable = False
    if not writable:
        raise VibroError(f"{field}: cannot write {str(path)!r}: its folder is not writable")


def check_new(paths: Iterable[Path], field: str, args: Any, *, resumable: bool = False) -> None:
    """Refuse, in one line naming ``field`` and the path, the first of ``paths`` that exists, unless
    ``args.force`` or ``args.resume`` (a resumed run writes its outputs again); ``resumable``: the
    file is one --resume continues, and the line says so."""
    if getattr(args, "force", False) or getattr(args, "resume", False):
        return
    for path in paths:
        if Path(path).exists():
            how = "--resume to continue it or --force" if resumable else "--force"
            raise VibroError(f"{field}: {str(path)!r} exists; give {how} to write over it")


def read_npz(path: Path | str, what: str, names: tuple[str, ...] | None = None) -> dict[str, Any]:
    """The arrays of a vibro .npz file (``names``, or all) and its ``meta`` JSON (as a dict under
    "meta"); any file that is not one (missing, truncated, corrupt, text, pickled, no meta) is
    one line naming ``what`` ("sweep file", ...)."""
    try:
        with np.load(path, allow_pickle=False) as f:
            if not isinstance(f, np.lib.npyio.NpzFile):
                raise ValueError("not an .npz archive")
            arrays = {k: f[k] for k in (f.files if names is None else (*names, "meta"))}
        arrays["meta"] = json.loads(str(arrays["meta"]))
        return arrays
    except FileNotFoundError:
        raise VibroError(f"{what} {str(path)!r}: no such file") from None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        reason = "not an .npz archive" if "pickle" in str(exc) else f"{type(exc).__name__}: {exc}"
        raise VibroError(
            f"{what} {str(path)!r}: corrupt or not a vibro file ({reason.splitlines()[0]})"
        ) from None


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write an .npz atomically: to ``path.partial``, then renamed (a kill leaves the previous file)."""
    tmp = path.with_name(path.name + ".partial")
    try:
        with tmp.open("wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    except OSError as exc:
        raise VibroError(f"out: cannot write {str(path)!r}: {exc.strerror}") from None
