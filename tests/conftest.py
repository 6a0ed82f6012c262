import os

import numpy as np
import pytest

# Tests run headless: SDL's dummy video driver gives render_mode='human' a window that no one sees.
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

from quadform_env.physics import QuadrotorParams


def random_states(rng: np.random.Generator, n: int, params: QuadrotorParams = QuadrotorParams()) -> np.ndarray:
    """Random states: angles up to ±0.6 rad, rates up to ±1.5 rad/s, ζ in [0.5, 1.5] M g."""
    x = np.zeros((n, 14))
    x[:, 0:3] = rng.uniform(-5.0, 5.0, (n, 3))
    x[:, 3:6] = rng.uniform(-2.0, 2.0, (n, 3))
    x[:, 6] = rng.uniform(0.5, 1.5, n) * params.hover_thrust
    x[:, 7] = rng.uniform(-5.0, 5.0, n)
    x[:, 8:11] = rng.uniform(-0.6, 0.6, (n, 3))
    x[:, 11:14] = rng.uniform(-1.5, 1.5, (n, 3))
    return x


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
