"""The kinds of a config's fields, checked against their annotations: a rule of the plan phase
(``vibro._plan``) that the config types (``RunConfig``, ``SweepConfig``, ``BasinConfig``,
``ModelOptions``) call first, so that a value of the wrong kind is one line naming its field,
never a TypeError from deep inside a run."""

from __future__ import annotations

import functools
import numbers
import os
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vibro.errors import VibroError


def check_types(config: Any) -> None:
    """Refuse, in one line naming the field, a field of the dataclass ``config`` whose value is not
    of a kind its annotation names: a number (an integer for ``int``; never a bool), a bool, a
    text, a sequence or mapping for a tuple (not a text), None, or an instance of a class. Each
    config's own checks then bound the values."""
    for name, hint in _hints(type(config)).items():
        value = getattr(config, name)
        kinds = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
        if not any(_is(value, kind) for kind in kinds):
            accepted = " or ".join(_kind_name(kind) for kind in kinds)
            raise VibroError(f"{name.replace('_', '-')}: expected {accepted}, got {_short(value)}")


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _is(value: Any, kind: Any) -> bool:
    if kind is type(None):
        return value is None
    if kind is bool:
        return isinstance(value, bool | np.bool_)
    if kind in (int, float):
        number = numbers.Integral if kind is int else numbers.Real
        return isinstance(value, number) and not isinstance(value, bool | np.bool_)
    if typing.get_origin(kind) is tuple:
        if not isinstance(value, Sequence | Mapping | np.ndarray) or isinstance(value, str):
            return False
        items = typing.get_args(kind)  # tuple[float, ...], tuple[str, ...]: each item of that kind
        simple = len(items) == 2 and items[1] is Ellipsis and items[0] in (float, str)
        return not simple or isinstance(value, Mapping) or all(_is(item, items[0]) for item in value)
    return isinstance(value, typing.get_origin(kind) or kind)


def _kind_name(kind: Any) -> str:
    names = {int: "an integer", float: "a number", bool: "true or false", str: "a text", type(None): "None"}
    if kind in names:
        return names[kind]
    if typing.get_origin(kind) is tuple:
        items = typing.get_args(kind)
        return (
            f"a sequence of {_kind_name(items[0]).removeprefix('a ')}s"
            if items[1:] == (Ellipsis,)
            else "a sequence"
        )
    return f"a {kind.__name__}"


def _short(value: Any) -> str:
    text = repr(value)
    return f"{type(value).__name__} {text[:40]}{'...' if len(text) > 40 else ''}"


def path_of(value: Any, field: str) -> Path:
    """``value`` (a text or an os.PathLike) as a Path; anything else is one line naming ``field``."""
    if not isinstance(value, str | os.PathLike):
        raise VibroError(f"{field}: expected a path, got {_short(value)}")
    return Path(value)
