"""Parameter overrides of a system (``--param NAME=VALUE``).

A system's parameters are its file's ``[parameters]`` (``vibro.systems.Parameters``),
in SI units; the unit of each is ``SystemDescription.unit``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from vibro.errors import VibroError
from vibro.systems.description import Parameters


def parse_overrides(items: Iterable[str], parameters: Parameters) -> dict[str, float]:
    """Parse ``name=value`` strings into overrides of ``parameters``.

    Raises VibroError naming the offending item for unknown names or non-numbers.
    """
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep:
            raise VibroError(f"--param {item!r}: expected name=value")
        if name not in parameters.names:
            raise VibroError(f"--param {name}: unknown parameter; accepted: {', '.join(parameters.names)}")
        try:
            out[name] = float(text)
        except ValueError:
            raise VibroError(f"--param {name}: expected a number, got {text!r}") from None
    return out


def make_params(overrides: Mapping[str, float], parameters: Parameters) -> Parameters:
    """``parameters`` with ``overrides`` applied (unknown names and non-finite values: one line)."""
    return parameters.replace(**overrides)
