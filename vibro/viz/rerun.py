"""Replay runs and bifurcation diagrams in the Rerun viewer; the only module that imports ``rerun``.

``rerun`` is imported inside the functions, so ``import vibro`` stays fast and a
missing rerun-sdk is a one-line ``VibroError``. Units: s, m, m/s, N, rad/s.

Public functions (``rec`` is a ``rerun.RecordingStream``)::

    open_recording(path: Path | str | None = None, *, spawn: bool = False) -> RecordingStream
        a recording written to the .rrd ``path`` and/or streamed to a newly spawned viewer
    send_blueprint(rec, *, runs: Mapping[str, RunResult] = {}, bifurcations: Sequence[str] = ()) -> None
        the default layout for the runs (prefix -> result) and bifurcation prefixes logged in ``rec``
    close_recording(rec) -> None
        flush and finish the file
    log_runs(rec, runs: Mapping[str, RunResult]) -> None
        each run under ``/{prefix}``, all on the ``sim_time`` timeline, sharing one section view
    log_bifurcation(rec, omega (n,), poincare (n, k, 4), status (n,), *, prefix: str,
                    titles: tuple[str, str] = ("omega (rad/s)", "x2 (m)")) -> None
        x2 at the section against omega under ``/{prefix}``; status is a string per omega,
        "ok" for a finished run, anything else for a failed one (drawn red on the lower edge);
        titles name the axes (e.g. ("v (m/s)", "z2 (m)") with speeds for the quarter car)
    write_runs(runs: Mapping[str, RunResult], path, *, spawn: bool = False) -> None
        open + blueprint + log_runs + close: ``vibro replay``, ``vibro simulate --rrd``
    write_bifurcation(path, omega, poincare, status, *, prefix="sweep", titles=..., spawn=False) -> None
        the same for one diagram: ``vibro sweep --rrd``
    log_map(rec, grid: MapGrid, *, prefix: str = "map", figure: Path | None = None) -> None
        a 2-D sweep's map (``vibro.plots.maps.map_grid``) under ``/{prefix}`` (static), with
        the rendered PNG ``figure`` if given
    write_map(path, grid, *, prefix="map", figure=None, spawn=False) -> None
        open + blueprint + log_map + close: ``vibro map --rrd``
    write_basins(path, labels (ny, nx), classes, *, legend, figure=None, prefix="basins") -> None
        a basin map (``vibro basins --rrd``): its figure, class-id image and legend, static
    replay_indices(t (S,), force (S,), *, rate: float = REPLAY_RATE) -> (m,) int
        the trajectory samples that are logged
    scene_geometry(system: ImpactOscillator) -> Scene
        the 3D scene's shapes, springs and contact points (arrays, m) from the system's MuJoCo model

Entities of one run (prefix ``p``), on the ``sim_time`` duration timeline. The
series are named after the system's state labels (x1, x1', x2, x2' for the
vibro-impact oscillator, z1 ... for the quarter car, with ' written _dot). The 3D
scene is drawn from the system's MuJoCo model (``vibro.engines.mujoco.mjcf``; ``scene_geometry``)::

    /p/scene                 3D, z up, the drawing axis x or z
    /p/scene/{mass}          the mass's box (the model's size and colour), posed by Transform3D
                             columns at its body position + its coordinate along the axis
    /p/scene/{mass}/{stop}_{impactor,pad,bumper}   a stop's geoms on the mass, moving with it
    /p/scene/{stop}_wall     static: a single-mass stop's wall, a thin box behind its plane
    /p/scene/ground/{mass}   static: the anchor of the mass's spring to ground (or base)
    /p/scene/springs/{name}  zig-zag line strips ({mass}_ground, and {a}_{b} between two
                             masses), posed by a translation and a scale along the axis
    /p/scene/contact         a marker at the stop's contact point for FLASH_TIME s after each
                             impact begins
    /p/series/{x1,x1_dot,x2,x2_dot,force}   scalars: m, m/s, m, m/s, N (obstacle force)
    /p/impacts               one row per impact: its peak force, at the peak's time
    /p/poincare/points       the section points, one row per section time (x2, x2')
    /p/poincare/attractor    the kept trajectory in the (x2, x2') plane (static)
    /section/frame           axes and tick labels of the section view (static)

Replay rate: poses and scalars are logged at REPLAY_RATE (100 Hz), plus every
sample within one sample of a contact. An impact lasts about 4.5 ms (4 to 5
samples at the default 1 ms sample_dt), so 100 Hz alone would skip most of them;
this way each keeps its shape and peak. The full-resolution trajectory is what
``--out`` saves (.npz).

Entities of a map (prefix ``p``, all static; G = (m, n): m parameter values by n omegas, both
increasing; the images have the largest parameter value in their top row)::

    /p/figure                the PNG of ``vibro.plots.maps.plot_map``
    /p/lle                   image: the LLE colours of panel (a), NaN grey
    /p/labels                segmentation image: category i (``grid.names``) has class id i, or
                             len(names) + i (a paler colour, "... (uncertain)") for an uncertain point
    /p/legend                markdown: the title, the categories with their counts, the uncertain rule
    /p/grid/{lle,period,label_index,uncertain}   tensors G: 1/s (NaN: none), period (0: none),
                             category index, 0/1
    /p/grid/omega, /p/grid/{param}               tensors (n,) rad/s and (m,) in the parameter's unit

The section and bifurcation views are 2D views of a frame with drawn axes and
tick labels in real units. Rerun's 2D view has y pointing down, so the vertical
quantity is drawn at -y.
"""

from __future__ import annotations

import math
import shutil
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vibro.engines.mujoco.mjcf import build_model
from vibro.errors import VibroError

if TYPE_CHECKING:
    import rerun as rr

    from vibro.dynamics.simulate import RunResult
    from vibro.plots.maps import MapGrid

TIMELINE = "sim_time"
REPLAY_RATE = 100.0  # Hz, poses and scalars between impacts
FLASH_TIME = 0.1  # s, how long the contact marker stays on after an impact begins

# Scene sizes, in the model's length unit u (``vibro.engines.mujoco.mjcf.length_unit``)
SPRING_LENGTH = 25  # a spring to ground at q = 0, from its anchor to its mass
ANCHOR_HALF = 2  # half thickness of a ground anchor along the axis
WALL_HALF = 1  # half thickness of a stop's wall, drawn behind its plane
ZIGZAG = 3  # the springs' zig-zag amplitude
FLASH_RADIUS = 3  # the contact marker
EYE_TAN = (0.55, 0.45)  # tan of the 3D view's half field of view across and up, with a margin

RUN_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40))  # one per run, in order
STEEL, SPRING, FLASH, FAILED = (150, 150, 150), (90, 90, 90), (255, 210, 0), (214, 39, 40)
FRAME_WIDTH = 1.5  # width of the 2D plot frame (its height is 1)


def open_recording(path: Path | str | None = None, *, spawn: bool = False) -> rr.RecordingStream:
    """A recording written to the .rrd file ``path`` and/or streamed to a spawned viewer."""
    rr = _rerun()
    if path is None and not spawn:
        raise VibroError("rrd: nowhere to send the recording: give a file or open a viewer (--spawn)")
    rec = rr.RecordingStream("vibro")
    sinks: list[Any] = []
    if spawn:
        try:
            rr.spawn(connect=False, executable_path=_viewer_executable(), recording=rec)
        except (RuntimeError, OSError) as exc:
            raise VibroError(f"spawn: cannot start the Rerun viewer: {str(exc).splitlines()[0]}") from None
        sinks.append(rr.GrpcSink())
    if path is not None:
        sinks.append(rr.FileSink(str(path)))
    try:
        rec.set_sinks(*sinks)
    except RuntimeError as exc:  # the file cannot be created
        reason = str(exc).split(": ", 1)[-1].split(" (os error")[0]
        raise VibroError(f"rrd: cannot write {str(path)!r}: {reason}") from None
    return rec


def close_recording(rec: rr.RecordingStream) -> None:
    """Flush everything logged to ``rec`` and finish its file."""
    try:
        rec.flush()
    except RuntimeError as exc:  # e.g. a spawned viewer that did not start
        raise VibroError(f"rrd: sending the recording failed: {str(exc).splitlines()[0]}") from None
    finally:
        rec.disconnect()


def send_blueprint(
    rec: rr.RecordingStream,
    *,
    runs: Mapping[str, RunResult] | None = None,
    bifurcations: Sequence[str] = (),
    maps: Sequence[str] = (),
) -> None:
    """Make the default layout active: the runs' 3D views side by side, their series overlaid, the section.

    runs: prefix -> result, as given to ``log_runs``; bifurcations: prefixes given to ``log_bifurcation``;
    maps: prefixes given to ``log_map``.
    """
    rr = _rerun()
    rrb = rr.blueprint
    runs = runs or {}
    rows, shares = [], []
    scenes = []
    for p, r in runs.items():
        position, target = scene_geometry(r.config.make_system()).eye()
        eye = rrb.EyeControls3D(position=position, look_target=target, eye_up=(0, 0, 1))
        scenes.append(rrb.Spatial3DView(origin=f"/{p}/scene", name=_label(r), eye_controls=eye))
    if scenes:
        rows.append(rrb.Horizontal(*scenes))
        shares.append(2)
    if runs:
        first_run = next(iter(runs.values()))
        labels = _state_labels(first_run)
        k = first_run.config.make_system().plotted  # the section plane (q_k, q_k')
        order = [k, *(i for i in range(0, len(labels), 2) if i != k)]  # positions: plotted first

        def series(j: int, unit: str) -> Any:
            return rrb.TimeSeriesView(
                name=f"{labels[j]} ({unit})",
                origin="/",
                contents=[f"/{p}/series/{_entity(labels[j])}" for p in runs],
            )

        rows.append(
            rrb.Horizontal(
                rrb.Vertical(
                    rrb.Tabs(*(series(i, "m") for i in order), *(series(i + 1, "m/s") for i in order)),
                    rrb.TimeSeriesView(
                        name="obstacle force (N)",
                        origin="/",
                        contents=[c for p in runs for c in (f"/{p}/series/force", f"/{p}/impacts")],
                    ),
                ),
                rrb.Spatial2DView(
                    name=f"Poincaré section ({labels[k]}, {labels[k + 1]}) and attractor",
                    origin="/",
                    contents=["/section/**", *(f"/{p}/poincare/**" for p in runs)],
                    time_ranges=rrb.VisibleTimeRange(
                        TIMELINE,
                        start=rrb.TimeRangeBoundary.infinite(),
                        end=rrb.TimeRangeBoundary.cursor_relative(),
                    ),
                ),
                column_shares=[3, 2],
            )
        )
        shares.append(3)
    for p in bifurcations:
        rows.append(rrb.Spatial2DView(name=f"bifurcation diagram ({p})", origin=f"/{p}"))
        shares.append(3)
    for p in maps:
        rows.append(
            rrb.Horizontal(
                rrb.Spatial2DView(name=f"map ({p})", origin=f"/{p}/figure"),
                rrb.Vertical(
                    rrb.Spatial2DView(name="LLE", origin=f"/{p}/lle"),
                    rrb.Spatial2DView(name="label (pale: uncertain)", origin=f"/{p}/labels"),
                ),
                rrb.TextDocumentView(name="legend", origin=f"/{p}/legend"),
                column_shares=[4, 2, 1],
            )
        )
        shares.append(3)
    panels = [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed")]
    if runs:  # on the replay's timeline, looping when played
        panels.append(rrb.TimePanel(state="collapsed", timeline=TIMELINE, loop_mode="all"))
    layout = rrb.Blueprint(rrb.Vertical(*rows, row_shares=shares), *panels)
    rec.send_blueprint(layout, make_active=True, make_default=True)


def log_runs(rec: rr.RecordingStream, runs: Mapping[str, RunResult]) -> None:
    """Log each run under ``/{prefix}`` (prefix -> result); failed runs are left out.

    Log all runs in one call: they share the section view's frame.
    """
    rr = _rerun()
    ok = {p: r for p, r in runs.items() if len(r.t) and not r.failed}
    if not ok:
        return
    first = next(iter(ok.values()))
    labels = _state_labels(first)
    k = first.config.make_system().plotted  # the section plane (q_k, q_k')
    plane = np.concatenate([r.trajectory[:, k : k + 2] for r in ok.values()])
    frame = _Frame.around(plane[:, 0], plane[:, 1])
    frame.log(rec, "/section/frame", x_title=f"{labels[k]} (m)", y_title=f"{labels[k + 1]} (m/s)")
    for i, (prefix, result) in enumerate(runs.items()):
        if prefix in ok:
            color = RUN_COLORS[i % len(RUN_COLORS)]
            _log_run(rec, rr, result, frame, prefix=prefix, color=color, first=result is first)


def log_bifurcation(
    rec: rr.RecordingStream,
    omega: np.ndarray,
    poincare: np.ndarray,
    status: np.ndarray,
    *,
    prefix: str,
    titles: tuple[str, str] = ("omega (rad/s)", "x2 (m)"),
) -> None:
    """Log a bifurcation diagram, x2 at the section against omega, under ``/{prefix}`` (static).

    omega: (n,) rad/s; poincare: (n, k, 4) section points (x1, x1', x2, x2'); status: (n,) str,
    "ok" for a finished run (its points are drawn), anything else for a failed one.
    titles: the horizontal and vertical axis titles.
    """
    rr = _rerun()
    omega, poincare, status = np.asarray(omega, float), np.asarray(poincare, float), np.asarray(status)
    n = len(omega)
    if poincare.ndim != 3 or poincare.shape[::2] != (n, 4) or status.shape != (n,):
        raise VibroError(
            f"bifurcation: expected omega (n,), poincare (n, k, 4), status (n,); got {omega.shape}, "
            f"{poincare.shape}, {status.shape}"
        )
    good = status == "ok"
    w = np.repeat(omega[good], poincare.shape[1])
    x2 = poincare[good, :, 2].ravel()
    finite = np.isfinite(x2)
    w, x2 = w[finite], x2[finite]
    frame = _Frame.around(omega, x2 if len(x2) else np.zeros(1))
    frame.log(rec, f"/{prefix}/frame", x_title=titles[0], y_title=titles[1])
    rec.log(
        f"/{prefix}/points",
        rr.Points2D(frame.map(w, x2), radii=rr.Radius.ui_points(1.5), colors=RUN_COLORS[0]),
        static=True,
    )
    if not good.all():
        lower = np.full((~good).sum(), frame.y[0])
        rec.log(
            f"/{prefix}/failed",
            rr.Points2D(frame.map(omega[~good], lower), radii=rr.Radius.ui_points(3.0), colors=FAILED),
            static=True,
        )


def write_runs(runs: Mapping[str, RunResult], path: Path | str | None, *, spawn: bool = False) -> None:
    """Write the runs (prefix -> result) with their default layout to the .rrd ``path`` and/or a viewer."""
    rec = open_recording(path, spawn=spawn)
    send_blueprint(rec, runs=runs)
    log_runs(rec, runs)
    close_recording(rec)


def write_bifurcation(
    path: Path | str | None,
    omega: np.ndarray,
    poincare: np.ndarray,
    status: np.ndarray,
    *,
    prefix: str = "sweep",
    titles: tuple[str, str] = ("omega (rad/s)", "x2 (m)"),
    spawn: bool = False,
) -> None:
    """Write one bifurcation diagram (see ``log_bifurcation``) to the .rrd ``path`` and/or a viewer."""
    rec = open_recording(path, spawn=spawn)
    send_blueprint(rec, bifurcations=[prefix])
    log_bifurcation(rec, omega, poincare, status, prefix=prefix, titles=titles)
    close_recording(rec)


def log_map(
    rec: rr.RecordingStream, grid: MapGrid, *, prefix: str = "map", figure: Path | str | None = None
) -> None:
    """Log a 2-D sweep's map under ``/{prefix}`` (static; entities in the module docstring).

    grid: ``vibro.plots.maps.map_grid(result)``; figure: the PNG of ``plot_map``, if written.
    """
    rr = _rerun()
    p = f"/{prefix}"
    if figure is not None:
        rec.log(f"{p}/figure", rr.EncodedImage(path=figure), static=True)
    top_down = slice(None, None, -1)  # image rows run downwards
    rec.log(f"{p}/lle", rr.Image(_rgb8(grid.lle_rgb())[top_down]), static=True)
    k = len(grid.names)
    named = [(name, tuple(int(v) for v in _rgb8(c))) for name, c in zip(grid.names, grid.colors, strict=True)]
    classes = [rr.AnnotationInfo(id=i, label=name, color=c) for i, (name, c) in enumerate(named)]
    classes += [
        rr.AnnotationInfo(id=k + i, label=f"{name} (uncertain)", color=_lighter(c, amount=0.6))
        for i, (name, c) in enumerate(named)
    ]
    rec.log(f"{p}/labels", rr.AnnotationContext(classes), static=True)
    ids = (grid.index + k * grid.uncertain).astype(np.uint16)
    rec.log(f"{p}/labels", rr.SegmentationImage(ids[top_down]), static=True)
    rec.log(f"{p}/legend", rr.TextDocument(_map_legend(grid), media_type=rr.MediaType.MARKDOWN), static=True)
    dims = (grid.param, "omega")
    tensors = {
        "lle": (grid.lle, dims),
        "period": (grid.period, dims),
        "label_index": (grid.index, dims),
        "uncertain": (grid.uncertain.astype(np.uint8), dims),
        "omega": (grid.omega, ("omega",)),
        grid.param: (grid.values, (grid.param,)),
    }
    for name, (data, names) in tensors.items():
        rec.log(f"{p}/grid/{name}", rr.Tensor(data, dim_names=names), static=True)


def write_map(
    path: Path | str | None,
    grid: MapGrid,
    *,
    prefix: str = "map",
    figure: Path | str | None = None,
    spawn: bool = False,
) -> None:
    """Write one map (see ``log_map``) to the .rrd ``path`` and/or a viewer."""
    rec = open_recording(path, spawn=spawn)
    send_blueprint(rec, maps=[prefix])
    log_map(rec, grid, prefix=prefix, figure=figure)
    close_recording(rec)


def write_basins(
    path: Path | str,
    labels: np.ndarray,
    classes: Sequence[tuple[str, tuple[float, float, float]]],
    *,
    legend: str,
    figure: Path | str | None = None,
    prefix: str = "basins",
) -> None:
    """Write a basin map to the .rrd ``path`` under ``/{prefix}`` (static): ``figure`` (the PNG of
    ``vibro.plots.basins.plot_basin_map``), ``labels`` (ny, nx) class ids (row 0 the lowest
    value of the second axis) as a segmentation image with the (name, RGB 0-1) ``classes``, and
    the markdown ``legend``; ``grid/labels`` as a tensor."""
    rr = _rerun()
    rec = open_recording(path)
    p = f"/{prefix}"
    if figure is not None:
        rec.log(f"{p}/figure", rr.EncodedImage(path=figure), static=True)
    info = [
        rr.AnnotationInfo(id=i, label=name, color=tuple(int(v) for v in _rgb8(c)))
        for i, (name, c) in enumerate(classes)
    ]
    rec.log(f"{p}/labels", rr.AnnotationContext(info), static=True)
    rec.log(f"{p}/labels", rr.SegmentationImage(labels[::-1].astype(np.uint16)), static=True)
    rec.log(f"{p}/legend", rr.TextDocument(legend, media_type=rr.MediaType.MARKDOWN), static=True)
    rec.log(f"{p}/grid/labels", rr.Tensor(labels, dim_names=("row", "column")), static=True)
    close_recording(rec)


def _map_legend(grid: MapGrid) -> str:
    """Markdown: the map's title, its categories with their colours and counts, the uncertain rule."""
    from vibro.sweeps.classify import UNCERTAIN_RULE

    lines = [f"**{line}**  " for line in grid.title.splitlines()]
    lines += ["", "| id | category | colour | points |", "|---|---|---|---|"]
    for i, (name, color, count) in enumerate(zip(grid.names, grid.colors, grid.counts, strict=True)):
        lines.append(f"| {i} | {name} | #{bytes(_rgb8(color)).hex()} | {count} |")
    lines += [
        "",
        f"Uncertain ({int(grid.uncertain.sum())} points, class id + {len(grid.names)}, paler): "
        f"{UNCERTAIN_RULE}.",
        "",
        f"Tensors under grid/: ({grid.param}, omega) = {grid.lle.shape}, both increasing; "
        "the images have the largest value on top.",
    ]
    return "\n".join(lines)


def _rgb8(rgb: np.ndarray) -> np.ndarray:
    """Colours in 0-1 (..., 3) as uint8."""
    return np.round(np.asarray(rgb) * 255).astype(np.uint8)


def replay_indices(t: np.ndarray, force: np.ndarray, *, rate: float = REPLAY_RATE) -> np.ndarray:
    """(m,) indices of samples t (S,) to log: every 1/rate s, the last, and all within one of a contact."""
    n = len(t)
    if n < 2:
        return np.arange(n)
    stride = max(1, round(1.0 / (rate * float(np.median(np.diff(t))))))
    keep = np.zeros(n, dtype=bool)
    keep[::stride] = True
    keep[-1] = True
    contact = np.asarray(force) > 0
    keep |= contact
    keep[1:] |= contact[:-1]
    keep[:-1] |= contact[1:]
    return np.flatnonzero(keep)


def _log_run(
    rec: rr.RecordingStream,
    rr: Any,
    result: RunResult,
    frame: _Frame,
    *,
    prefix: str,
    color: tuple,
    first: bool,
) -> None:
    p, label = f"/{prefix}", _label(result)
    idx = replay_indices(result.t, result.force)
    t, s, f = result.t[idx], result.trajectory[idx], result.force[idx]
    times = [rr.TimeColumn(TIMELINE, duration=t)]
    start, peak_t, peak = _impacts(result.t, result.force)
    system = result.config.make_system()
    k = system.plotted  # the section plane (q_k, q_k')
    scene = scene_geometry(system)
    at_start = result.trajectory[np.searchsorted(result.t, start), 0::2]
    _log_scene(rec, rr, f"{p}/scene", times, scene, s[:, 0::2], start, scene.contact_points(at_start))

    # time series
    width = 4.0 if first else 1.5  # the first run drawn wider, so that overlaid equal curves both show
    for j, title in enumerate(_state_labels(result)):
        path = f"{p}/series/{_entity(title)}"
        _series(rec, rr, path, times, s[:, j], name=f"{label} {title}", color=color, width=width)
    # the peak of each impact survives when the plot has fewer pixels than samples
    _series(
        rec, rr, f"{p}/series/force", times, f, name=f"{label} force", color=color, width=width, policy="max"
    )
    if len(start):
        rec.log(
            f"{p}/impacts",
            rr.SeriesPoints(colors=color, names=f"{label} impact peak", markers="circle", marker_sizes=4.0),
            static=True,
        )
        rr.send_columns(
            f"{p}/impacts",
            indexes=[rr.TimeColumn(TIMELINE, duration=peak_t)],
            columns=rr.Scalars.columns(scalars=peak),
            recording=rec,
        )

    # section view: the attractor (static) and the section points as they accumulate
    rec.log(
        f"{p}/poincare/attractor",
        rr.LineStrips2D(
            [frame.map(s[:, k], s[:, k + 1])],
            radii=rr.Radius.ui_points(0.5),
            colors=(*color, 60),
        ),
        static=True,
    )
    n = len(result.section_t)
    rr.send_columns(
        f"{p}/poincare/points",
        indexes=[rr.TimeColumn(TIMELINE, duration=result.section_t)],
        columns=rr.Points2D.columns(
            positions=frame.map(result.poincare[:, k], result.poincare[:, k + 1]),
            # lighter than the attractor, the first run's larger: equal points show as a ring and a dot
            colors=np.tile(_lighter(color), (n, 1)),
            radii=np.full(n, rr.Radius.ui_points(6.0 if first else 3.5)),
        ),
        recording=rec,
    )


def _log_scene(
    rec: rr.RecordingStream,
    rr: Any,
    path: str,
    times: list,
    scene: Scene,
    q: np.ndarray,
    impacts: np.ndarray,
    contacts: np.ndarray,
) -> None:
    """The scene under ``path``: q (m, N) coordinates, m, at the logged times; impacts (k,) start
    times, s, with their contact points (k, 3), m."""
    rec.log(path, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    solid = rr.components.FillMode.Solid
    for shape in scene.shapes:  # static geometry, in its mass's frame
        kind = rr.Ellipsoids3D if shape.sphere else rr.Boxes3D
        label = {"labels": shape.path} if shape.path in scene.coordinates else {}
        rec.log(
            f"{path}/{shape.path}",
            kind(
                centers=[shape.center], half_sizes=[shape.half], colors=shape.rgba, fill_mode=solid, **label
            ),
            static=True,
        )
    poses = scene.translations(q)
    for i, name in enumerate(scene.coordinates):  # the masses' poses
        rr.send_columns(
            f"{path}/{name}",
            indexes=times,
            columns=rr.Transform3D.columns(translation=poses[:, i]),
            recording=rec,
        )
    along = int(np.argmax(scene.axis))
    for spring in scene.springs:  # a unit zig-zag along the axis, stretched between its ends
        start, stop = (scene.world(mass, point, q) for mass, point in spring.ends)
        scale = np.ones_like(start)
        scale[:, along] = (stop - start) @ scene.axis
        strip = _zigzag(scene.axis, scene.lateral, amplitude=ZIGZAG * scene.unit)
        rec.log(
            f"{path}/springs/{spring.name}",
            rr.LineStrips3D([strip], radii=rr.Radius.ui_points(1.5), colors=SPRING),
            static=True,
        )
        rr.send_columns(
            f"{path}/springs/{spring.name}",
            indexes=times,
            columns=rr.Transform3D.columns(translation=start, scale=scale),
            recording=rec,
        )
    if len(impacts):
        # the marker appears when an impact begins and goes FLASH_TIME s later (or at the next impact)
        hold = np.minimum(FLASH_TIME, np.diff(impacts, append=np.inf) / 2)
        radius = FLASH_RADIUS * scene.unit
        rec.log(f"{path}/contact", rr.Points3D.from_fields(radii=radius, colors=FLASH), static=True)
        rr.send_columns(
            f"{path}/contact",
            indexes=[rr.TimeColumn(TIMELINE, duration=np.column_stack([impacts, impacts + hold]).ravel())],
            columns=rr.Points3D.columns(positions=contacts).partition(np.tile([1, 0], len(impacts))),
            recording=rec,
        )


def _series(
    rec: rr.RecordingStream,
    rr: Any,
    path: str,
    times: list,
    values: np.ndarray,
    *,
    name: str,
    color: tuple,
    width: float,
    policy: str = "average",
) -> None:
    style = rr.SeriesLines(colors=color, names=name, widths=width, aggregation_policy=policy)
    rec.log(path, style, static=True)
    rr.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=values), recording=rec)


def _impacts(t: np.ndarray, force: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Impacts in samples t (S,), force (S,): (m,) first contact sample time, peak time, peak force N."""
    contact = np.concatenate([[False], np.asarray(force) > 0, [False]])
    edges = np.flatnonzero(np.diff(contact.astype(np.int8)))
    begin, end = edges[::2], edges[1::2]  # contact on samples begin..end-1
    at_peak = np.array([b + int(np.argmax(force[b:e])) for b, e in zip(begin, end, strict=True)], dtype=int)
    return t[begin], t[at_peak], np.asarray(force)[at_peak]


def _lighter(color: tuple, *, amount: float = 0.4) -> tuple[int, int, int]:
    """``color`` (r, g, b) mixed with white."""
    return tuple(round(c + amount * (255 - c)) for c in color)


def _zigzag(axis: np.ndarray, lateral: np.ndarray, *, turns: int = 8, amplitude: float) -> np.ndarray:
    """(2 turns + 3, 3) a spring from 0 to ``axis`` (3,): straight ends, a zig-zag along ``lateral``
    (3,) of ``amplitude`` m between."""
    along = np.concatenate([[0.0], np.linspace(0.15, 0.85, 2 * turns + 1), [1.0]])
    across = amplitude * np.where(np.arange(2 * turns + 3) % 2, -1.0, 1.0)
    across[[0, 1, -2, -1]] = 0.0
    return np.outer(along, axis) + np.outer(across, lateral)


@dataclass(frozen=True)
class Shape:
    """A drawn geom: a box, or a sphere (``half`` (3,) its radius thrice), m, centred at ``center``
    (3,) in its mass's frame, or in the world when ``mass`` (the coordinate index) is None.
    path: its entity under the scene; rgba: (4,) uint8."""

    path: str
    mass: int | None
    sphere: bool
    center: np.ndarray
    half: np.ndarray
    rgba: np.ndarray


@dataclass(frozen=True)
class Spring:
    """A spring drawn between its two ``ends``: (mass index or None, point (3,) m in that mass's
    frame, or in the world for None)."""

    name: str
    ends: tuple[tuple[int | None, np.ndarray], tuple[int | None, np.ndarray]]


@dataclass(frozen=True)
class Scene:
    """A system's 3D scene, from its MuJoCo model at q = 0 (``scene_geometry``); m, z up.

    coordinates: the N masses, each an entity posed at origins[i] (N, 3) + q_i axis (3,);
    lateral: (3,) the in-view direction across the axis, along which the springs zig-zag;
    contacts: per stop, (mass index or None, point (3,) m) where it touches; stop k is engaged
    when links[k] @ q > gaps[k] (links (K, N), gaps (K,) m); unit: the length unit u, m.
    """

    coordinates: tuple[str, ...]
    axis: np.ndarray
    lateral: np.ndarray
    origins: np.ndarray
    shapes: tuple[Shape, ...]
    springs: tuple[Spring, ...]
    contacts: tuple[tuple[int | None, np.ndarray], ...]
    links: np.ndarray
    gaps: np.ndarray
    unit: float

    def translations(self, q: np.ndarray) -> np.ndarray:
        """(m, N, 3) the masses' positions for coordinates q (m, N), m."""
        return self.origins + np.asarray(q)[..., None] * self.axis

    def world(self, mass: int | None, point: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(m, 3) a point of ``mass``'s frame (of the world for None) in the world, for q (m, N)."""
        if mass is None:
            return np.tile(point, (len(q), 1))
        return self.translations(q)[:, mass] + point

    def contact_points(self, q: np.ndarray) -> np.ndarray:
        """(k, 3) the contact point of the most engaged stop at each q (k, N), m."""
        if not len(self.contacts):
            return np.zeros((len(q), 3))
        k = np.argmax(np.asarray(q) @ self.links.T - self.gaps, axis=1)
        points = [self.world(*self.contacts[j], q[i : i + 1])[0] for i, j in enumerate(k)]
        return np.array(points).reshape(-1, 3)

    def bounds(self) -> np.ndarray:
        """(2, 3) the lower and upper corners of the geometry at q = 0, m."""
        q = np.zeros((1, len(self.coordinates)))
        centers = np.array([self.world(s.mass, s.center, q)[0] for s in self.shapes])
        halves = np.array([s.half for s in self.shapes])
        return np.array([(centers - halves).min(axis=0), (centers + halves).max(axis=0)])

    def eye(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The 3D view's eye position and look target, m: from -y and a little above, at the
        nearest distance from which every corner of ``bounds`` is inside EYE_TAN."""
        lo, hi = self.bounds()
        target = (lo + hi) / 2
        back = np.array([0.0, -1.0, 0.25]) / math.hypot(1.0, 0.25)  # from the target to the eye
        right, up = np.array([1.0, 0.0, 0.0]), np.cross(back, [-1.0, 0.0, 0.0])
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(3, -1).T - target
        reach = np.abs(corners @ np.column_stack([right, up])) / EYE_TAN
        distance = float(np.max(corners @ back + reach.max(axis=1)))
        return tuple(map(float, target + distance * back)), tuple(map(float, target))


def scene_geometry(system: Any) -> Scene:
    """The scene of an ``ImpactOscillator`` from its MuJoCo model (``vibro.engines.mujoco.mjcf``) at q = 0.

    Shapes: each mass's box (the mass entity itself), the stops' geoms (on their mass; a wall's
    plane as a thin static box behind it) and a static anchor per spring to ground or base.
    Springs: joint stiffness from the anchor to the mass, tendon stiffness between two masses;
    one that would cross another mass is drawn beside the chain.
    """
    import dataclasses

    import mujoco

    from vibro.engines.mujoco.mjcf import length_unit
    from vibro.engines.mujoco.options import ModelOptions

    system = dataclasses.replace(system, obstacle_force="offset")  # the model's only stop law
    model = build_model(system, ModelOptions())
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    u, coordinates = length_unit(system), system.coordinates
    axis = np.array((1.0, 0.0, 0.0) if system.description.axis == "x" else (0.0, 0.0, 1.0))
    lateral = np.array((0.0, 0.0, 1.0) if system.description.axis == "x" else (1.0, 0.0, 0.0))
    mass_of = {model.body(c).id: i for i, c in enumerate(coordinates)}
    origins = data.xpos[[model.body(c).id for c in coordinates]].copy()
    shapes, springs = [], []
    for g in range(model.ngeom):
        name, mass = model.geom(g).name, mass_of.get(int(model.geom_bodyid[g]))
        center = data.geom_xpos[g] - (origins[mass] if mass is not None else 0.0)
        rotation = np.abs(data.geom_xmat[g].reshape(3, 3))  # the drawn boxes are axis-aligned
        size, kind = model.geom_size[g], mujoco.mjtGeom(int(model.geom_type[g]))
        if kind == mujoco.mjtGeom.mjGEOM_PLANE:  # drawn behind its plane, the normal's other side
            center = center - WALL_HALF * u * data.geom_xmat[g].reshape(3, 3)[:, 2]
            size = np.array([size[0], size[1], WALL_HALF * u])
        elif kind not in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_SPHERE):
            continue
        sphere = kind == mujoco.mjtGeom.mjGEOM_SPHERE
        half = np.full(3, size[0]) if sphere else rotation @ size
        path = name if mass is None or name == coordinates[mass] else f"{coordinates[mass]}/{name}"
        shapes.append(Shape(path, mass, sphere, center, half, _rgb8(model.geom_rgba[g])))
    along = {s.path: s.half @ axis for s in shapes}
    half = np.array([along[c] for c in coordinates])  # (N,) the boxes' half sizes along the axis
    order = np.argsort(origins @ axis)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))

    def lane(adjacent: bool, *masses: int) -> np.ndarray:  # beside the chain if it would cross a mass
        return np.zeros(3) if adjacent else -0.6 * half[list(masses)].min() * lateral

    for j in np.flatnonzero(model.jnt_stiffness > 0):
        i = mass_of[int(model.jnt_bodyid[j])]
        face = -half[i] * axis + lane(rank[i] == 0, i)
        anchor = origins[i] + face - SPRING_LENGTH * u * axis
        springs.append(Spring(f"{coordinates[i]}_ground", ((None, anchor), (i, face))))
        extent = np.full(3, (2.0 if rank[i] == 0 else 0.3) * half[i])
        extent[int(np.argmax(axis))] = ANCHOR_HALF * u
        center = anchor - ANCHOR_HALF * u * axis
        shapes.append(Shape(f"ground/{coordinates[i]}", None, False, center, extent, np.array(STEEL)))
    for t in np.flatnonzero(model.tendon_stiffness > 0):
        adr, num = model.tendon_adr[t], model.tendon_num[t]
        joints = model.wrap_objid[adr : adr + num]
        if num != 2 or np.any(model.wrap_type[adr : adr + num] != mujoco.mjtWrap.mjWRAP_JOINT):
            continue
        a, b = sorted((mass_of[int(model.jnt_bodyid[j])] for j in joints), key=lambda i: rank[i])
        side = lane(rank[b] - rank[a] == 1, a, b)
        ends = ((a, half[a] * axis + side), (b, -half[b] * axis + side))
        springs.append(Spring(model.tendon(t).name, ends))
    contacts = []
    for stop in system.stops:
        if stop.single is not None:  # the wall's plane, on the mass's line
            contacts.append((None, data.geom_xpos[model.geom(f"{stop.name}_wall").id].copy()))
        else:  # the bumper's surface towards the pad
            bumper, pad = (model.geom(f"{stop.name}_{part}").id for part in ("bumper", "pad"))
            mass = mass_of[int(model.geom_bodyid[bumper])]
            toward = np.sign((data.geom_xpos[pad] - data.geom_xpos[bumper]) @ axis) * axis
            point = data.geom_xpos[bumper] + model.geom_size[bumper, 0] * toward - origins[mass]
            contacts.append((mass, point))
    links = np.array([stop.link.positions(len(coordinates)) for stop in system.stops]).reshape(
        -1, len(coordinates)
    )
    gaps = np.array([stop.gap for stop in system.stops])
    return Scene(
        coordinates, axis, lateral, origins, tuple(shapes), tuple(springs), tuple(contacts), links, gaps, u
    )


@dataclass(frozen=True)
class _Frame:
    """A 2D plot frame: data x in [x0, x1], y in [y0, y1] drawn in [0, FRAME_WIDTH] x [0, 1], y up."""

    x: tuple[float, float]
    y: tuple[float, float]

    @classmethod
    def around(cls, x: np.ndarray, y: np.ndarray, *, pad: float = 0.06) -> _Frame:
        """The frame around the data x (m,), y (m,), with a margin of ``pad`` of the span."""
        return cls(_padded(x, pad), _padded(y, pad))

    def map(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(m, 2) view positions of data x (m,), y (m,)."""
        u = (np.asarray(x) - self.x[0]) / (self.x[1] - self.x[0]) * FRAME_WIDTH
        v = (self.y[1] - np.asarray(y)) / (self.y[1] - self.y[0])  # the 2D view's y points down
        return np.column_stack([u, v])

    def log(self, rec: rr.RecordingStream, path: str, *, x_title: str, y_title: str) -> None:
        """The frame's box, grid, tick labels and axis titles under ``path`` (static)."""
        rr = _rerun()
        W = FRAME_WIDTH
        xt, yt = _ticks(*self.x), _ticks(*self.y)
        ux = self.map(xt, np.full_like(xt, self.y[0]))[:, 0]
        vy = self.map(np.full_like(yt, self.x[0]), yt)[:, 1]
        grid = [[(u, 0), (u, 1)] for u in ux] + [[(0, v), (W, v)] for v in vy]
        rec.log(
            f"{path}/grid",
            rr.LineStrips2D(grid, radii=rr.Radius.ui_points(0.5), colors=(128, 128, 128, 70)),
            static=True,
        )
        box = [(0, 0), (W, 0), (W, 1), (0, 1), (0, 0)]
        rec.log(
            f"{path}/box",
            rr.LineStrips2D([box], radii=rr.Radius.ui_points(1.0), colors=(160, 160, 160)),
            static=True,
        )
        labels = [*(_tick_label(v, xt) for v in xt), *(_tick_label(v, yt) for v in yt), x_title, y_title]
        at = [*((u, 1.05) for u in ux), *((-0.09, v) for v in vy), (W / 2, 1.13), (-0.09, -0.07)]
        rec.log(
            f"{path}/labels",
            rr.Points2D(at, labels=labels, radii=0.0, colors=(200, 200, 200), show_labels=True),
            static=True,
        )


def _padded(values: np.ndarray, pad: float) -> tuple[float, float]:
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    span = hi - lo if hi > lo else max(abs(hi), 1e-3)
    return lo - pad * span, hi + pad * span


def _ticks(lo: float, hi: float, *, target: int = 5) -> np.ndarray:
    """Round tick values inside [lo, hi], about ``target`` of them (steps 1, 2 or 5 x 10^k)."""
    raw = (hi - lo) / target
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)
    first = math.ceil(lo / step)
    return np.arange(first, math.floor(hi / step) + 1) * step


def _tick_label(value: float, ticks: np.ndarray) -> str:
    step = ticks[1] - ticks[0] if len(ticks) > 1 else abs(value) or 1.0
    decimals = max(0, -math.floor(math.log10(step) + 1e-9))
    return f"{value:.{decimals}f}"


def _state_labels(result: RunResult) -> tuple[str, ...]:
    return result.config.make_system().state_labels


def _entity(label: str) -> str:
    return label.replace("'", "_dot")


def _label(result: RunResult) -> str:
    from vibro.engines.registry import ENGINE_KINDS

    c = result.config
    kind = ENGINE_KINDS[c.engine]
    return f"{kind.title} {c.model.obstacle if kind.mujoco_model else c.obstacle_force}"


def _viewer_executable() -> str | None:
    """The ``rerun`` script next to this Python (a venv that is not on PATH), else PATH's."""
    local = Path(sys.executable).with_name("rerun")
    return str(local) if local.exists() else shutil.which("rerun")


def _rerun() -> Any:
    try:
        import rerun
        import rerun.blueprint  # noqa: F401
    except ImportError:
        raise VibroError(
            "rrd: the rerun-sdk package is not installed: pip install 'rerun-sdk>=0.41'"
        ) from None
    return rerun
