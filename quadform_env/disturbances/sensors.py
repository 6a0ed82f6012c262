r"""Sensor noise: what each agent measures of its flat vector, used for itself and broadcast.

Each step every affected agent measures its flat vector with independent Gaussian errors,
one σ per flat level:

.. math::

    \hat S^k = S^k + σ_k n,\quad \hat s^k = s^k + σ_{ψ,k} n,\qquad n \sim \mathcal N(0, 1),

for the position [m], velocity [m/s], acceleration [m/s²], jerk [m/s³], yaw [rad] and yaw
rate [rad/s]. The follower's own observation block holds its measurement, and its links carry
the measurements of their sources (:mod:`quadform_env.sim.stages.links`), so the consensus laws
act on noisy data; the plant, the rewards and the metrics use the true state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from quadform_env._numba import njit
from quadform_env.physics import layout as L
from quadform_env.sim.effects import Effect, any_active, register_effect, team_rows
from quadform_env.sim.streams import draws_numpy, team_draws

from ._values import Values, affected_agents

LEVELS = ("position", "velocity", "acceleration", "jerk", "yaw", "yaw_rate")
#: The flat entries of each level.
_ENTRIES = {
    "position": range(L.FLAT_POSITION, L.FLAT_POSITION + 3),
    "velocity": range(L.FLAT_VELOCITY, L.FLAT_VELOCITY + 3),
    "acceleration": range(L.FLAT_ACCELERATION, L.FLAT_ACCELERATION + 3),
    "jerk": range(L.FLAT_JERK, L.FLAT_JERK + 3),
    "yaw": range(L.FLAT_YAW, L.FLAT_YAW + 1),
    "yaw_rate": range(L.FLAT_YAW_RATE, L.FLAT_YAW_RATE + 1),
}


@dataclass(frozen=True)
class SensorNoise(Effect):
    """Gaussian measurement noise per flat level (σ ≥ 0 each: a number, one per agent, or a
    range drawn per episode).

    Attributes:
        position: σ_p [m] (default 0.02).
        velocity: σ_v [m/s] (default 0.02).
        acceleration: σ_a [m/s²] (default 0.05).
        jerk: σ_j [m/s³] (default 0.1).
        yaw: σ_ψ [rad] (default 0.01).
        yaw_rate: σ_ψ̇ [rad/s] (default 0.01).
        leader: whether the leader's broadcasts are noisy too (default: followers only).
    """

    position: object = 0.02
    velocity: object = 0.02
    acceleration: object = 0.05
    jerk: object = 0.1
    yaw: object = 0.01
    yaw_rate: object = 0.01
    leader: bool = False
    slot: ClassVar[str] = "sensor"
    _values: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "_values", tuple(Values(getattr(self, n), f"SensorNoise.{n}", minimum=0.0) for n in LEVELS)
        )

    def bind(self, scenario, batch_size: int):
        count = affected_agents(scenario.num_followers, self.leader)
        for values in self._values:
            values.check_count(count, "follower and the leader" if self.leader else "follower")
        shape = (batch_size, scenario.num_followers + 1, L.FLAT_SIZE)
        return NoiseData(np.zeros(batch_size, dtype=bool), np.zeros(1, dtype=np.uint64), np.zeros(shape))

    def reset(self, data, rng, teams, world, arrays, scenario) -> None:
        count = affected_agents(scenario.num_followers, self.leader)
        agents = data.sigma.shape[1]

        def make() -> np.ndarray:  # the levels drawn in order, then one write
            sigma = np.zeros((teams.size, agents, L.FLAT_SIZE))
            for name, values in zip(LEVELS, self._values, strict=True):
                entries = _ENTRIES[name]
                sigma[:, :count, entries.start : entries.stop] = values.draw(rng, teams.size, count)[..., None]
            return sigma

        if any(values.random for values in self._values):
            sigma = make()
        else:  # nothing to draw: the same sigmas at every reset
            sigma = self._derived(("sigma", teams.size, count, agents), make)
        data.sigma[team_rows(teams)] = sigma

    def numpy_stage(self, data, world, arrays, settings) -> None:
        on = world.active & data.active
        normals = np.zeros(data.sigma.shape)
        draws_numpy(world, arrays.steps, data.purpose[0], on, normals, True)
        world.noise[on] += data.sigma[on] * normals[on]


class NoiseData(NamedTuple):
    active: np.ndarray  #: (B,)
    purpose: np.ndarray  #: (1,) uint64 the purpose word of its draws
    sigma: np.ndarray  #: (B, A, 14) σ per flat entry


@njit
def sensor_noise_stage(data, lo, hi, world, arrays, settings):
    """Measurement errors of the teams of ``lo`` … ``hi − 1`` that step or start an episode
    (their first measurement: step 0), drawn from each team's stream (numpy twin:
    :meth:`SensorNoise.numpy_stage`)."""
    if not any_active(data.active, lo, hi):
        return
    errors = world.noise  # a local name: see broadcast_teams
    agents, size = errors.shape[1], errors.shape[2]
    normals = np.empty(agents * size)
    for b in range(lo, hi):
        if data.active[b] and world.active[b]:
            noisy = 0  # agents up to the last with a σ > 0 (the leader, last, usually has none)
            for a in range(agents):
                for j in range(size):
                    if data.sigma[b, a, j] != 0.0:
                        noisy = a + 1
            # the first draws of the stream: the same numbers as drawing for every agent
            team_draws(
                world.stream_seed[b], world.stream_episode[b], arrays.steps[b], data.purpose[0],
                normals[: noisy * size], True,
            )  # fmt: skip
            for a in range(noisy):
                for j in range(size):
                    errors[b, a, j] += data.sigma[b, a, j] * normals[a * size + j]


register_effect(SensorNoise, NoiseData, sensor_noise_stage, teams=True)

__all__ = ["LEVELS", "SensorNoise"]
