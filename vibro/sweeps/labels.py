"""The label of each point of a sweep from its own runs, the rule of ``vibro.sweeps.classify``'s
docstring, at the sweep's step and, for the points the confirmation pass re-ran, at dt / 2: a
point whose label differs there is "step-dependent". Imports no result, engine or plot module, so
that the plots can mark such points."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vibro.systems.scales import lle_tolerance

if TYPE_CHECKING:
    from vibro.sweeps.result import SweepResult

STEP_DEPENDENT = "step-dependent"


def chaos_threshold(result: SweepResult) -> float:
    """The chaos threshold on the LLE of a sweep's system, 1/s (``vibro.sweeps.classify``)."""
    return lle_tolerance(result.config.run.make_system())


def step_dependent(result: SweepResult) -> np.ndarray:
    """G bool: the points the confirmation pass re-ran at dt / 2 whose label there differs from
    their label at the sweep's step."""
    at_dt, at_half = step_labels(result)
    return result.confirmed & (at_dt != at_half)


def step_labels(result: SweepResult) -> tuple[np.ndarray, np.ndarray]:
    """(G labels at the sweep's step, G labels at dt / 2, "" where not confirmed)."""
    tol = chaos_threshold(result)
    at_dt = point_labels(result.period, result.lle, result.status, tol)
    at_half = point_labels(result.confirm_period, result.confirm_lle, result.confirm_status, tol)
    return at_dt, np.where(result.confirmed, at_half, "")


def point_labels(periods: np.ndarray, lles: np.ndarray, statuses: np.ndarray, tol: float) -> np.ndarray:
    """G labels of the periods, LLEs (1/s) and statuses G of one step's runs (the rule of
    ``vibro.sweeps.classify``),
    chaos threshold tol (1/s)."""
    labels = []
    for k, lle, status in zip(periods.flat, lles.flat, statuses.flat, strict=True):
        if status != "ok":
            labels.append("failed")
            continue
        if k:
            labels.append(f"period-{k}")
        elif not np.isfinite(lle):
            labels.append("aperiodic")
        elif lle > tol:
            labels.append("chaotic")
        elif lle >= -tol:
            labels.append("quasi-periodic")
        else:
            labels.append("periodic-slow")
    return np.array(labels).reshape(np.shape(statuses))
