"""Physical parameters of the modelled systems (paper defaults) and their validation.

All values are SI: kg, N/m, N*s/m, N, m.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from vibro.errors import VibroError

OBSTACLE_FORCES = ("offset", "literal")
# unit of every parameter of both systems, for axis labels ("": dimensionless)
UNITS = {
    **dict.fromkeys(("m1", "m2"), "kg"),
    **dict.fromkeys(("c1", "c2", "bump_stiffness"), "N/m"),
    **dict.fromkeys(("b1", "b2", "b_rebound", "b_compression"), "N*s/m"),
    **dict.fromkeys(("a1", "a2"), "N"),
    **dict.fromkeys(("B", "a", "L", "clearance"), "m"),
    "stiffness_factor": "",
}


@dataclass(frozen=True, kw_only=True)
class VibroImpactParams:
    """The seed's 2-DOF vibro-impact oscillator.

    The obstacle spring c3 = stiffness_factor * c1 acts for x2 > B; its force is
    c3 (x2 - B) in the "offset" form and c3 x2 in the "literal" (as printed) form.
    """

    m1: float = 100.0  # kg
    m2: float = 50.0  # kg
    c1: float = 24213.0  # N/m, m1 to ground
    c2: float = 3969.0  # N/m, m1 to m2
    b1: float = 4000.0  # N*s/m, m1 to ground
    b2: float = 0.0  # N*s/m, m1 to m2
    a1: float = 0.0  # N, force amplitude on m1
    a2: float = 100.0  # N, force amplitude on m2
    B: float = 0.03  # m, obstacle position
    stiffness_factor: float = 1000.0  # c3 / c1

    def __post_init__(self) -> None:
        _validate(self, _LOWER_BOUNDS)

    @property
    def c3(self) -> float:
        """Obstacle stiffness, N/m."""
        return self.stiffness_factor * self.c1

    def replace(self, **changes: float) -> VibroImpactParams:
        """A copy with the named fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


# name -> (lower bound, strict)
_LOWER_BOUNDS = {
    "m1": (0.0, True),
    "m2": (0.0, True),
    "c1": (0.0, True),
    "c2": (0.0, True),
    "b1": (0.0, False),
    "b2": (0.0, False),
    "stiffness_factor": (0.0, True),
}


@dataclass(frozen=True, kw_only=True)
class QuarterCarParams:
    """The seed's quarter car: unsprung m1 on the tyre c1, sprung m2 on the suspension c2.

    The road z0 = a sin(wt), wavelength L, enters as the force c1 z0 on m1 (the
    tyre is undamped). The damper is b_rebound for suspension extension,
    (z2 - z1)' > 0, and b_compression otherwise. The optional bump stop is a
    spring bump_stiffness (z1 - z2 - clearance) between the masses once the
    suspension is compressed beyond ``clearance`` from static equilibrium;
    bump_stiffness = 0 means no bump stop.
    """

    m1: float = 28.0  # kg, unsprung mass (wheel, axle)
    m2: float = 280.0  # kg, sprung mass (quarter body)
    c1: float = 170000.0  # N/m, tyre
    c2: float = 24123.21  # N/m, suspension spring
    b_rebound: float = 2300.0  # N*s/m, damper in extension
    b_compression: float = 1351.0  # N*s/m, damper in compression
    a: float = 0.01  # m, road amplitude (not in the paper)
    L: float = 5.0  # m, road wavelength: omega = 2 pi v / L (not in the paper)
    bump_stiffness: float = 0.0  # N/m, 0: no bump stop
    clearance: float = 0.02  # m, suspension compression z1 - z2 at which the bump stop engages

    def __post_init__(self) -> None:
        _validate(self, _QUARTER_CAR_BOUNDS)

    def replace(self, **changes: float) -> QuarterCarParams:
        """A copy with the named fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


_QUARTER_CAR_BOUNDS = {
    "m1": (0.0, True),
    "m2": (0.0, True),
    "c1": (0.0, True),
    "c2": (0.0, True),
    "b_rebound": (0.0, False),
    "b_compression": (0.0, False),
    "a": (0.0, False),
    "L": (0.0, True),
    "bump_stiffness": (0.0, False),
    "clearance": (0.0, False),
}


def _validate(params, bounds: Mapping[str, tuple[float, bool]]) -> None:
    """Check every field of a frozen params dataclass is a finite number within ``bounds``; store floats.

    bounds: name -> (lower bound, strict).
    """
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise VibroError(f"{f.name}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise VibroError(f"{f.name}: must be finite, got {value}")
        lower, strict = bounds.get(f.name, (None, False))
        if lower is not None and (value <= lower if strict else value < lower):
            relation = ">" if strict else ">="
            raise VibroError(f"{f.name}: must be {relation} {lower:g}, got {value:g}")
        object.__setattr__(params, f.name, float(value))


def parse_overrides(items: Iterable[str], cls: type = VibroImpactParams) -> dict[str, float]:
    """Parse ``name=value`` strings into a dict of overrides for ``cls``.

    Raises VibroError naming the offending item for unknown names or non-numbers.
    """
    names = [f.name for f in dataclasses.fields(cls)]
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep:
            raise VibroError(f"--param {item!r}: expected name=value")
        if name not in names:
            raise VibroError(f"--param {name}: unknown parameter; accepted: {', '.join(names)}")
        try:
            out[name] = float(text)
        except ValueError:
            raise VibroError(f"--param {name}: expected a number, got {text!r}") from None
    return out


def make_params(overrides: Mapping[str, float], cls: type = VibroImpactParams):
    """Parameters of ``cls`` with paper defaults and ``overrides`` applied (validated)."""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise VibroError(f"param {unknown[0]}: unknown parameter; accepted: {', '.join(sorted(names))}")
    return cls(**overrides)
