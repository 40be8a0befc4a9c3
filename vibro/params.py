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
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise VibroError(f"{f.name}: expected a number, got {value!r}")
            if not math.isfinite(value):
                raise VibroError(f"{f.name}: must be finite, got {value}")
            lower, strict = _LOWER_BOUNDS.get(f.name, (None, False))
            if lower is not None and (value <= lower if strict else value < lower):
                relation = ">" if strict else ">="
                raise VibroError(f"{f.name}: must be {relation} {lower:g}, got {value:g}")
            object.__setattr__(self, f.name, float(value))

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
