import numpy as np
import pytest

from vibro.params import VibroImpactParams


@pytest.fixture
def paper() -> VibroImpactParams:
    return VibroImpactParams()


def free_generator(p: VibroImpactParams) -> np.ndarray:
    """4 x 4 state matrix of the impact-free system, state (x1, x1', x2, x2')."""
    return np.array(
        [
            [0, 1, 0, 0],
            [-(p.c1 + p.c2) / p.m1, -(p.b1 + p.b2) / p.m1, p.c2 / p.m1, p.b2 / p.m1],
            [0, 0, 0, 1],
            [p.c2 / p.m2, p.b2 / p.m2, -p.c2 / p.m2, -p.b2 / p.m2],
        ]
    )


def steady_state(p: VibroImpactParams, omega: float, t: np.ndarray) -> np.ndarray:
    """Analytic steady state (len(t), 4) of the impact-free system under a sin(wt)."""
    M = np.diag([p.m1, p.m2])
    K = np.array([[p.c1 + p.c2, -p.c2], [-p.c2, p.c2]])
    C = np.array([[p.b1 + p.b2, -p.b2], [-p.b2, p.b2]])
    X = np.linalg.solve(K - omega**2 * M + 1j * omega * C, [p.a1, p.a2])  # x = Im(X e^{iwt})
    e = np.exp(1j * omega * np.asarray(t))[:, None]
    x, v = (X * e).imag, (1j * omega * X * e).imag
    return np.stack([x[:, 0], v[:, 0], x[:, 1], v[:, 1]], axis=1)
