"""Attractors from a set of runs: which runs ended on the same attractor, and across omega.

Identification rule (``identify``), per run of one omega (section points in m and m/s, LLE in 1/s,
tol the system's chaos threshold, ``vibro.systems.scales.lle_tolerance``):

- **diverged** (label ``DIVERGED``): the engine failed or the run ran away. Never an attractor.
- **periodic orbit**: the run's period label k > 0 (``vibro.dynamics.settle.orbit_points``: its points
  repeat with period k to the label tolerance, ``vibro.dynamics.poincare.label_tolerance``) and it has
  settled: its estimated distance to its limit D (``vibro.dynamics.poincare.distance_to_limit``: its
  change over j periods beyond the engine's own error, divided by 1 - exp((LLE + tol) j T), the
  smallest over the multiples j of k; T the forcing period; a linear contraction at the LLE,
  less its statistical spread) is within the label tolerance in every component. Otherwise it
  is unsettled, whatever its budget; so is a periodic run with LLE + tol >= 0 whose points
  still move by more than the engine's error (no bound on its convergence; measured at omega =
  4.1, LLE -0.002 1/s, multiplier of the period-2 orbit 0.98: 32 runs labelled period-2 after a
  400 s transient, 33 - 55 label tolerances from the orbit). With MuJoCo, whose error is its
  label tolerance, every labelled run has settled by this rule.
  Its period is the shortest divisor d of k with which its latest k points repeat to the label
  tolerance plus 2 D (two points, each within D of a limit of period d); its orbit is its
  latest d points. A period-1 orbit with a multiplier near -1 is approached alternating, and its
  points repeat with period 2 to the tolerance before they do with period 1 (measured: omega =
  2.76, multiplier -0.896, 301 of 441 runs of a grid labelled period-2, alternating within
  5.1e-7 m of the period-1 point); one spiralling in repeats with the period of its rotation
  (omega = 6, multipliers -0.11 +- 0.845i, 20 s transient: 53 runs labelled period 4 and 2,
  within 4.1e-7 m of the period-1 point; MuJoCo at 4.46: period 3 and 4 within 1e-9 m). Two runs
  of periods k and j, one a multiple of the other, are on the same orbit, of the shorter period,
  when their points, the shorter orbit repeated to the longer period, are equal up to a cyclic
  shift (the phase at which each run entered the orbit), every component within the label
  tolerance plus each run's D.
- **aperiodic set**: the runs with no period, LLE >= -tol and at least ``min_time`` s kept (the
  periodic early stop's averaging time: an LLE over less cannot tell chaos from a transient;
  measured at omega = 6 with 10 kept periods, 21 of 441 runs at LLE +0.024 - +0.028 1/s that
  all settle on the period-1 orbit when run on) whose section points overlap
  in the plane (q, q') of the system's plotted coordinate (x2 for the paper's oscillator), cut
  into cells, are on one set: two runs that share a cell are merged, and merging is transitive
  (the connected components of "shares a cell"). A cell is ``CELL_RTOL`` of the state scale, or
  twice the typical spacing of one run's points (its extent / sqrt(points), the median over the
  runs) where that is larger: a run of 30 points on a set that spans many state scales (the
  absorber at 31 rad/s: 0.004 m of stroke on a 0.002 m scale) shares no 5 % cell with the others,
  and each run would be a "chaotic attractor" of its own (measured: 11 at LLE 10.2 - 10.8 1/s).
  The set is **chaotic** if the mean LLE of its runs is > ``tol``, else
  **quasi-periodic** (no period, no exponential divergence: an invariant curve). The kind is
  decided on the pooled LLE, not run by run: one run's LLE over its kept periods scatters by
  about tol, so a weakly chaotic set (measured: omega = 3.36, LLE 0.03 1/s) would otherwise
  split into a "chaotic" and a "quasi-periodic" set with the same points.
- **unsettled** (label ``UNSETTLED``): a periodic run farther than the tolerance from its limit,
  no period and LLE < -tol (contracting, but not converged within the budget), no period and
  less than ``min_time`` s kept, or no finite LLE. Never merged into an attractor.

Limits of the rule: two distinct chaotic sets whose (x2, x2') projections interleave on one
cell are merged; a chaotic transient longer than the run's budget is called chaotic (the LLE and
the points are of the kept part only); two periodic orbits closer than 3 label tolerances are
one.
A chaotic set is chaotic over the kept periods of its runs: where transient chaos outlives the
budget (measured: omega = 4.46, where the chaotic share of one grid falls from 85 % after a
60 s transient to 33 % after 400 s, the rest ending on the period-1 orbit), it is a chaotic
saddle, not an attractor; only a fraction that does not change with the budget tells them apart.

Across omega (``continue_attractors``, as Attractors.jl's seed-continue-match): the attractors
of neighbouring omegas are matched greedily, nearest first, within kind: periodic orbits of the
same period by the largest component distance of their points (best cyclic shift), sets by the
distance of their centroids, both in units of the state scale and below ``MATCH_RTOL``. A
matched attractor keeps its identity; an unmatched one is new.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vibro.dynamics.poincare import distance_to_limit

DIVERGED = -1  # label of a run that diverged or failed
UNSETTLED = -2  # label of a run that had not settled within its budget
KINDS = ("periodic", "chaotic", "quasi-periodic")
CELL_RTOL = 0.05  # cell size of the overlap test, a fraction of the state scale (x2, x2')
MAX_SET_POINTS = 4096  # section points kept per chaotic or quasi-periodic set
MATCH_RTOL = 1.0  # the largest distance matched across omega, in state scales (Attractors.jl: inf)


@dataclass(frozen=True)
class Attractor:
    """One attractor of a set of runs.

    kind: one of KINDS; period: k for a periodic orbit, 0 for a set.
    points: (k, d) the orbit's section points (q1, q1', ..., qN, qN'), m and m/s, of its first run of
      the shortest period; for a set, (m, d) section points of its runs, m <= MAX_SET_POINTS.
    lle: mean LLE of its runs, 1/s (NaN if none computed); runs: how many runs ended on it.
    """

    kind: str
    period: int
    points: np.ndarray
    lle: float
    runs: int

    @property
    def name(self) -> str:
        """ "period-k", "chaotic" or "quasi-periodic"."""
        return f"period-{self.period}" if self.kind == "periodic" else self.kind


@dataclass(frozen=True)
class Identification:
    """labels: (n,) attractor index per run, or DIVERGED / UNSETTLED; attractors: by index."""

    labels: np.ndarray
    attractors: tuple[Attractor, ...]

    @property
    def fractions(self) -> np.ndarray:
        """(len(attractors),) share of the runs that ended on each attractor."""
        n = max(1, self.labels.size)
        return np.array([(self.labels == i).sum() / n for i in range(len(self.attractors))])

    @property
    def diverged(self) -> float:
        """Share of the runs that diverged."""
        return float((self.labels == DIVERGED).mean()) if self.labels.size else 0.0

    @property
    def unsettled(self) -> float:
        """Share of the runs that had not settled."""
        return float((self.labels == UNSETTLED).mean()) if self.labels.size else 0.0

    def summary(self) -> str:
        """One line: each attractor's type, basin fraction and LLE, then unsettled and diverged."""
        parts = [
            f"{a.name} {100 * f:.1f} % (LLE {a.lle:+.3f} 1/s)"
            for a, f in zip(self.attractors, self.fractions, strict=True)
        ]
        parts += [f"unsettled {100 * self.unsettled:.1f} %"] * bool(self.unsettled)
        parts += [f"diverged {100 * self.diverged:.1f} %"] * bool(self.diverged)
        return ", ".join(parts)


def identify(
    points: np.ndarray,
    count: np.ndarray,
    period: np.ndarray,
    lle: np.ndarray,
    failed: np.ndarray,
    *,
    tol: np.ndarray,
    error: np.ndarray,
    scale: np.ndarray,
    T: float,
    lle_tol: float,
    kept: np.ndarray,
    min_time: float,
    plane: int = 2,
) -> Identification:
    """Group n runs of one omega into attractors (module docstring).

    Args:
      points: (n, P, d) each run's kept section points, oldest first, NaN-padded.
      count: (n,) points kept; period: (n,) period label (0: none); lle: (n,) 1/s (NaN: none).
      failed: (n,) diverged or failed runs.
      tol: (d,) or (n, d) the label tolerance, m and m/s; error: (d,) or (n, d) the engine's own
        error of a section point; scale: (d,) the state scale.
      T: the forcing period, s; lle_tol: the chaos threshold, 1/s (``lle_tolerance``).
      kept: (n,) s of each run's kept part (a lower bound will do); min_time: s, the least kept
        time of an aperiodic set's run.
      plane: the coordinate q whose plane (q, q') the sets' cells are in (the system's plotted).
    d = points.shape[-1], the state dimension (4 above for the paper's oscillator).
    """
    n, d = len(count), points.shape[-1]
    tol = np.broadcast_to(np.asarray(tol, dtype=float), (n, d))
    error = np.broadcast_to(np.asarray(error, dtype=float), (n, d))
    labels = np.full(n, UNSETTLED, dtype=np.int64)
    labels[failed] = DIVERGED
    attractors: list[Attractor] = []
    members: list[list[int]] = []
    slack: list[np.ndarray] = []  # the distance to its limit of the run that gave its points (d,)
    for i in np.flatnonzero(~failed & (period > 0)):
        latest = points[i, : count[i]]
        own = distance_to_limit(
            latest[None], period[i : i + 1], lle[i : i + 1] + lle_tol, np.array([T]), error[i : i + 1]
        )[0]
        if not (own <= tol[i]).all():
            continue  # still converging: unsettled
        orbit = _reduced(latest[-period[i] :], tol[i] + 2 * own)
        for a, att in enumerate(attractors):
            if _same_orbit(orbit, att.points, tol[i] + own + slack[a]):
                if len(orbit) < att.period:  # the attractor has the shorter period
                    attractors[a] = Attractor(
                        kind="periodic", period=len(orbit), points=orbit, lle=np.nan, runs=0
                    )
                    slack[a] = own
                members[a].append(i)
                break
        else:
            attractors.append(Attractor(kind="periodic", period=len(orbit), points=orbit, lle=np.nan, runs=0))
            members.append([i])
            slack.append(own)
    with np.errstate(invalid="ignore"):
        runs = np.flatnonzero(~failed & (period == 0) & (lle >= -lle_tol) & (kept >= min_time))
    clouds = [points[i, : count[i], plane : plane + 2] for i in runs]
    cell = CELL_RTOL * np.asarray(scale, dtype=float)[plane : plane + 2]
    if clouds:  # twice a run's typical point spacing, where that is coarser
        spacing = np.median([np.ptp(c, axis=0) / np.sqrt(len(c)) for c in clouds], axis=0)
        cell = np.maximum(cell, 2 * spacing)
    for group in _overlapping(clouds, cell):
        cloud = np.concatenate([points[runs[j], : count[runs[j]]] for j in group])
        kind = "chaotic" if lle[runs[group]].mean() > lle_tol else "quasi-periodic"
        step = max(1, len(cloud) // MAX_SET_POINTS)
        attractors.append(Attractor(kind=kind, period=0, points=cloud[::step], lle=np.nan, runs=0))
        members.append([int(runs[j]) for j in group])
    for a, runs in enumerate(members):
        labels[runs] = a
        finite = lle[runs][np.isfinite(lle[runs])]
        mean = float(finite.mean()) if finite.size else np.nan
        attractors[a] = _with(attractors[a], lle=mean, runs=len(runs))
    return Identification(labels=labels, attractors=tuple(attractors))


def _with(att: Attractor, *, lle: float, runs: int) -> Attractor:
    return Attractor(kind=att.kind, period=att.period, points=att.points, lle=lle, runs=runs)


def _reduced(orbit: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """The orbit (k, d) as its smallest period d | k: its latest d points, if all k repeat with d
    to tol (d,)."""
    k = len(orbit)
    for d in (d for d in range(1, k) if k % d == 0):
        if (np.abs(orbit[d:] - orbit[:-d]) < tol).all():
            return orbit[-d:]
    return orbit


def _same_orbit(a: np.ndarray, b: np.ndarray, unit: np.ndarray) -> bool:
    """Whether orbits a (k, d) and b (j, d), one period a multiple of the other, are one: the
    shorter tiled to the longer within unit (d,) (m and m/s) at the best cyclic shift."""
    short, long = sorted((a, b), key=len)
    if len(long) % len(short):
        return False
    return _orbit_distance(long, np.tile(short, (len(long) // len(short), 1)), unit) < 1


def _orbit_distance(a: np.ndarray, b: np.ndarray, unit: np.ndarray) -> float:
    """The smallest, over cyclic shifts, largest component distance of orbits a, b (k, d) in units
    (d,) (m and m/s)."""
    return min(float((np.abs(np.roll(a, s, axis=0) - b) / unit).max()) for s in range(len(a)))


def _overlapping(clouds: Sequence[np.ndarray], cell: np.ndarray) -> list[list[int]]:
    """The groups of clouds (each (m, 2) points) connected by shared cells of size ``cell`` (2,)."""
    parent = list(range(len(clouds)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    owner: dict[tuple[int, int], int] = {}
    for i, cloud in enumerate(clouds):
        for key in map(tuple, np.floor(cloud / cell).astype(np.int64)):
            j = owner.setdefault(key, i)
            parent[root(i)] = root(j)
    groups: dict[int, list[int]] = {}
    for i in range(len(clouds)):
        groups.setdefault(root(i), []).append(i)
    return sorted(groups.values(), key=lambda g: g[0])


def attractor_distance(a: Attractor, b: Attractor, scale: np.ndarray) -> float:
    """Distance of two attractors in units of the state scale (d,); inf if of different kinds or
    periods: orbits by their points (best cyclic shift), sets by their centroids."""
    if a.kind != b.kind or a.period != b.period:
        return np.inf
    if a.kind == "periodic":
        return _orbit_distance(a.points, b.points, scale)
    return float((np.abs(a.points.mean(axis=0) - b.points.mean(axis=0)) / scale).max())


def continue_attractors(
    found: Sequence[Sequence[Attractor]], *, scale: np.ndarray, threshold: float = MATCH_RTOL
) -> list[np.ndarray]:
    """Global ids of the attractors found at successive omegas (module docstring).

    found: per omega, its attractors in order. Returns per omega an int array of their ids: the
    id of the attractor matched at the previous omega (nearest first, distance < threshold in
    units of ``scale``), else a new id.
    """
    ids: list[np.ndarray] = []
    previous: Sequence[Attractor] = ()
    prev_ids = np.zeros(0, dtype=np.int64)
    next_id = 0
    for current in found:
        cur_ids = np.full(len(current), -1, dtype=np.int64)
        pairs = sorted(
            (attractor_distance(p, c, scale), i, j)
            for i, p in enumerate(previous)
            for j, c in enumerate(current)
        )
        used = set()
        for d, i, j in pairs:
            if d < threshold and i not in used and cur_ids[j] < 0:
                cur_ids[j] = prev_ids[i]
                used.add(i)
        for j in np.flatnonzero(cur_ids < 0):
            cur_ids[j], next_id = next_id, next_id + 1
        ids.append(cur_ids)
        previous, prev_ids = current, cur_ids
    return ids
