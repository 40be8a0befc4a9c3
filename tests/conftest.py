import numpy as np
import pyarrow as pa
import pytest

from vibro.systems.description import Parameters
from vibro.systems.oscillator import ImpactOscillator
from vibro.systems.registry import load_system


@pytest.fixture
def paper() -> Parameters:
    """The seed oscillator's parameters, from its shipped system file."""
    return load_system("vibro-impact").parameters


def vibro_impact_params(**changes: float) -> Parameters:
    """The seed oscillator's parameters with ``changes``."""
    return load_system("vibro-impact").parameters.replace(**changes)


def vibro_impact(params: Parameters | None = None, obstacle_force: str = "offset") -> ImpactOscillator:
    """The seed's oscillator with ``params`` (its file's defaults when None)."""
    return ImpactOscillator(load_system("vibro-impact"), params, obstacle_force)


def quarter_car(params: Parameters | None = None) -> ImpactOscillator:
    """The quarter car with ``params`` (its file's defaults when None)."""
    return ImpactOscillator(load_system("quarter-car"), params)


def quarter_car_params(**changes: float) -> Parameters:
    """The quarter car's parameters with ``changes``."""
    return load_system("quarter-car").parameters.replace(**changes)


def free_generator(p: Parameters) -> np.ndarray:
    """4 x 4 state matrix of the impact-free system, state (x1, x1', x2, x2')."""
    return np.array(
        [
            [0, 1, 0, 0],
            [
                -(p["c1"] + p["c2"]) / p["m1"],
                -(p["b1"] + p["b2"]) / p["m1"],
                p["c2"] / p["m1"],
                p["b2"] / p["m1"],
            ],
            [0, 0, 0, 1],
            [p["c2"] / p["m2"], p["b2"] / p["m2"], -p["c2"] / p["m2"], -p["b2"] / p["m2"]],
        ]
    )


def steady_state(p: Parameters, omega: float, t: np.ndarray) -> np.ndarray:
    """Analytic steady state (len(t), 4) of the impact-free system under a sin(wt)."""
    M = np.diag([p["m1"], p["m2"]])
    K = np.array([[p["c1"] + p["c2"], -p["c2"]], [-p["c2"], p["c2"]]])
    C = np.array([[p["b1"] + p["b2"], -p["b2"]], [-p["b2"], p["b2"]]])
    X = np.linalg.solve(K - omega**2 * M + 1j * omega * C, [p["a1"], p["a2"]])  # x = Im(X e^{iwt})
    e = np.exp(1j * omega * np.asarray(t))[:, None]
    x, v = (X * e).imag, (1j * omega * X * e).imag
    return np.stack([x[:, 0], v[:, 0], x[:, 1], v[:, 1]], axis=1)


def temporal(chunks, path: str, component: str) -> tuple[np.ndarray, list]:
    """(rows,) sim_time in s and the rows of ``component`` logged on ``path``, in time order."""
    t, rows = [], []
    for chunk in chunks:
        if chunk.entity_path == path and not chunk.is_static:
            batch = chunk.to_record_batch()
            if component in batch.schema.names:
                t.append(batch.column("sim_time").cast(pa.int64()).to_numpy() / 1e9)
                rows += batch.column(component).to_pylist()
    t = np.concatenate(t)
    order = np.argsort(t, kind="stable")
    return t[order], [rows[i] for i in order]
