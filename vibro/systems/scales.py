"""A system's own scales, from which every default time, rate and tolerance of vibro derives.

Nothing assumes the paper's units: a system in grams and microns, or with periods of 1 ms,
gets thresholds in proportion. Defaults given as a number of the system's own times are
rounded to two significant digits (the seed's oscillator: a 150 s transient, 30 s of LLE
averaging, 0.02 1/s for the chaos threshold).
"""

from __future__ import annotations

import numpy as np

from vibro.systems.base import System

# defaults, in the system's slowest decay time 1 / decay_rate: the transient discarded (the
# slowest free mode has decayed by e^-60), and the least time a run keeps before an early stop
TRANSIENT_DECAYS = 60.0
MIN_TIME_DECAYS = 12.0
# the chaos threshold on the LLE, a fraction of the decay rate: the LLE's statistical spread
# over ~100 periods (0.02 1/s measured on the seed's oscillator, decay rate 0.405 1/s)
LLE_RTOL = 0.05


def free_rate(system: System) -> float:
    """The fastest rate of the stop-free, compression-damped (region 0) dynamics, max |eigenvalue|, 1/s."""
    return float(np.abs(np.linalg.eigvals(system.generators(1.0)[0, : system.dim, : system.dim])).max())


def fastest_rate(system: System) -> float:
    """The fastest rate of any region's dynamics, max |eigenvalue|, 1/s."""
    g = system.generators(1.0)[:, : system.dim, : system.dim]
    return float(np.abs(np.linalg.eigvals(g)).max())


def state_scale(system: System) -> np.ndarray:
    """(dim,) typical magnitudes of (q1, q1', ..., qN, qN'), m and m/s: tolerances scale with them.

    The length is the largest static deflection under the forcing amplitudes (the paper's
    oscillator: 0.029 m, the quarter car: its road amplitude), or the largest switching
    offset if the system is unforced; velocities are that length times ``free_rate``.
    """
    d = system.dim
    g = system.generators(1.0)[0]
    static = np.linalg.lstsq(g[:d, :d], -g[:d, d] - g[:d, d + 2], rcond=None)[0]
    length = float(np.abs(static[0::2]).max())
    if not length > 0:
        length = max((abs(s.offset) for s in system.surfaces), default=1.0) or 1.0
    return np.array([length, length * free_rate(system)] * (d // 2))


def decay_rate(system: System) -> float:
    """The slowest decay rate of the stop-free dynamics, min |Re eigenvalue|, 1/s."""
    g = system.generators(1.0)[0, : system.dim, : system.dim]
    rate = float(np.abs(np.linalg.eigvals(g).real).min())
    return rate if rate > 0 else free_rate(system)  # undamped: the fastest rate instead


def default_transient(system: System) -> float:
    """Seconds discarded before the kept part: TRANSIENT_DECAYS decay times (2 digits)."""
    return two_digits(TRANSIENT_DECAYS / decay_rate(system))


def default_min_time(system: System) -> float:
    """The least kept time, s, before a periodic run may stop early: MIN_TIME_DECAYS decay times."""
    return two_digits(MIN_TIME_DECAYS / decay_rate(system))


def lle_tolerance(system: System) -> float:
    """The chaos threshold, 1/s: an LLE above it is exponential divergence, |LLE| below it is the
    estimate's spread (``vibro.sweeps.classify``)."""
    return two_digits(LLE_RTOL * decay_rate(system))


def two_digits(value: float) -> float:
    """``value`` > 0 rounded to two significant digits."""
    return float(f"{value:.2g}")
