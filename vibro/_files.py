"""Result files: .npz files read with one-line errors, and written atomically.

Every loader reads through ``read_npz``; what an output must be before any work is
``vibro._plan.check_outputs``.
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from vibro.errors import VibroError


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
