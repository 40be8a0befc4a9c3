"""The examples/ scripts run, each at a small size."""

import runpy
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run_example(name: str, argv: list[str]):
    return runpy.run_path(str(EXAMPLES / f"{name}.py"))["main"](argv)


def test_paper_fig2(tmp_path):
    fig = run_example("paper_fig2", ["--step", "0.5", "--figure", str(tmp_path / "fig2.png")])
    assert (tmp_path / "fig2.png").stat().st_size > 0 and len(fig.axes) == 2


def test_own_system(tmp_path):
    result = run_example(
        "own_system", ["--step", "5", "--forces", "10,30", "--figure", str(tmp_path / "m.png")]
    )
    assert result.status.shape == (2, 6) and (result.status == "ok").all()
    assert (tmp_path / "m.png").exists()


def test_continuation():
    result = run_example("continuation", ["--range", "3.6:3.7"])
    assert result.branches and np.isfinite(result.branches[0].multipliers).all()


@pytest.mark.parametrize("omega", ["6.0"])
def test_basin_map(tmp_path, omega):
    result = run_example(
        "basin_map", ["--omega", omega, "--step", "0.02", "--figure", str(tmp_path / "b.png")]
    )
    assert (result.status == "ok").all() and (tmp_path / "b.png").exists()
