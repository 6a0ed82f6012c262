r"""Stage 5, rewards: per follower, per control step of length dt.

.. math::

    R_i = −dt\,\big(w_p ‖e_i‖ + w_v ‖ė_i‖ + w_ψ |ψ_i − ψ_L| + w_u ‖u_i ⊘ ℓ‖²\big)
          − w_T\,[\text{the episode terminated this step}],

with e_i = p_i − p_L − d_iL, ė_i = ṗ_i − ṗ_L and u_i the agent's own part of its command (see
:mod:`~quadform_env.sim.stages.commands`; charging a residual agent for the baseline's effort
would reward it for cancelling the baseline). The sum over an episode approximates an
integral, so returns do not depend on the control period.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadform_env._numba import COMPILED_ONLY, njit
from quadform_env._validation import check_nonnegative
from quadform_env.physics import layout as L


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the per-follower reward (see the module docstring).

    Attributes:
        position: w_p per metre of slot error.
        velocity: w_v per m/s of velocity mismatch with the leader.
        yaw: w_ψ per radian of heading mismatch with the leader.
        effort: w_u per unit of squared normalised command.
        termination: w_T, paid once by every follower when the episode ends early.
    """

    position: float = 1.0
    velocity: float = 0.1
    yaw: float = 0.1
    effort: float = 0.01
    termination: float = 50.0

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "yaw", "effort", "termination"):
            check_nonnegative(getattr(self, name), f"RewardWeights.{name}")


def rewards_numpy(arrays, settings: np.ndarray) -> None:
    """numpy twin of :func:`rewards_team` for all B teams (rewards stay zero when disabled)."""
    s = settings[0]
    w = s["rewards"]
    if not w["enabled"]:
        return
    effort = np.sum((arrays.own_part * w["inverse_limits"]) ** 2, axis=-1)
    cost = (
        w["position"] * arrays.slot_distance
        + w["velocity"] * arrays.velocity_distance
        + w["yaw"] * np.abs(arrays.yaw_error)
        + w["effort"] * effort
    )
    arrays.rewards[:] = -s["dt"] * cost - np.where(arrays.termination != 0, w["termination"], 0.0)[:, None]


@njit(**COMPILED_ONLY)
def rewards_teams(lo, hi, arrays, settings):
    """Rewards (N,) of teams ``lo`` … ``hi − 1`` (numpy twin: :func:`rewards_numpy`), one call
    per range of teams (see :func:`~.health.health_teams`)."""
    s = settings[0]
    w = s.rewards
    if not w.enabled:
        return
    for b in range(lo, hi):
        penalty = w.termination if arrays.termination[b] != 0 else 0.0
        for i in range(arrays.rewards.shape[1]):
            effort = 0.0
            for k in range(L.INPUT_DIM):
                effort += (arrays.own_part[b, i, k] * w.inverse_limits[k]) ** 2
            cost = (
                w.position * arrays.slot_distance[b, i]
                + w.velocity * arrays.velocity_distance[b, i]
                + w.yaw * abs(arrays.yaw_error[b, i])
                + w.effort * effort
            )
            arrays.rewards[b, i] = -s.dt * cost - penalty
