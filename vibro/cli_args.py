"""Argument types shared by the ``vibro`` subcommands: each rejects bad text in one line."""

from __future__ import annotations

import argparse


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
