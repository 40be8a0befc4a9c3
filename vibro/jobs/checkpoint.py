"""Checkpointed jobs: what a job resumes from (``resumable``), its results stored as tasks finish
and saved atomically at most every CHECKPOINT_SECONDS (``checkpointed``), and its progress bar."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from vibro._files import read_npz
from vibro._plan import Output, check_outputs, cost_line
from vibro._version import RESUMABLE_WITH, made_by
from vibro.errors import VibroError

CHECKPOINT_SECONDS = 5.0  # the longest a kill can lose (a grid of 10^5 points is a big file)


def resumable(
    config, out: Path | None, *, resume: bool, force: bool, load: Callable, empty: Callable, kind: str
):
    """What a checkpointed job starts from: ``load(out)`` when resuming (it must have been made by
    this configuration: the same ``fingerprint()``), else ``empty(config)``; ``out`` must be
    writable, and new but with ``force`` or ``resume`` (``vibro._plan.check_outputs``). kind names
    the file in the errors ("sweep", "basins")."""
    check_outputs([Output("out", out, "npz", resumable=True)], force=force, resume=resume)
    if resume:
        if out is None or not out.exists():
            raise VibroError(f"resume: no {kind} file {str(out)!r} to resume")
        result = load(out)
        if result.config.fingerprint() != config.fingerprint():
            raise VibroError(f"resume: {str(out)!r} was made by a different {kind} configuration")
        theirs, here = read_npz(out, f"{kind} file", ())["meta"].get("made_by", {}), made_by()
        for package in RESUMABLE_WITH:
            if theirs.get(package) != here[package]:
                raise VibroError(
                    f"resume: {str(out)!r} was made with {package} {theirs.get(package, 'unknown')}, this is "
                    f"{here[package]}: its points would mix two versions' results; start it afresh"
                )
    else:
        result = empty(config)
    return result


def checkpointed(
    results: Iterable[Any],
    *,
    store: Callable[[Any], object],
    save: Callable[[], object] | None,
    bar,
    every: float = CHECKPOINT_SECONDS,
) -> None:
    """Store each finished task's result, calling ``save`` (an atomic write) at most every
    ``every`` s and once more at the end, also when interrupted (Ctrl-C, a kill, an error)."""
    saved, unsaved = -math.inf, False
    try:
        for done in results:
            store(done)
            unsaved = True
            if save is not None and time.monotonic() - saved >= every:
                save()
                saved, unsaved = time.monotonic(), False
    finally:
        if save is not None and unsaved:
            save()
        bar.close()


def progress_bar(
    total: int, initial: int, *, enabled: bool, desc: str = "sweep", estimate: float | None = None
):
    """A ``tqdm.auto`` bar: a widget in a notebook, else on stderr when it is a terminal; off
    unless enabled. Enabled, the job's estimated cost (s of one core, ``vibro._plan.cost_line``) is
    a line on stderr first."""
    import tqdm as std
    from tqdm.auto import tqdm

    if enabled and estimate is not None:
        print(f"{desc}: {cost_line(estimate)}", file=sys.stderr)

    shown = enabled and (tqdm is not std.tqdm or sys.stderr.isatty())
    return tqdm(total=total, initial=initial, unit="pt", desc=desc, file=sys.stderr, disable=not shown)
