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


def largest_frozen_box_radius(box, topology, dt: float, samples: int, seed: int) -> float:
    """The largest spectral radius of the sampled-data position loop over ``samples`` random
    frozen gain factors in ``box`` (log-uniform per gain) and every eigenvalue of the topology:
    < 1 means all of them are stable, an independent check of the gain-box certificate."""
    from quadform_env.control.certificate import _closed_loop, consensus_spectrum
    from quadform_env.control.gains import FollowerGains

    box = np.array(box)
    spectrum = consensus_spectrum(topology).real
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(samples):
        f = np.exp(rng.uniform(np.log(box[:, 0]), np.log(box[:, 1])))
        alpha = np.array(FollowerGains().position) * f[:4]
        for lam in spectrum:
            worst = max(worst, np.abs(np.linalg.eigvals(_closed_loop("feedforward", lam, alpha, dt, "position"))).max())
    return worst
