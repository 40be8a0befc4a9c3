"""A continuation's result files: ``branches.npz``, ``branches.csv`` and ``bifurcations.csv``."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from vibro._version import made_by
from vibro.errors import VibroError
from vibro.orbits.continuation.problem import Bifurcation, Continuation

FILES = ("branches.npz", "branches.csv", "bifurcations.csv")  # what save_continuation writes


def save_continuation(result: Continuation, directory: Path | str) -> list[Path]:
    """Write ``branches.npz`` and ``branches.csv`` (one row per point; the npz also has one entry
    per branch: period, origin, return, end) and ``bifurcations.csv``."""
    directory = Path(directory)
    branches = result.branches
    rows = [(i, j) for i, br in enumerate(branches) for j in range(len(br.values))]
    cat = {
        f: np.concatenate([getattr(br, f) for br in branches])
        for f in ("values", "state", "multipliers", "stable", "min_gap", "peak_gap", "impacts")
    }
    d = len(result.labels)
    branch = np.array([i for i, _ in rows], dtype=np.int64)
    periods = np.array([branches[i].period for i, _ in rows], dtype=np.int64)
    bifs = result.bifurcations
    shown = result.labels[result.plotted]

    def at(bif: Bifurcation | None) -> float:
        return np.nan if bif is None else bif.value

    paths = [directory / name for name in FILES]
    try:
        np.savez(
            paths[0],
            param=np.array(result.param),
            labels=np.array(result.labels),
            plotted=np.array(result.plotted),
            branch=branch,
            period=periods,
            **cat,
            branch_period=np.array([br.period for br in branches], dtype=np.int64),
            branch_origin=np.array([at(br.origin) for br in branches]),
            branch_returns=np.array([at(br.returns) for br in branches]),
            branch_end=np.array([br.end for br in branches]),
            bif_kind=np.array([b.kind for _, b in bifs], dtype="<U16"),
            bif_value=np.array([b.value for _, b in bifs]),
            bif_branch=np.array([i for i, _ in bifs], dtype=np.int64),
            bif_period=np.array([b.period for _, b in bifs], dtype=np.int64),
            bif_state=np.array([b.state for _, b in bifs]).reshape(len(bifs), d),
            bif_multipliers=np.array([b.multipliers for _, b in bifs]).reshape(len(bifs), d),
            bif_bracket=np.array([b.bracket for _, b in bifs]),
            wall_time=np.array(result.wall_time),
            meta=json.dumps({"made_by": made_by(), "param": result.param}),
        )
        with paths[1].open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(
                ["branch", "period", result.param, *result.labels]
                + [f"abs_mu{i}" for i in range(1, d + 1)]
                + ["stable", "min_gap", "peak_gap", "impacts"]
            )
            for n in range(len(branch)):
                w.writerow(
                    [branch[n], periods[n], f"{cat['values'][n]:.10g}"]
                    + [f"{v:.12g}" for v in cat["state"][n]]
                    + [f"{abs(v):.6g}" for v in cat["multipliers"][n]]
                    + [int(cat["stable"][n]), f"{cat['min_gap'][n]:.6g}", f"{cat['peak_gap'][n]:.6g}"]
                    + [cat["impacts"][n]]
                )
        with paths[2].open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["kind", result.param, "period", "branch", shown, "abs_mu1", "bracket"])
            for i, b in bifs:
                w.writerow(
                    [b.kind, f"{b.value:.9g}", b.period, i, f"{b.state[result.plotted]:.9g}"]
                    + [f"{abs(b.multipliers[0]):.6g}", b.bracket_text]
                )
    except OSError as exc:
        raise VibroError(f"out: cannot write in {str(directory)!r}: {exc.strerror}") from None
    return paths
