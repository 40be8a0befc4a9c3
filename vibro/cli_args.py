"""Argument types shared by the ``vibro`` subcommands: each rejects bad text in one line."""

from __future__ import annotations

import argparse
import dataclasses

from vibro.systems import SYSTEMS


def number(text: str) -> float:
    """A float option."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def integer(text: str) -> int:
    """An integer option."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def state(text: str) -> tuple[float, ...]:
    """A state x1,x1',x2,x2' (m, m/s)."""
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x1,x1',x2,x2', got {text!r}") from None


def parameter_names(system: str | None = None) -> str:
    """The --param names, from the parameter dataclasses: "m1 m2 ..." of one system, or of each
    ("vibro-impact: m1 m2 ...; quarter-car: ...")."""
    names = {
        name: " ".join(f.name for f in dataclasses.fields(kind.params)) for name, kind in SYSTEMS.items()
    }
    if system is not None:
        return names[system]
    return "; ".join(f"{name}: {text}" for name, text in names.items())
