"""Sweep configuration files (TOML): the same keys as the ``vibro sweep`` options.

    system = "vibro-impact"          # option names with '_' for '-'
    engine = "mujoco"
    omega = "0.5:7:0.02"             # start:stop:step, a list, or a number
    lyapunov = true
    periods = 100
    solref = [0.005, 1.0]            # MuJoCo's solref of every stop ...
    [stop_solref]
    obstacle = [0.002, 1.0]          # ... or of one stop, by the system file's name (stop_solimp too)
    initial_state = "x2=0.01"        # NAME=VALUE,... as --initial-state, or a list of every value
    [params]
    a2 = 100.0                       # a number overrides a parameter ...
    B = "0.02:0.04:0.001"            # ... a range makes it the second sweep axis

Unknown keys and wrong types are one-line errors naming the key.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from vibro.errors import VibroError

NUMBER = (int, float)
RANGE = (str, int, float, list)
# key -> accepted Python types after TOML parsing
KEYS: dict[str, tuple[type, ...]] = {
    "system": (str,),
    "engine": (str,),
    "obstacle": (str,),
    "obstacle_force": (str,),
    "omega": RANGE,
    "speed": RANGE,
    "transient": NUMBER,
    "periods": (int,),
    "dt": NUMBER,
    "coarse_dt": NUMBER + (str,),
    "integrator": (str,),
    "solref": (list,),
    "solimp": (list,),
    "stop_solref": (dict,),
    "stop_solimp": (dict,),
    "lyapunov": (bool,),
    "early_stop": (bool,),
    "tol": NUMBER,
    "min_points": (int,),
    "min_time": NUMBER,
    "extend": (int,),
    "confirm": (bool,),
    "follow": (str,),
    "chunk": (int,),
    "threads": (int,),
    "initial_state": (list, str),
    "out": (str,),
    "params": (dict,),
}


def load_config(path: Path | str) -> dict[str, Any]:
    """Read and type-check a sweep TOML file; returns its keys (``params`` a dict)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise VibroError(f"config: cannot read {str(path)!r}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise VibroError(f"config {path.name}: not UTF-8 text (byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise VibroError(f"config {path.name}: malformed TOML: {exc}") from None
    for key, value in data.items():
        if key not in KEYS:
            raise VibroError(f"config {path.name}: unknown key {key!r}; accepted: {', '.join(KEYS)}")
        accepted = KEYS[key]
        is_bool = isinstance(value, bool)
        if not isinstance(value, accepted) or (is_bool and bool not in accepted):
            names = " or ".join(t.__name__ for t in accepted)
            raise VibroError(f"config {path.name}: key {key!r}: expected {names}, got {value!r}")
    for name, value in data.get("params", {}).items():
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise VibroError(
                f"config {path.name}: params.{name}: expected a number or a range string, got {value!r}"
            )
    return data


def range_text(value: Any) -> str:
    """A TOML range value (string, number or list) as the CLI's range text."""
    if isinstance(value, list):
        return ",".join(str(v) for v in value)
    return str(value)
