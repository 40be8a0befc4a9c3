"""Maps of 2-D sweeps: the 2-D classification, the uncertain rule, the figure, ``vibro map`` and its .rrd."""

import dataclasses

import numpy as np
import pytest
import rerun as rr
from conftest import vibro_impact
from matplotlib.image import imread
from rerun.chunk import RrdReader

from vibro.cli.main import main
from vibro.dynamics.simulate import RunConfig
from vibro.plots.maps import cell_edges, map_grid, plot_map
from vibro.sweeps.classify import classify, uncertain
from vibro.sweeps.config import SweepConfig
from vibro.sweeps.result import SweepResult, load_sweep, save_sweep
from vibro.systems.registry import SYSTEM_FILES, load_system
from vibro.systems.scales import lle_tolerance

# a tiny real 2-D sweep: 3 obstacle positions x 6 omegas, short runs (seconds with the reference)
SWEEP = ["--engine", "reference", "--omega", "1:6:1", "--param", "B=0.02:0.03:0.005"]
SHORT = ["--transient", "20", "--periods", "16", "--lyapunov", "--threads", "1", "--quiet"]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """(path, result) of the tiny 2-D reference sweep."""
    path = tmp_path_factory.mktemp("map") / "sweep.npz"
    assert main(["sweep", *SWEEP, *SHORT, "--out", str(path)]) == 0
    return path, load_sweep(path)


def synthetic(period, lle, status=None, *, values=()) -> SweepResult:
    """A sweep result with the given (m, n) or (n,) period, LLE (1/s) and status; ok if not given."""
    period, lle = np.asarray(period), np.asarray(lle, dtype=float)
    g = period.shape
    config = SweepConfig(
        run=RunConfig(engine="reference"),
        omega=tuple(1.0 + np.arange(g[-1])),
        lyapunov=True,
        param="B" if values else None,
        values=tuple(values),
    )
    return SweepResult(
        config=config,
        poincare=np.full(g + (1, 4), np.nan),
        count=np.zeros(g, dtype=np.int64),
        lle=lle,
        status=np.full(g, "ok", dtype="<U8") if status is None else np.asarray(status, dtype="<U8"),
        message=np.full(g, "", dtype=object),
        period=period,
        dt=np.full(g, np.nan),
        sim_time=np.zeros(g),
        wall_time=0.0,
    )


def row(result: SweepResult, i: int) -> SweepResult:
    """Row i of a 2-D result as the 1-D sweep at its parameter value."""
    cfg = result.config
    run = dataclasses.replace(cfg.run, params=cfg.run.params.replace(**{cfg.param: float(cfg.values[i])}))
    arrays = {
        f.name: getattr(result, f.name)[i]
        for f in dataclasses.fields(result)
        if f.name not in ("config", "wall_time")
    }
    return dataclasses.replace(
        result, config=dataclasses.replace(cfg, run=run, param=None, values=()), **arrays
    )


def test_2d_classify_equals_the_rows_1d_classify(sweep):
    _, result = sweep
    labels = classify(result)
    assert labels.shape == (3, 6)
    assert len(np.unique(labels)) >= 3  # a grid worth mapping: periodic, chaotic, ...
    for i in range(3):
        one = classify(row(result, i))
        assert one.shape == (6,)
        np.testing.assert_array_equal(labels[i], one)


def test_uncertain_rule():
    t = lle_tolerance(vibro_impact())  # the chaos threshold of the synthetic sweeps' system
    period = [1, 2, 0, 0, 0, 0, 0, 0, 0, 3]
    lle = [-1.0, -0.5, 5 * t, 2.5 * t, 2 * t, 1.5 * t, 0.0, -0.5, np.nan, 0.5]
    status = ["ok"] * 9 + ["diverged"]
    expected_labels = [
        "period-1",
        "period-2",
        "chaotic",
        "chaotic",  # within t of the threshold t ...
        "chaotic",
        "chaotic",
        "quasi-periodic",
        "periodic-slow",
        "aperiodic",  # no period, no LLE
        "failed",
    ]
    expected = [False, False, False, False, True, True, True, True, True, False]
    one = synthetic(period, lle, status)
    np.testing.assert_array_equal(classify(one), expected_labels)
    np.testing.assert_array_equal(uncertain(one), expected)
    # any grid shape: the same rule per point
    two = synthetic(
        np.reshape(period, (2, 5)), np.reshape(lle, (2, 5)), np.reshape(status, (2, 5)), values=(1, 2)
    )
    np.testing.assert_array_equal(uncertain(two), np.reshape(expected, (2, 5)))


def test_plot_map_writes_a_png(sweep, tmp_path):
    _, result = sweep
    path = plot_map(tmp_path / "map.png", result)
    assert path == tmp_path / "map.png"
    image = imread(path)
    assert image.shape[1] > 1.5 * image.shape[0] > 600  # two panels side by side
    grid = map_grid(result)
    assert grid.param_title == "B (m)" and grid.index.shape == grid.lle.shape == (3, 6)
    assert grid.counts.sum() == 18
    np.testing.assert_array_equal(grid.uncertain, uncertain(result))
    for text in ("reference (exact, offset force)", "transient <= 20 s", "16 section points kept"):
        assert text in grid.title


def test_map_categories_group_high_periods_and_sort_the_axes():
    period = np.array([[1, 2, 3, 4, 5], [6, 7, 8, 9, 0]])
    lle = np.where(period > 0, -0.5, np.nan)
    status = np.full(period.shape, "ok", dtype="<U8")
    status[1, 4] = "pending"
    result = synthetic(period, lle, status, values=(0.03, 0.02))  # values decreasing: the map sorts them
    grid = map_grid(result)
    assert grid.names == tuple(f"period {k}" for k in range(1, 7)) + ("period >= 7", "not computed")
    assert len(set(grid.colors)) == len(grid.names)
    np.testing.assert_array_equal(grid.values, [0.02, 0.03])
    np.testing.assert_array_equal(grid.index, [[5, 6, 6, 6, 7], [0, 1, 2, 3, 4]])


def test_cell_edges():
    np.testing.assert_allclose(cell_edges(np.array([1.0, 2.0, 4.0])), [0.5, 1.5, 3.0, 5.0])
    np.testing.assert_allclose(cell_edges(np.array([0.02])), [0.019, 0.021])


def test_every_parameter_has_a_unit():
    for name in SYSTEM_FILES:
        description = load_system(name)
        for parameter in description.parameters.names:
            # stiffness_factor (c3 / c1) is dimensionless: it only enters an expression
            assert description.unit(parameter) or parameter == "stiffness_factor", (name, parameter)
    assert load_system("vibro-impact").unit("B") == "m"


def test_map_command_writes_the_figure_and_the_rrd(sweep, tmp_path, capsys):
    rr.set_strict_mode(True)  # a rerun logging mistake raises instead of warning
    path, result = sweep
    png, rrd = tmp_path / "map.png", tmp_path / "map.rrd"
    assert main(["map", str(path), "--figure", str(png), "--rrd", str(rrd)]) == 0
    assert capsys.readouterr().out.split() == [str(png), str(rrd)]
    assert png.stat().st_size > 10_000 and rrd.stat().st_size > 0
    reader = RrdReader(rrd)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    chunks = [c for c in reader.stream().to_chunks() if c.is_static]
    columns = {
        (c.entity_path, name): c.to_record_batch().column(name)
        for c in chunks
        for name in c.to_record_batch().schema.names
    }
    for entity, component in [
        ("/map/figure", "EncodedImage:blob"),
        ("/map/lle", "Image:buffer"),
        ("/map/labels", "SegmentationImage:buffer"),
        ("/map/labels", "AnnotationContext:context"),
        ("/map/legend", "TextDocument:text"),
    ]:
        assert (entity, component) in columns
    grid = map_grid(result)

    def tensor(name):
        data = columns[(f"/map/grid/{name}", "Tensor:data")].to_pylist()[0][0]
        return np.reshape(data["buffer"], data["shape"]), data["names"]

    lle, names = tensor("lle")
    assert names == ["B", "omega"]
    np.testing.assert_array_equal(lle, grid.lle)
    np.testing.assert_array_equal(tensor("label_index")[0], grid.index)
    np.testing.assert_array_equal(tensor("period")[0], result.period)
    np.testing.assert_array_equal(tensor("uncertain")[0], grid.uncertain)
    np.testing.assert_array_equal(tensor("omega")[0], result.omega)
    np.testing.assert_array_equal(tensor("B")[0], result.values)
    legend = columns[("/map/legend", "TextDocument:text")].to_pylist()[0][0]
    assert all(name in legend for name in grid.names) and "uncertain" in legend.lower()


@pytest.mark.parametrize(
    "case, message",
    [
        ("1-D", "map: {path} is a 1-D sweep; run vibro sweep with --param NAME=START:STOP:STEP"),
        ("missing", "map: no sweep file '{path}'"),
        ("corrupt", "sweep file '{path}': corrupt or not a vibro file"),
        ("format", "figure: '{out}' must end in .png, .pdf, .svg"),
    ],
    ids=["1-D", "missing", "corrupt", "format"],
)
def test_map_errors_are_one_line(case, message, sweep, tmp_path, capsys):
    path, out = tmp_path / "sweep.npz", tmp_path / ("map.txt" if case == "format" else "map.png")
    if case == "1-D":
        save_sweep(synthetic([1, 0], [-0.5, 0.3]), path)
    elif case == "corrupt":
        path.write_bytes(b"not a sweep")
    elif case == "format":
        path = sweep[0]
    code = main(["map", str(path), "--figure", str(out)])
    stdout, err = capsys.readouterr()
    assert code == 2 and stdout == "" and not out.exists()
    assert err.count("\n") == 1 and err.startswith("vibro: error: ") and "Traceback" not in err
    assert message.format(path=path, out=out) in err


def test_the_example_map_is_written_and_its_sweep_reused(tmp_path):
    from vibro.studies.figures import example_map, map_sweep

    png = example_map(tmp_path, engine="reference", quick=True, progress=False)
    assert png.name == "map_reference.png" and imread(png).shape[1] > 1000
    saved = load_sweep(tmp_path / "sweep_map_reference.npz")
    assert saved.config == map_sweep("reference", quick=True) and saved.ok.all()
    assert saved.status.shape == (3, 6)
    stamp = (tmp_path / "sweep_map_reference.npz").stat().st_mtime_ns
    example_map(tmp_path, engine="reference", quick=True, progress=False)
    assert (tmp_path / "sweep_map_reference.npz").stat().st_mtime_ns == stamp  # reused, not rerun
