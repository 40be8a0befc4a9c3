"""System files: an N-DOF impact oscillator described as data (TOML), and its parameters.

A system is a chain of point masses on one axis, each a coordinate (m from the
unstretched springs), joined to each other, to the fixed ``ground`` or to a moving
``base`` by linear springs and dampers, forced harmonically, and limited by one-sided
stops (a gap and a stiff penalty spring). Every number in it may be a literal, the
name of a ``[parameters]`` entry, or an arithmetic expression of them, so that
``--param NAME=VALUE`` and sweeps change it::

    name = "my-oscillator"
    plotted = "x2"                        # drawn in bifurcation diagrams (default: the first stop's)
    axis = "x"                            # drawing axis of the MuJoCo scene: "x" or "z"
    [parameters]                          # SI: kg, N/m, N*s/m, N, m, rad
    c1 = 24213.0
    [[mass]]
    name = "x1"                           # the coordinate, x1 in m
    mass = 100.0
    [[spring]]                            # and [[damper]]: between two of the masses, ground, base
    between = ["x1", "ground"]            # d = x1 - 0; the force on x1 is -stiffness d
    stiffness = "c1"
    [[damper]]
    between = ["x2", "x1"]                # force on x2 -b d', b = extension if d' > 0, else compression
    extension = 2300.0                    # (or damping = b for a symmetric damper)
    compression = 1351.0
    [[force]]
    on = "x2"                             # amplitude sin(wt + phase), N
    amplitude = 100.0
    phase = 0.0
    [[stop]]
    on = "x2"                             # or between = ["z1", "z2"]: d = z1 - z2
    gap = 0.03                            # engages when d > gap (side = "negative": d < -gap)
    stiffness = "1000 * c1"               # force stiffness (d - gap) + damping d' while engaged; 0: off
    [base]                                # the base moves amplitude sin(wt + phase), m
    amplitude = 0.01
    wavelength = 5.0                      # optional, m: --speed v means omega = 2 pi v / wavelength
    [mujoco]                              # optional: MuJoCo's stepping, s (default from the rates)
    dt = 2.5e-5
    coarse_dt = 3e-3

Every mistake is a one-line ``VibroError`` naming the key.
"""

from __future__ import annotations

import ast
import math
import operator
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from vibro.errors import VibroError

GROUND, BASE = "ground", "base"
SIDES = ("positive", "negative")
AXES = ("x", "z")
Value = float | str  # a number, or an expression of the parameters

# table -> key -> (required, unit of its value, lower bound, strict); None: not a number
_MASS = {"name": None, "mass": (True, "kg", 0.0, True)}
_SPRING = {"between": None, "stiffness": (True, "N/m", 0.0, False)}
_DAMPER = {
    "between": None,
    "damping": (False, "N*s/m", 0.0, False),
    "extension": (False, "N*s/m", 0.0, False),
    "compression": (False, "N*s/m", 0.0, False),
}
_FORCE = {"on": None, "amplitude": (True, "N", None, False), "phase": (False, "rad", None, False)}
_STOP = {
    "name": None,
    "on": None,
    "between": None,
    "side": None,
    "gap": (True, "m", 0.0, False),
    "stiffness": (True, "N/m", 0.0, False),
    "damping": (False, "N*s/m", 0.0, False),
}
_BASE = {
    "amplitude": (True, "m", None, False),
    "phase": (False, "rad", None, False),
    "wavelength": (False, "m", 0.0, True),
}
_MUJOCO = {"dt": (False, "s", 0.0, True), "coarse_dt": (False, "s", 0.0, True)}
_TABLES = {"mass": _MASS, "spring": _SPRING, "damper": _DAMPER, "force": _FORCE, "stop": _STOP}
_TOP = ("name", "title", "plotted", "axis", "parameters", "base", "mujoco", *_TABLES)


@dataclass(frozen=True)
class Element:
    """One [[table]] entry: its key path (``stop[1]``) and its keys, in file order."""

    where: str
    items: tuple[tuple[str, Any], ...]

    def get(self, key: str, default: Any = None) -> Any:
        return dict(self.items).get(key, default)


@dataclass(frozen=True)
class Parameters:
    """A system's named parameters (SI), as ``[parameters]`` lists them; ``params["c1"]``."""

    values: tuple[tuple[str, float], ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.values)

    def __getitem__(self, name: str) -> float:
        return self.to_dict()[name]

    def to_dict(self) -> dict[str, float]:
        return dict(self.values)

    def replace(self, **changes: float) -> Parameters:
        """A copy with the named parameters changed; unknown names and non-numbers are one-line errors."""
        values = self.to_dict()
        for name, value in changes.items():
            if name not in values:
                raise VibroError(f"param {name}: unknown parameter; accepted: {', '.join(values)}")
            values[name] = _finite(f"param {name}", value)
        return Parameters(tuple(values.items()))


@dataclass(frozen=True)
class SystemDescription:
    """A parsed, checked system file (module docstring); ``build`` evaluates it for parameters.

    source: where it came from (a path, or ``"<name>"`` for a shipped file), for messages.
    """

    name: str
    title: str
    source: str = field(compare=False)
    masses: tuple[Element, ...]
    springs: tuple[Element, ...]
    dampers: tuple[Element, ...]
    forces: tuple[Element, ...]
    stops: tuple[Element, ...]
    base: Element | None
    mujoco: Element | None
    parameters: Parameters
    plotted: str
    axis: str

    @property
    def coordinates(self) -> tuple[str, ...]:
        """The masses' coordinate names, in file order: state (q1, q1', ..., qN, qN')."""
        return tuple(m.get("name") for m in self.masses)

    @property
    def stop_names(self) -> tuple[str, ...]:
        """The stops' names, in file order: each [[stop]]'s name, else stop1, stop2, ... by position."""
        return tuple(e.get("name") or f"stop{i + 1}" for i, e in enumerate(self.stops))

    def to_dict(self) -> dict[str, Any]:
        """The file's data again (TOML-shaped), for saving with results."""
        out: dict[str, Any] = {"name": self.name, "title": self.title, "plotted": self.plotted}
        out["axis"] = self.axis
        out["parameters"] = self.parameters.to_dict()
        for table, key in (("mass", "masses"), ("spring", "springs"), ("damper", "dampers")):
            out[table] = [dict(e.items) for e in getattr(self, key)]
        out["force"] = [dict(e.items) for e in self.forces]
        out["stop"] = [dict(e.items) for e in self.stops]
        for table in ("base", "mujoco"):
            element = getattr(self, table)
            if element is not None:
                out[table] = dict(element.items)
        return out

    def unit(self, parameter: str) -> str:
        """The unit of a parameter that some value is exactly ('' if it only enters expressions)."""
        for element, fields in self._numbers():
            for key, (_, unit, _, _) in fields.items():
                if element.get(key) == parameter:
                    return unit
        return ""

    def evaluate(self, params: Parameters) -> dict[tuple[str, str], float]:
        """Every number of the file for ``params``: (element path, key) -> value, checked.

        Raises a one-line VibroError naming the key (and the parameter it comes from).
        """
        names = params.to_dict()
        out: dict[tuple[str, str], float] = {}
        for element, fields in self._numbers():
            for key, (_, unit, lower, strict) in fields.items():
                raw = element.get(key)
                if raw is None:
                    continue
                value = _evaluate(raw, names, f"{self.source}: {element.where}.{key}")
                if lower is not None and (value <= lower if strict else value < lower):
                    what = f"{raw}" if isinstance(raw, str) and raw in names else f"{element.where}.{key}"
                    also = f" ({element.where}.{key})" if isinstance(raw, str) and raw in names else ""
                    relation = ">" if strict else ">="
                    raise VibroError(
                        f"{what}: must be {relation} {lower:g} {unit}{also}, got {value:g}".strip()
                    )
                out[element.where, key] = value
        return out

    def _numbers(self):
        """(element, its numeric fields) of every table entry."""
        for table, fields in _TABLES.items():
            for element in getattr(self, _PLURAL[table]):
                yield element, {k: v for k, v in fields.items() if v is not None}
        if self.base is not None:
            yield self.base, _BASE
        if self.mujoco is not None:
            yield self.mujoco, _MUJOCO


_PLURAL = {"mass": "masses", "spring": "springs", "damper": "dampers", "force": "forces", "stop": "stops"}


def parse_system(data: Mapping[str, Any], source: str) -> SystemDescription:
    """Check TOML-shaped ``data`` and return its ``SystemDescription``; ``source`` names it in errors."""
    where = source
    for key in data:
        if key not in _TOP:
            raise VibroError(f"{where}: unknown key {key!r}; accepted: {', '.join(_TOP)}")
    name = _text(data, "name", where, required=True)
    parameters = _parameters(data.get("parameters", {}), where)
    tables: dict[str, tuple[Element, ...]] = {}
    for table, fields in _TABLES.items():
        entries = data.get(table, [])
        if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
            raise VibroError(f"{where}: {table}: expected [[{table}]] tables")
        tables[table] = tuple(
            _element(entry, f"{table}[{i + 1}]", fields, parameters, where) for i, entry in enumerate(entries)
        )
    base = _single(data, "base", _BASE, parameters, where)
    mujoco = _single(data, "mujoco", _MUJOCO, parameters, where)
    if not tables["mass"]:
        raise VibroError(f"{where}: no [[mass]]; a system needs at least one mass")
    coordinates: list[str] = []
    for mass in tables["mass"]:
        label = mass.get("name")
        if not isinstance(label, str) or not label.isidentifier() or label in (GROUND, BASE):
            raise VibroError(
                f"{where}: {mass.where}.name: expected an identifier other than ground, base, got {label!r}"
            )
        if label in coordinates:
            raise VibroError(f"{where}: {mass.where}.name: {label!r} is already a mass")
        coordinates.append(label)
    nodes = (*coordinates, GROUND) + ((BASE,) if base is not None else ())
    for table in ("spring", "damper"):
        for element in tables[table]:
            _between(element, nodes, coordinates, base, where)
    for element in tables["damper"]:
        given = [k for k in ("damping", "extension", "compression") if element.get(k) is not None]
        if given not in (["damping"], ["extension", "compression"]):
            raise VibroError(
                f"{where}: {element.where}: give damping, or both extension and compression, got {given}"
            )
    for element in tables["force"]:
        _mass_name(element, "on", coordinates, where)
    for element in tables["stop"]:
        has_on, has_between = element.get("on") is not None, element.get("between") is not None
        if has_on == has_between:
            raise VibroError(f"{where}: {element.where}: give on = MASS or between = [MASS, MASS]")
        if has_on:
            _mass_name(element, "on", coordinates, where)
        else:
            _between(element, coordinates, coordinates, base, where)
        side = element.get("side", "positive")
        if side not in SIDES:
            raise VibroError(
                f"{where}: {element.where}.side: expected one of {', '.join(SIDES)}, got {side!r}"
            )
    first_stop = tables["stop"][0] if tables["stop"] else None
    default_plotted = coordinates[-1]
    if first_stop is not None:
        default_plotted = first_stop.get("on") or first_stop.get("between")[0]
    plotted = _text(data, "plotted", where) or default_plotted
    if plotted not in coordinates:
        raise VibroError(f"{where}: plotted: no mass {plotted!r}; masses: {', '.join(coordinates)}")
    axis = _text(data, "axis", where) or "x"
    if axis not in AXES:
        raise VibroError(f"{where}: axis: expected one of {', '.join(AXES)}, got {axis!r}")
    description = SystemDescription(
        name=name,
        title=_text(data, "title", where) or name,
        source=source,
        masses=tables["mass"],
        springs=tables["spring"],
        dampers=tables["damper"],
        forces=tables["force"],
        stops=tables["stop"],
        base=base,
        mujoco=mujoco,
        parameters=parameters,
        plotted=plotted,
        axis=axis,
    )
    description.evaluate(parameters)  # the defaults must be a valid system
    return description


def load_system_file(path: Path | str) -> SystemDescription:
    """Read and check a system TOML file (module docstring)."""
    path = Path(path)
    stat = _stat(path)
    return _load(str(path.resolve()), stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=32)
def _load(path: str, mtime_ns: int, size: int) -> SystemDescription:
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise VibroError(f"system: cannot read {path!r}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise VibroError(f"system {Path(path).name}: malformed TOML: {exc}") from None
    return parse_system(data, f"system {Path(path).name}")


def _stat(path: Path):
    try:
        return path.stat()
    except OSError:
        raise VibroError(f"system: no such file {str(path)!r}") from None


def _parameters(table: Any, where: str) -> Parameters:
    if not isinstance(table, dict):
        raise VibroError(f"{where}: parameters: expected a table of name = number")
    values = []
    for name, value in table.items():
        if not name.isidentifier() or name in (GROUND, BASE):
            raise VibroError(f"{where}: parameters.{name}: not a valid parameter name")
        values.append((name, _finite(f"{where}: parameters.{name}", value)))
    return Parameters(tuple(values))


def _element(entry: dict, path: str, fields: Mapping, parameters: Parameters, where: str) -> Element:
    for key in entry:
        if key not in fields:
            raise VibroError(f"{where}: {path}: unknown key {key!r}; accepted: {', '.join(fields)}")
    for key, spec in fields.items():
        if spec is None:
            continue
        required = spec[0]
        if key not in entry:
            if required:
                raise VibroError(f"{where}: {path}: no {key}")
            continue
        value = entry[key]
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise VibroError(f"{where}: {path}.{key}: expected a number or an expression, got {value!r}")
        _evaluate(value, parameters.to_dict(), f"{where}: {path}.{key}")  # names and syntax
    return Element(path, tuple(entry.items()))


def _single(data, table: str, fields, parameters: Parameters, where: str) -> Element | None:
    if table not in data:
        return None
    if not isinstance(data[table], dict):
        raise VibroError(f"{where}: {table}: expected a [{table}] table")
    return _element(data[table], table, fields, parameters, where)


def _text(data, key: str, where: str, *, required: bool = False) -> str | None:
    value = data.get(key)
    if value is None and required:
        raise VibroError(f"{where}: no {key}")
    if value is not None and not (isinstance(value, str) and value):
        raise VibroError(f"{where}: {key}: expected a non-empty string, got {value!r}")
    return value


def _mass_name(element: Element, key: str, coordinates, where: str) -> None:
    name = element.get(key)
    if name not in coordinates:
        raise VibroError(
            f"{where}: {element.where}.{key}: no mass {name!r}; masses: {', '.join(coordinates)}"
        )


def _between(element: Element, nodes, coordinates, base, where: str) -> None:
    pair = element.get("between")
    if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(p, str) for p in pair)):
        raise VibroError(f"{where}: {element.where}.between: expected two names, got {pair!r}")
    for name in pair:
        if name == BASE and base is None:
            raise VibroError(f"{where}: {element.where}.between: 'base' needs a [base] table (its motion)")
        if name not in nodes:
            raise VibroError(
                f"{where}: {element.where}.between: no mass {name!r}; accepted: {', '.join(nodes)}"
            )
    if pair[0] == pair[1] or not any(p in coordinates for p in pair):
        raise VibroError(
            f"{where}: {element.where}.between: expected two different ends, one a mass, got {pair}"
        )


def _finite(name: str, value: Any) -> float:
    try:
        number = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan
    except OverflowError:  # an integer past the float range
        number = math.inf
    if not math.isfinite(number):
        shown = f"{value!r}" if len(repr(value)) <= 40 else f"a number of {len(repr(value))} digits"
        raise VibroError(f"{name}: expected a finite number, got {shown}")
    return number


MAX_EXPRESSION = 1000  # characters of an expression of the parameters


_OPERATORS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}


def _evaluate(raw: Value, names: Mapping[str, float], where: str) -> float:
    """A number, or an arithmetic expression (+ - * / **, parentheses) of parameter names."""
    if not isinstance(raw, str):
        return _finite(where, raw)
    if len(raw) > MAX_EXPRESSION:
        raise VibroError(f"{where}: an expression of at most {MAX_EXPRESSION} characters, got {len(raw)}")
    try:
        tree = ast.parse(raw, mode="eval").body
    except (SyntaxError, RecursionError, MemoryError, ValueError):
        raise VibroError(f"{where}: not an expression of the parameters: {raw[:40]!r}") from None

    def value(node: ast.AST) -> float:
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):  # not True / False
            return _finite(where, node.value)
        if isinstance(node, ast.Name):
            if node.id not in names:
                accepted = ", ".join(names) or "none"
                raise VibroError(f"{where}: unknown parameter {node.id!r}; parameters: {accepted}")
            return names[node.id]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            return -value(node.operand) if isinstance(node.op, ast.USub) else value(node.operand)
        if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
            try:
                return _OPERATORS[type(node.op)](value(node.left), value(node.right))
            except (ZeroDivisionError, OverflowError):
                raise VibroError(f"{where}: {raw!r} has no finite value") from None
        raise VibroError(f"{where}: not an expression of the parameters: {raw!r}")

    try:
        out = value(tree)
    except RecursionError:
        raise VibroError(f"{where}: {raw[:40]!r}... is nested too deeply to evaluate") from None
    if not (isinstance(out, float) and math.isfinite(out)):
        raise VibroError(f"{where}: {raw!r} has no finite value")
    return out
