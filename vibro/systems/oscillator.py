"""An N-DOF impact oscillator built from a system file: the one ``System`` of vibro.

From a ``SystemDescription`` and its parameters it assembles, in the file's order,
the linear force rows of every region (springs, dampers, engaged stops, forcing)
that the exact engine solves, and the MuJoCo model (``vibro.engines.mujoco.mjcf``) with the
same elements. State s = (q1, q1', ..., qN, qN'), m and m/s; region bit j is set
beyond switching surface j: first the asymmetric dampers (relative velocity > 0),
then the stops (engaged).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from vibro.errors import VibroError
from vibro.systems.base import Surface
from vibro.systems.description import BASE, GROUND, Element, Parameters, SystemDescription

# the stops' force forms: stiffness (d - gap), or stiffness d as the seed prints its obstacle law
OBSTACLE_FORCES = ("offset", "literal")
# runaway limits, in units of the state scale: far beyond any bounded orbit
RUNAWAY = 1e4
# generators kept per system, by frequency (a continuation asks for each several times)
GENERATORS_KEPT = 4096


def speed_to_omega(speed: float | np.ndarray, wavelength: float) -> float | np.ndarray:
    """Excitation frequency omega = 2 pi v / L, rad/s, of a base profile of wavelength L (m) passed
    at speed v (m/s); a scalar or an array of speeds. Raises VibroError for v <= 0 or L <= 0."""
    v = np.asarray(speed, dtype=float)
    if not (math.isfinite(wavelength) and wavelength > 0):
        raise VibroError(f"L: the base wavelength must be a finite number > 0 m, got {wavelength}")
    if not (np.isfinite(v).all() and (v > 0).all()):
        bad = v[~(np.isfinite(v) & (v > 0))].ravel()[0]
        raise VibroError(f"speed: must be a finite number > 0 m/s, got {bad:g}")
    omega = 2.0 * np.pi * v / wavelength
    return float(omega) if omega.ndim == 0 else omega


def omega_to_speed(omega: float | np.ndarray, wavelength: float) -> float | np.ndarray:
    """Speed v = omega L / (2 pi), m/s, for omega in rad/s and a base wavelength L in m."""
    return np.asarray(omega, dtype=float) * wavelength / (2.0 * np.pi)


@dataclass(frozen=True)
class Link:
    """A spring, damper or stop evaluated: d = sum sign * x over its ends.

    ends: ((coordinate index, sign), ...) over masses; base: the base's sign in d (0: none).
    """

    ends: tuple[tuple[int, float], ...]
    base: float = 0.0

    def positions(self, n: int) -> np.ndarray:
        """(n,) coefficients of d over the coordinates."""
        out = np.zeros(n)
        for i, sign in self.ends:
            out[i] = sign
        return out


@dataclass(frozen=True)
class Stop:
    """An evaluated stop: engaged when d > gap (d signed so, whatever its side)."""

    name: str
    link: Link
    gap: float
    stiffness: float
    damping: float

    @property
    def single(self) -> int | None:
        """The coordinate index of a stop on one mass, None for a relative stop."""
        return self.link.ends[0][0] if len(self.link.ends) == 1 else None


@dataclass(frozen=True)
class ImpactOscillator:
    """A system file evaluated for ``params`` (its defaults when None), as a ``System``.

    obstacle_force: "offset" (a stop pushes with stiffness (d - gap)) or "literal" (stiffness d,
      as the seed prints its obstacle law; the exact engine only).
    """

    description: SystemDescription
    params: Parameters | None = None
    obstacle_force: str = "offset"
    _values: dict = field(init=False, repr=False, compare=False)
    _generators: dict = field(init=False, repr=False, compare=False, default_factory=dict)

    def __post_init__(self) -> None:
        if self.params is None:
            object.__setattr__(self, "params", self.description.parameters)
        if self.obstacle_force not in OBSTACLE_FORCES:
            raise VibroError(
                f"obstacle-force: unknown {self.obstacle_force!r}; accepted: {', '.join(OBSTACLE_FORCES)}"
            )
        object.__setattr__(self, "_values", self.description.evaluate(self.params))
        free = self.generators(1.0)[0, : self.dim, : self.dim]
        stiffness = free[1::2, 0::2]
        if np.linalg.matrix_rank(stiffness, tol=1e-15 * np.abs(stiffness).max(initial=1.0)) < self.dof:
            raise VibroError(
                f"{self.description.source}: the free-flight stiffness matrix is singular: some mass has "
                "no spring path to ground or base (a rigid-body mode)"
            )

    # -- what the file says ----------------------------------------------------------
    @property
    def name(self) -> str:
        return self.description.name

    @property
    def coordinates(self) -> tuple[str, ...]:
        return self.description.coordinates

    @property
    def dof(self) -> int:
        return len(self.description.masses)

    @property
    def dim(self) -> int:
        """State dimension 2N."""
        return 2 * self.dof

    @property
    def state_labels(self) -> tuple[str, ...]:
        return tuple(label for c in self.coordinates for label in (c, c + "'"))

    @property
    def plotted(self) -> int:
        """State index of the coordinate the diagrams draw."""
        return 2 * self.coordinates.index(self.description.plotted)

    @property
    def plotted_stops(self) -> tuple[float, ...]:
        """Where the stops on the plotted coordinate alone engage, m (gap, or -gap on the negative side)."""
        i = self.plotted // 2
        return tuple(stop.gap * stop.link.ends[0][1] for stop in self.stops if stop.single == i)

    @property
    def masses(self) -> np.ndarray:
        """(N,) kg."""
        return np.array([self.value(m, "mass") for m in self.description.masses])

    @cached_property
    def stops(self) -> tuple[Stop, ...]:
        """The stops with a stiffness > 0 (a stop of stiffness 0 is off: no switching surface)."""
        out = []
        for name, element in zip(self.description.stop_names, self.description.stops, strict=True):
            if self.value(element, "stiffness") == 0:
                continue
            link = self.link(element)
            if element.get("side", "positive") == "negative":
                link = Link(tuple((c, -s) for c, s in link.ends))
            out.append(
                Stop(
                    name=name,
                    link=link,
                    gap=self.value(element, "gap"),
                    stiffness=self.value(element, "stiffness"),
                    damping=self.value(element, "damping", 0.0),
                )
            )
        return tuple(out)

    @cached_property
    def asymmetric_dampers(self) -> tuple[tuple[Link, float, float], ...]:
        """(link, extension, compression damping N*s/m) of each damper that switches with d'."""
        out = []
        for element in self.description.dampers:
            if element.get("damping") is None:
                link = self.link(element)
                if link.base:
                    raise VibroError(
                        f"{self.description.source}: {element.where}: an asymmetric damper to the base is "
                        "not supported (its switch would move with the base)"
                    )
                out.append((link, self.value(element, "extension"), self.value(element, "compression")))
        return tuple(out)

    @property
    def wavelength(self) -> float | None:
        """The base's wavelength, m (omega = 2 pi v / wavelength), None if it has none."""
        base = self.description.base
        return None if base is None or base.get("wavelength") is None else self.value(base, "wavelength")

    @cached_property
    def surfaces(self) -> tuple[Surface, ...]:
        """The asymmetric dampers' switches (d' = 0), then each stop's contact (d = gap) and, for
        a damped stop, its release: the force stiffness (d - gap) + damping d' reaching 0 (a stop
        pushes, never pulls: it is engaged beyond both)."""
        out = []
        for link, _, _ in self.asymmetric_dampers:
            normal = np.zeros(self.dim)
            normal[1::2] = link.positions(self.dof)
            out.append(Surface(tuple(float(v) for v in normal), 0.0, "damper"))
        for stop in self.stops:
            normal = np.zeros(self.dim)
            normal[0::2] = stop.link.positions(self.dof)
            out.append(Surface(tuple(float(v) for v in normal), stop.gap, stop.name))
            if stop.damping:
                normal[1::2] = stop.damping / stop.stiffness * stop.link.positions(self.dof)
                offset = stop.gap if self.obstacle_force == "offset" else 0.0
                out.append(Surface(tuple(float(v) for v in normal), offset, f"{stop.name} release"))
        return tuple(out)

    @cached_property
    def stop_surfaces(self) -> tuple[int, ...]:
        """The index in ``surfaces`` of each stop's contact (d = gap); a damped stop's release follows it."""
        first, out = len(self.asymmetric_dampers), []
        for stop in self.stops:
            out.append(first)
            first += 2 if stop.damping else 1
        return tuple(out)

    def _engaged(self, region: int) -> list[bool]:
        """Whether each stop is engaged in ``region`` (bits in the order of ``surfaces``)."""
        return [
            bool(region >> bit & 1) and (not stop.damping or bool(region >> (bit + 1) & 1))
            for stop, bit in zip(self.stops, self.stop_surfaces, strict=True)
        ]

    # -- reference -------------------------------------------------------------------
    def generators(self, omega: float) -> np.ndarray:
        """(2**J, 2N+3, 2N+3) generators G of z' = G z, z = (s, sin wt, cos wt, 1), per region;
        read-only, kept for the latest GENERATORS_KEPT frequencies."""
        omega = float(omega)
        out = self._generators.get(omega)
        if out is None:
            if len(self._generators) >= GENERATORS_KEPT:
                self._generators.clear()
            out = self._generators[omega] = self._build_generators(omega)
            out.flags.writeable = False
        return out

    def _build_generators(self, omega: float) -> np.ndarray:
        n, d = self.dof, self.dim
        dampers, stops = self.asymmetric_dampers, self.stops
        out = np.zeros((2 ** len(self.surfaces), d + 3, d + 3))
        masses = self.masses
        for region, g in enumerate(out):
            rows = np.zeros((n, d + 3))  # force on each mass over z, N
            for element in self.description.springs:
                self._add(rows, self.link(element), self.value(element, "stiffness"), 0, omega)
            switching = iter(range(len(dampers)))
            for element in self.description.dampers:
                if element.get("damping") is not None:
                    self._add(rows, self.link(element), self.value(element, "damping"), 1, omega)
                    continue
                j = next(switching)
                link, extension, compression = dampers[j]
                self._add(rows, link, extension if region >> j & 1 else compression, 1, omega)
            for stop, engaged in zip(stops, self._engaged(region), strict=True):
                if engaged:
                    self._add(rows, stop.link, stop.stiffness, 0, omega)
                    if stop.damping:
                        self._add(rows, stop.link, stop.damping, 1, omega)
                    if self.obstacle_force == "offset":
                        for i, sign in stop.link.ends:
                            rows[i, d + 2] += sign * stop.stiffness * stop.gap
            for element in self.description.forces:
                i = self.coordinates.index(element.get("on"))
                amplitude, phase = self.value(element, "amplitude"), self.value(element, "phase", 0.0)
                rows[i, d] += amplitude * math.cos(phase)
                rows[i, d + 1] += amplitude * math.sin(phase)
            for i in range(n):
                g[2 * i, 2 * i + 1] = 1.0
                g[2 * i + 1] = rows[i] / masses[i]
            g[d, d + 1], g[d + 1, d] = omega, -omega
        return out

    def _add(self, rows: np.ndarray, link: Link, coefficient: float, order: int, omega: float) -> None:
        """Add the forces -coefficient * sign_e * d^(order) on each mass end e (order 0: a spring,
        1: a damper) to rows (N, 2N+3); the base's motion enters the sin and cos columns."""
        d = self.dim
        for i, sign in link.ends:
            for j, other in link.ends:
                if sign == other:
                    rows[i, 2 * j + order] -= coefficient
                else:
                    rows[i, 2 * j + order] += coefficient
            if link.base:
                # d holds base * y, y = A sin(wt + phi), y' = A w cos(wt + phi): on e, -sign k base y
                amplitude, phase = self.base_motion()
                pull = -sign * link.base * coefficient * amplitude
                if order:
                    rows[i, d] += pull * omega * -math.sin(phase)
                    rows[i, d + 1] += pull * omega * math.cos(phase)
                else:
                    rows[i, d] += pull * math.cos(phase)
                    rows[i, d + 1] += pull * math.sin(phase)

    def base_motion(self) -> tuple[float, float]:
        """(amplitude m, phase rad) of the base's motion amplitude sin(wt + phase)."""
        base = self.description.base
        return self.value(base, "amplitude"), self.value(base, "phase", 0.0)

    def impact_force(self, state: np.ndarray) -> np.ndarray:
        """Total force of the engaged stops (N) for states (..., 2N)."""
        total = np.zeros(np.shape(state)[:-1])
        for stop in self.stops:
            d = self.distance(stop, state[..., 0::2])
            law = stop.stiffness * (d - (stop.gap if self.obstacle_force == "offset" else 0.0))
            if stop.damping:  # it pushes, never pulls
                law = np.maximum(law + stop.damping * self.distance(stop, state[..., 1::2]), 0.0)
            total = total + np.where(d > stop.gap, law, 0.0)
        return total

    def impact_gap(self, state: np.ndarray) -> np.ndarray:
        """Distance to the nearest stop, gap - d, m, for states (..., 2N) (< 0 engaged; inf: none)."""
        gap = np.full(np.shape(state)[:-1], np.inf)
        for stop in self.stops:
            gap = np.minimum(gap, stop.gap - self.distance(stop, state[..., 0::2]))
        return gap

    def runaway_limits(self) -> tuple[float, float]:
        return self._runaway_limits

    @cached_property
    def _runaway_limits(self) -> tuple[float, float]:
        from vibro.systems.scales import state_scale

        scale = state_scale(self)
        return RUNAWAY * float(scale[0]), RUNAWAY * float(scale[1])

    @staticmethod
    def distance(stop: Stop, positions: np.ndarray) -> np.ndarray:
        """d of a stop for positions (..., N)."""
        (i, sign), *rest = stop.link.ends
        d = positions[..., i] if sign > 0 else -positions[..., i]
        for j, other in rest:
            d = d + positions[..., j] if other > 0 else d - positions[..., j]
        return d

    # -- evaluation ------------------------------------------------------------------
    def value(self, element: Element, key: str, default: float | None = None) -> float:
        """The evaluated number of ``element``'s ``key`` for these parameters (default if absent)."""
        value = self._values.get((element.where, key))
        if value is None:
            if default is None:
                raise KeyError(f"{element.where}.{key}")
            return default
        return value

    def link(self, element: Element) -> Link:
        """The ``Link`` of an element's ``on`` or ``between`` (ground dropped, base noted)."""
        if element.get("on") is not None:
            return Link(((self.coordinates.index(element.get("on")), 1.0),))
        first, second = element.get("between")
        ends, base = [], 0.0
        for name, sign in ((first, 1.0), (second, -1.0)):
            if name == BASE:
                base = sign
            elif name != GROUND:
                ends.append((self.coordinates.index(name), sign))
        return Link(tuple(ends), base)


def component_names(system: ImpactOscillator) -> dict[str, int]:
    """A state component's names -> its index: the system's state labels (x1, x1', ...), and for
    each velocity q' also v + q without its first letter (x2' is v2), where that is unique."""
    labels = system.state_labels
    names = {label: i for i, label in enumerate(labels)}
    aliases = [("v" + labels[i - 1][1:], i) for i in range(1, len(labels), 2) if len(labels[i - 1]) > 1]
    short = [a for a, _ in aliases]
    names.update({a: i for a, i in aliases if short.count(a) == 1 and a not in names})
    return names


def component(system: ImpactOscillator, name: str, field: str = "state") -> int:
    """The index of state component ``name`` (``component_names``); one line naming ``field`` if
    the system has none of that name."""
    names = component_names(system)
    if name not in names:
        raise VibroError(
            f"{field}: {system.name} has no state component {name!r}; accepted: {', '.join(names)}"
        )
    return names[name]


def component_unit(index: int) -> str:
    """The unit of state component ``index``: m for a coordinate, m/s for its velocity."""
    return "m/s" if index % 2 else "m"
