"""Labels of sweep results: period/chaos classification, windows, agreement of two sweeps.

Classification rule, per frequency (section points in m and m/s, LLE in 1/s):
  - "failed" if the run diverged or errored;
  - "period-k" if the sweep found period k (``vibro.sweeps.run``: points that repeat to the label
    tolerance, at least PERIOD_RTOL of the state scale and never below the engine's own error);
  - else "chaotic" if LLE > tol;
  - else "quasi-periodic" if |LLE| <= tol (no period, no exponential divergence);
  - else "periodic-slow" (LLE < -tol: contracting, but not converged within the kept
    points, or a period above 32);
  - "aperiodic" when no period was found and no LLE was computed.
tol, the chaos threshold, is the system's own (``vibro.systems.scales.lle_tolerance``): the
statistical spread of the LLE over ~100 periods, 0.02 1/s for the seed's oscillator.

Two sweeps are compared at their common resolution (``agreement``): a period-k label whose k
points repeat with a divisor d of k to the coarser engine's label tolerance counts as period-d,
since that engine cannot tell the two apart (MuJoCo's tolerance, 2.3e-5 m at its sweep dt,
merges the pairs of a period-10 orbit that split by less).

Uncertain points (``uncertain``), whose label a longer run or a finer step could change: the
labels "periodic-slow", "quasi-periodic" and "aperiodic" (no period found within the kept points),
"chaotic" points with LLE <= 2 tol (within tol of the chaos threshold), and period-k points whose
k points repeat with a divisor of k to NEAR_SPLIT label tolerances (a split of the size of the
engine's own error, which a finer step can close: MuJoCo at omega = 5.08 rad/s, period-4 split by
2.1 tolerances, is period-2 at dt / 2), all at the sweep's step and of the point's own result.
A stepped engine's sweep re-runs them at dt / 2 (the confirmation pass, ``vibro.sweeps.run``); a
point whose label at dt / 2 differs is labelled "step-dependent" (category "step-dependent"): its
label at either step is the engine's discretisation error, not a property of the dynamics.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from vibro.sweeps.labels import STEP_DEPENDENT, chaos_threshold, point_labels, step_dependent

if TYPE_CHECKING:
    from vibro.sweeps.result import SweepResult


CATEGORY = {
    "chaotic": "chaotic",
    "quasi-periodic": "quasi-periodic",
    "failed": "failed",
    STEP_DEPENDENT: STEP_DEPENDENT,
}


def classify(result: SweepResult, period: np.ndarray | None = None) -> np.ndarray:
    """Labels of a sweep, grid shape G = (n,) or (m, n) like its arrays (module docstring);
    period (G): the periods to label with, if not the sweep's own. A point whose label changes
    at dt / 2 (``step_dependent``) is "step-dependent"."""
    period = result.period if period is None else period
    labels = point_labels(period, result.lle, result.status, chaos_threshold(result))
    return np.where(step_dependent(result), STEP_DEPENDENT, labels)


UNCERTAIN_LABELS = ("periodic-slow", "quasi-periodic", "aperiodic")  # no period found
NEAR_SPLIT = 4  # label tolerances: a period-k orbit split from a divisor's by less is near the step's error
UNCERTAIN_RULE = (
    f"{', '.join(UNCERTAIN_LABELS)}, chaotic with LLE <= twice the chaos threshold, or period-k "
    f"within {NEAR_SPLIT} label tolerances of a divisor of k"
)


def uncertain(result: SweepResult) -> np.ndarray:
    """G bool: the points whose label at the sweep's step is uncertain (module docstring)."""
    labels = point_labels(result.period, result.lle, result.status, chaos_threshold(result))
    near_threshold = (labels == "chaotic") & (result.lle <= 2 * chaos_threshold(result))
    near_split = (
        (result.status == "ok")
        & (result.period > 1)
        & (coarsened_period(result, NEAR_SPLIT * label_tolerances(result)) != result.period)
    )
    return np.isin(labels, UNCERTAIN_LABELS) | near_threshold | near_split


def label_tolerances(result: SweepResult) -> np.ndarray:
    """G + (d,) each point's label tolerance (``vibro.dynamics.poincare.label_tolerance``), m and m/s."""
    from vibro.dynamics.poincare import label_tolerance
    from vibro.dynamics.simulate import make_engine

    cfg = result.config
    runs = [cfg.run] if cfg.param is None else [cfg.run_at(float(v)) for v in cfg.values]
    tol = [label_tolerance(make_engine(run, result.omega, nthread=1)) for run in runs]
    return tol[0] if cfg.param is None else np.stack(tol)


def category(labels: np.ndarray) -> np.ndarray:
    """Coarse categories: periodic (any period-k or periodic-slow), chaotic, quasi-periodic,
    step-dependent, failed."""
    return np.array([CATEGORY.get(label, "periodic") for label in labels])


def coarsened_period(result: SweepResult, tol: np.ndarray) -> np.ndarray:
    """G periods of a 1-D or 2-D sweep at a coarser tolerance tol ((d,) or G + (d,) per point), m
    and m/s: each period k becomes its smallest divisor d with which the latest 2k kept points
    repeat to tol (over at least one pair)."""
    period = result.period.copy()
    for index in zip(*np.nonzero(period > 1), strict=True):
        k = period[index]
        points = result.poincare[index][: result.count[index]][-2 * k :]
        within = tol if np.ndim(tol) == 1 else tol[index]
        for d in (d for d in range(1, k) if k % d == 0):
            if len(points) > d and (np.abs(points[d:] - points[:-d]) < within).all():
                period[index] = d
                break
    return period


@dataclass(frozen=True)
class Agreement:
    """Labels of two sweeps of one grid, compared at their common resolution (module docstring).

    labels: the two sweeps' labels (G each) at the coarser engine's label tolerance.
    same: G, the labels agree; same_category: G, the categories agree.
    """

    labels: tuple[np.ndarray, np.ndarray]
    same: np.ndarray
    same_category: np.ndarray


def agreement(a: SweepResult, b: SweepResult) -> Agreement:
    """Compare two sweeps of the same grid at the coarser of their label tolerances."""
    from vibro.dynamics.poincare import label_tolerance
    from vibro.dynamics.simulate import make_engine

    tolerances = [label_tolerance(make_engine(r.config.run, r.omega[:1])).max(axis=0) for r in (a, b)]
    tol = np.maximum(*tolerances)
    la, lb = (classify(r, coarsened_period(r, tol)) for r in (a, b))
    return Agreement(labels=(la, lb), same=la == lb, same_category=category(la) == category(lb))


@dataclass(frozen=True)
class Window:
    """A maximal run of neighbouring frequencies with one label; omega in rad/s."""

    label: str
    start: float
    stop: float
    count: int


def windows(omega: np.ndarray, labels: Sequence[str]) -> list[Window]:
    """Consecutive frequencies with the same label, in order."""
    out: list[Window] = []
    for w, label in zip(omega, labels, strict=True):
        if out and out[-1].label == label:
            last = out[-1]
            out[-1] = Window(label, last.start, float(w), last.count + 1)
        else:
            out.append(Window(str(label), float(w), float(w), 1))
    return out


def write_windows_csv(path: Path, omega: np.ndarray, labels: np.ndarray, engine: str) -> None:
    """CSV of the windows: engine, label, category, omega_start, omega_stop, points."""
    with Path(path).open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["engine", "label", "category", "omega_start", "omega_stop", "points"])
        for win in windows(omega, labels):
            cat = category(np.array([win.label]))[0]
            writer.writerow([engine, win.label, cat, f"{win.start:.4f}", f"{win.stop:.4f}", win.count])
