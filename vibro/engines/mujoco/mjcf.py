"""The MuJoCo model of an ``ImpactOscillator``, built through MjSpec from the system file.

- Each mass is a body on a world slide joint along the drawing axis; its joint carries the
  springs and symmetric dampers to ground and base.
- Springs and symmetric dampers between two masses are one fixed tendon per pair, d = x_a - x_b
  oriented as the first element that joins them.
- An asymmetric damper is two velocity actuators on that tendon, each limited to one sign of
  force, one acting in extension (d' > 0), the other in compression.
- The forcing: a motor per [[force]] (gear the amplitude) and, for springs and dampers to the
  base, a motor with the base's force (gear stiffness * amplitude, damping * amplitude). The
  engine sets their controls to omega**power * sin(wt + phase) (``forcing_actuators``).
- A stop, by ``ModelOptions.obstacle``: a normal-only geom contact ("contact", "mujoco-default";
  a sphere on the mass against a wall, or against a pad on the other mass), a joint or tendon
  limit ("limit"), or a dead-band tendon spring ("spring"); solref is tuned to its stiffness.

Sizes and distances are in the system's own length unit u = 10**round(log10(length scale)),
so that the model looks and computes alike whatever the units; the paper's systems get
u = 0.01 m, the layout of the hand-written models they replace.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from vibro.engines.mujoco.options import (
    ModelOptions,
    add_deadband_spring,
    check_stops,
    compile_spec,
    direct_solref,
    load_spec,
    solver_params,
    write_obstacle,
)
from vibro.errors import VibroError
from vibro.systems.oscillator import ImpactOscillator
from vibro.systems.scales import fastest_rate, free_rate, state_scale

# MuJoCo's default stepping, in units of the fastest rate (1/s) of any region (module docstring
# of ``vibro.engines.mujoco.engine``): the fine step resolves a contact in ~180 steps, and RK4 at the
# coarse step stays stable through a contact (|lambda| h < 2.8)
FINE_STEP = 0.0175
COARSE_STEP = 2.1
# RK4's free-flight step at most, in units of 1 / free_rate: what COARSE_STEP / fastest gave a stop
# 10 times faster than free flight (the criterion for a coarse step before 0.3.0). Validated in
# tests/test_refined_stepping.py: 0.09 (the paper's oscillator), 0.12 (the absorber), 0.21 (the
# quarter car, where it binds)
FREE_STEP = 0.21
# Section-point error, per unit of free_rate * dt and of the state scale: the spread of the
# period-1 section points that the stepping error alone creates (measured on the paper's grid,
# see tests/test_sweep.py) stays below it (``MujocoEngine.section_tolerance``)
SECTION_ERROR = 1.0
# the share of that error that the damper switches of one period may take in RK4 steps
# (``switch_step``), and the switches of each asymmetric damper in one period (a period-1 orbit)
SWITCH_SHARE = 0.5
SWITCHES = 2
PITCH, HEIGHT = 50, 30  # masses drawn PITCH u apart, HEIGHT u above the floor
IMPACTOR_OFFSET, IMPACTOR_RADIUS = 9, 2  # the stop's sphere on its mass, u
PAD_OFFSET, PAD_WIDTH, PAD_THICKNESS = 13, 4, 1  # a relative stop's pad on its mass (half sizes), u
WALL_SIZE = (30, 30, 1)  # u
FAR = 1e5  # u: the open end of a limit or a dead band
FORCE_BOUND = 1e30  # N: the one-sided dampers' open end
COLORS = ((0.2, 0.4, 0.8, 1), (0.85, 0.35, 0.2, 1), (0.3, 0.65, 0.3, 1), (0.6, 0.3, 0.7, 1))


def system_stepping(system: ImpactOscillator) -> tuple[float, float | None]:
    """MuJoCo's default (dt, coarse dt or None) for ``system``, s.

    dt, the step of every contact: the [mujoco] table's, else FINE_STEP / fastest rate. The coarse
    step of the impact-refined stepping (RK4 wherever no stop is near, so a stop-free system steps
    only at it): the table's coarse_dt, else the smooth step where it is coarser than dt, the
    least of COARSE_STEP / fastest rate (RK4 stable through a contact), FREE_STEP / free_rate
    (RK4 accurate in free flight) and ``switch_step`` (through the dampers' switches).
    """
    table = system.description.mujoco
    fastest = fastest_rate(system)
    fine = FINE_STEP / fastest
    dt = system.value(table, "dt", fine) if table is not None else fine
    if table is not None and table.get("coarse_dt") is not None:
        return dt, system.value(table, "coarse_dt")
    coarse = min(COARSE_STEP / fastest, FREE_STEP / free_rate(system), switch_step(system, dt))
    return dt, (coarse if coarse > dt else None)


def switch_step(system: ImpactOscillator, dt: float) -> float:
    """The largest RK4 step, s, through the asymmetric dampers' sign switches (inf without one) that
    keeps their error within SWITCH_SHARE of the section error of an engine at the fine step dt (s).

    At a switch (d' = 0) the damping force is continuous and only its slope jumps: the field f
    of s' = f(s) is continuous, its Jacobian jumps by dJ (the damper's region generator minus
    region 0's). RK4 is Simpson's rule over its stages, so a step h with the switch at the
    fraction u of it misses the integral of the kink dJ f (t - u h)+ by

        e = dJ f h^2 c(u),  c(u) = (1 - u)^2 / 2 - ((1 - u) + 4 (1/2 - u)+) / 6,  |c| <= 1/24

    (at u = 1/2): O(h^2) per switch, where a smooth step errs O(h^5). Each component of f is at
    most its state scale times free_rate, so SWITCHES switches per period of each damper err
    e_i <= SWITCHES h^2 / 24 free_rate (sum_j |dJ_j| scale)_i; held to SWITCH_SHARE of the section
    error SECTION_ERROR free_rate dt scale_i (``MujocoEngine.section_tolerance``):

        h = sqrt(24 SWITCH_SHARE SECTION_ERROR dt / SWITCHES min_i(scale_i / (sum_j |dJ_j| scale)_i)).

    The quarter car: (sum |dJ| scale) is 2 (b_rebound - b_compression) / m1 z1'-scale in z1', so
    h = sqrt(6 SWITCH_SHARE dt m1 / (b_rebound - b_compression)) = 3.0e-3 s at dt = 1e-4 s.
    """
    count = len(system.asymmetric_dampers)
    if count == 0:
        return math.inf
    d = system.dim
    g = system.generators(1.0)[:, :d, :d]
    jump = sum(np.abs(g[2**j] - g[0]) for j in range(count))
    scale = state_scale(system)
    with np.errstate(divide="ignore"):
        ratio = np.min(scale / (jump @ scale))
    return math.sqrt(24 * SWITCH_SHARE * SECTION_ERROR * dt / SWITCHES * ratio)


def build_model(
    system: ImpactOscillator, options: ModelOptions, path: Path | str | None = None
) -> mujoco.MjModel:
    """The MuJoCo model of ``system``, or the MJCF file at ``path`` (one ``vibro model`` wrote)
    with only ``options`` written into it.

    Its qpos and qvel are (q1, ..., qN) and (q1', ..., qN'); the actuators of
    ``forcing_actuators`` apply gear * omega**power * sin(wt + phase).
    """
    if system.obstacle_force != "offset":
        raise VibroError(
            "obstacle-force: MuJoCo's stops push with stiffness (d - gap); 'literal' needs --engine reference"
        )
    spec = build_spec(system, options) if path is None else load_spec(path, required_names(system))
    return compile_spec(spec, options)


def stop_force(
    system: ImpactOscillator, options: ModelOptions, step_start: np.ndarray, qfrc_constraint: np.ndarray
) -> np.ndarray:
    """(m, s) total stop force of s MuJoCo steps from their starting states (m, s, 2N) and
    qfrc_constraint (m, s, N), which mj_step computes at the step's start: the constraint force
    resolved onto the stops' directions."""
    stops = system.stops
    if options.obstacle == "spring" or not stops:  # the tendon springs' own law, at the step's start
        return system.impact_force(step_start)
    if len(stops) == 1:  # the force on any end e of the stop is -sign_e F
        i, sign = stops[0].link.ends[-1]
        return qfrc_constraint[..., i] if sign < 0 else -qfrc_constraint[..., i]
    # several stops: resolve the constraint force onto the stops engaged at the step's start
    directions = np.stack([stop.link.positions(system.dof) for stop in stops], axis=1)  # (N, J)
    positions = step_start[..., 0::2]
    engaged = np.stack([system.distance(s, positions) > s.gap for s in stops], axis=-1)
    code = engaged @ (1 << np.arange(len(stops)))  # (m, s) the engaged set, as bits
    total = np.zeros(code.shape)
    for pattern in np.unique(code[code > 0]):
        active = (pattern >> np.arange(len(stops))) & 1 == 1
        here = code == pattern
        total[here] = -(qfrc_constraint[here] @ np.linalg.pinv(directions[:, active]).T).sum(axis=-1)
    return total


def length_unit(system) -> float:
    """u = 10**round(log10(length scale)), m: the model's unit of size."""
    return 10.0 ** round(math.log10(float(state_scale(system)[0])))


def forcing_actuators(system) -> tuple[tuple[str, float, int], ...]:
    """(actuator name, phase rad, power of omega) of the forcing motors, in model order."""
    out = [
        (_force_name(i), system.value(f, "phase", 0.0), 0) for i, f in enumerate(system.description.forces)
    ]
    if system.description.base is not None:
        _, phase = system.base_motion()
        for name, _, order in _base_drives(system):
            out.append((name, phase + (math.pi / 2 if order else 0.0), order))
    return tuple(out)


def required_names(system) -> dict[str, tuple[str, ...]]:
    """What a user MJCF (``--model``) must name for this system's driver."""
    return {"joint": system.coordinates, "actuator": tuple(a for a, _, _ in forcing_actuators(system))}


def build_spec(system, options: ModelOptions) -> mujoco.MjSpec:
    """The MjSpec of ``system`` with the stop variant and solver parameters of ``options`` (each
    stop's own, ``ModelOptions.stop_solref`` / ``stop_solimp``, written into its geoms or limit)."""
    check_stops(options, system.description.stop_names)
    u = length_unit(system)
    axis = np.array((1.0, 0.0, 0.0) if system.description.axis == "x" else (0.0, 0.0, 1.0))
    spec = mujoco.MjSpec()
    spec.modelname = system.name
    spec.compiler.degree = False
    spec.option.enableflags |= int(mujoco.mjtEnableBit.mjENBL_DIAGEXACT)  # exact 1/m in solref tuning
    masses = system.masses
    bodies = []
    for i, coordinate in enumerate(system.coordinates):
        along = PITCH * u * i if system.description.axis == "x" else HEIGHT * u + PITCH * u * i
        pos = along * axis + (HEIGHT * u * np.array((0.0, 0.0, 1.0)) if system.description.axis == "x" else 0)
        body = spec.worldbody.add_body(name=coordinate, pos=pos.tolist())
        body.mass = float(masses[i])
        body.inertia = [float(masses[i]) * u * u] * 3
        body.explicitinertial = True
        joint = body.add_joint(name=coordinate, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis.tolist())
        joint.springref = 0.0
        half = 7 * u * (masses[i] / masses.max()) ** (1 / 3) + 3 * u
        body.add_geom(
            name=coordinate,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half] * 3,
            contype=0,
            conaffinity=0,
            density=0.0,
            rgba=list(COLORS[i % len(COLORS)]),
        )
        bodies.append(body)
    tendons = _links(spec, system)
    for i, element in enumerate(system.description.forces):
        _motor(spec, _force_name(i), element.get("on"), system.value(element, "amplitude"))
    for name, (coordinate, gear), _ in _base_drives(system):
        _motor(spec, name, coordinate, gear)
    for k, (link, extension, compression) in enumerate(system.asymmetric_dampers):
        tendon, orientation = tendons[_pair(system, link)]
        ranges = ((-FORCE_BOUND, 0.0), (0.0, FORCE_BOUND))
        if orientation < 0:  # the tendon measures -d: its extension is the damper's compression
            ranges = ranges[::-1]
        for label, kv, forcerange in (
            ("extension", extension, ranges[0]),
            ("compression", compression, ranges[1]),
        ):
            damper = spec.add_actuator(name=f"damper{k + 1}_{label}", target=tendon.name)
            damper.trntype = mujoco.mjtTrn.mjTRN_TENDON
            damper.set_to_velocity(kv=kv)
            damper.gainprm[0], damper.biasprm[2] = kv, -kv
            damper.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
            damper.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            damper.forcerange = list(forcerange)
    limited_joints: set[int] = set()
    for k, stop in enumerate(system.stops):
        _stop(spec, system, options, k, stop, bodies, axis, u, limited_joints)
    return spec


def _force_name(i: int) -> str:
    return f"force{i + 1}"


def _base_drives(system):
    """(actuator, (coordinate, gear N), order) of the base's springs (order 0) and dampers (1)."""
    if system.description.base is None:
        return []
    amplitude, _ = system.base_motion()
    out = []
    for order, (table, key) in enumerate((("springs", "stiffness"), ("dampers", "damping"))):
        for element in getattr(system.description, table):
            link = system.link(element)
            if link.base and element.get(key) is not None:
                ((i, sign),) = link.ends
                gear = -sign * link.base * system.value(element, key) * amplitude
                name = f"base_{'damper' if order else 'spring'}_{system.coordinates[i]}"
                out.append((name, (system.coordinates[i], gear), order))
    return out


def _motor(spec: mujoco.MjSpec, name: str, coordinate: str, gear: float) -> None:
    motor = spec.add_actuator(name=name, target=coordinate)
    motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
    motor.set_to_motor()
    motor.gear[0] = gear
    motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE


def _pair(system, link) -> tuple[int, int]:
    return tuple(sorted(i for i, _ in link.ends))


def _links(spec: mujoco.MjSpec, system) -> dict[tuple[int, int], tuple[mujoco.MjsTendon, float]]:
    """Write the springs and dampers: on the joints (to ground, base) or on one fixed tendon per pair
    of masses. Returns pair -> (tendon, its orientation relative to d of the pair's first element)."""
    tendons: dict[tuple[int, int], tuple[mujoco.MjsTendon, dict[int, float]]] = {}
    for table, key, attribute in (("springs", "stiffness", "stiffness"), ("dampers", "damping", "damping")):
        for element in getattr(system.description, table):
            link = system.link(element)
            if len(link.ends) == 1:
                ((i, _),) = link.ends
                if element.get(key) is not None:
                    joint = spec.joint(system.coordinates[i])
                    getattr(joint, attribute)[0] += system.value(element, key)
                continue
            pair = _pair(system, link)
            if pair not in tendons:
                first, second = (system.coordinates[j] for j in pair)
                tendon = spec.add_tendon(name=f"{first}_{second}")
                coefs = dict(link.ends)
                for j in pair:
                    tendon.wrap_joint(system.coordinates[j], coefs[j])
                tendon.springlength = [0.0, 0.0]
                tendons[pair] = (tendon, coefs)
            if element.get(key) is not None:
                getattr(tendons[pair][0], attribute)[0] += system.value(element, key)
    return {pair: (tendon, _orientation(system, pair, coefs)) for pair, (tendon, coefs) in tendons.items()}


def _orientation(system, pair, coefs) -> float:
    """+1 when the pair's asymmetric damper (if any) measures d as the tendon does, else -1."""
    for link, _, _ in system.asymmetric_dampers:
        if _pair(system, link) == pair:
            return 1.0 if dict(link.ends) == coefs else -1.0
    return 1.0


def _stop(spec, system, options: ModelOptions, k: int, stop, bodies, axis, u: float, limited: set) -> None:
    """Write stop k as the variant ``options.obstacle`` asks for."""
    inverse_mass = 0.0
    for i, _ in stop.link.ends:
        inverse_mass += 1.0 / system.masses[i]
    solref = direct_solref(stop.stiffness, inverse_mass, options, damping=stop.damping)
    name = stop.name
    if options.obstacle == "spring" and stop.damping:
        raise VibroError(f"obstacle: {name} is damped; the 'spring' variant has no damping (use contact)")
    along = int(np.argmax(axis))
    single = stop.single
    if single is not None:
        sign = stop.link.ends[0][1]
        body = bodies[single]
        impactor = body.add_geom(
            name=f"{name}_impactor",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[IMPACTOR_RADIUS * u, 0, 0],
            pos=(sign * IMPACTOR_OFFSET * u * axis).tolist(),
        )
        # the wall's plane sits where the impactor's surface is when the mass is at the gap
        contact = body.pos[along] + impactor.pos[along] + sign * impactor.size[0]
        wall_body = spec.worldbody.add_body(name=f"{name}_wall", pos=list(body.pos))
        wall_body.pos[along] = contact + sign * stop.gap
        wall = wall_body.add_geom(
            name=f"{name}_wall", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[s * u for s in WALL_SIZE]
        )
        wall.alt.type = mujoco.mjtOrientation.mjORIENTATION_ZAXIS
        wall.alt.zaxis = (-sign * axis).tolist()
        geoms = (impactor.name, wall.name)
    else:
        (a, _), (b, _) = sorted(stop.link.ends, key=lambda end: -end[1])  # d = x_a - x_b
        size = [PAD_WIDTH * u] * 3
        size[along] = PAD_THICKNESS * u
        pad = bodies[a].add_geom(
            name=f"{name}_pad",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=size,
            pos=(PAD_OFFSET * u * axis).tolist(),
        )
        pad_top = bodies[a].pos[along] + pad.pos[along] + pad.size[along]
        bumper = bodies[b].add_geom(name=f"{name}_bumper", type=mujoco.mjtGeom.mjGEOM_SPHERE)
        bumper.size = [IMPACTOR_RADIUS * u, 0, 0]
        bumper.pos[along] = pad_top + stop.gap + bumper.size[0] - bodies[b].pos[along]
        geoms = (pad.name, bumper.name)
    write_obstacle(spec, geoms, options, solref, stop=name)
    for geom in geoms:  # each stop's pair collides only with itself
        spec.geom(geom).contype = spec.geom(geom).conaffinity = (1 << k) if spec.geom(geom).contype else 0
        spec.geom(geom).rgba = [0.6, 0.6, 0.6, 1]
    far = FAR * u
    coefs = {system.coordinates[i]: s for i, s in stop.link.ends}
    if single is not None:
        sign = stop.link.ends[0][1]
        coefs = {system.coordinates[single]: 1.0}
        free = (-far, stop.gap) if sign > 0 else (-stop.gap, far)
    else:  # the tendon measures -d, engaged below -gap
        coefs = {c: -s for c, s in coefs.items()}
        coefs = {
            system.coordinates[i]: coefs[system.coordinates[i]] for i in sorted(i for i, _ in stop.link.ends)
        }
        free = (-stop.gap, far)
    if options.obstacle == "limit":
        if single is not None and single not in limited:
            limited.add(single)
            target = spec.joint(system.coordinates[single])
        else:
            target = spec.add_tendon(name=f"{name}_limit")
            for coordinate, coef in coefs.items():
                target.wrap_joint(coordinate, coef)
        target.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        target.range = list(free)
        target.solref_limit, target.solimp_limit = solver_params(options, solref, name)
        target.margin = 0.0
    elif options.obstacle == "spring":
        add_deadband_spring(spec, f"{name}_spring", coefs, stop.stiffness, free)


def model_files(name: str) -> tuple[str, str]:
    """The files ``write_model`` writes for the system ``name``: its model and the scene."""
    return f"{name}.xml", "scene.xml"


def write_model(system, options: ModelOptions, directory) -> tuple:
    """Write the model as ``<name>.xml`` and a viewing ``scene.xml`` that includes it (floor, light,
    camera framing the masses) into ``directory``; returns both paths."""
    directory = Path(directory)
    spec = build_spec(system, options)
    spec.option.timestep = options.timestep if options.timestep is not None else system_stepping(system)[0]
    spec.option.gravity = [0.0, 0.0, 0.0]
    model_name, scene_name = model_files(system.name)
    model_file = directory / model_name
    model_file.write_text(spec.to_xml())
    u = length_unit(system)
    span = PITCH * u * max(system.dof - 1, 1)
    center = (span / 2, 0, HEIGHT * u) if system.description.axis == "x" else (0, 0, HEIGHT * u + span / 2)
    distance = 3 * span + 60 * u
    scene = f"""<!-- Viewing scene for {system.name}: floor, light, camera. -->
<mujoco model="{system.name}_scene">
  <include file="{model_file.name}"/>

  <visual>
    <global azimuth="90" elevation="-15"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="4 4" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="top" pos="{center[0]:g} 0 {center[2] + distance:g}" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="{distance:g} {distance:g} {u:g}" material="grid"
          contype="0" conaffinity="0"/>
    <camera name="side" pos="{center[0]:g} {-distance:g} {center[2]:g}" xyaxes="1 0 0 0 0 1"/>
  </worldbody>
</mujoco>
"""
    scene_file = directory / scene_name
    scene_file.write_text(scene)
    return model_file, scene_file
