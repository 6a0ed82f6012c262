r"""The engine's settings as one structured record with named fields (no bare float vector).

Compiled stages read ``settings[0].limits.max_rate``; numpy stages read the same record. One
record per team batch, built from the :class:`~quadform_env.sim.scenario.Scenario` by
:func:`step_settings`; the task layer then sets the action mode, the rewards and the baseline
law (:func:`configure_actions`, :func:`configure_rewards`, :func:`configure_law`) and the bound
on returned numbers (:func:`configure_output_bound`).

==========  ==================================================================================
field       content
==========  ==================================================================================
dt          control period [s]; the command is held over it (zero-order hold)
substeps    RK4 substeps per control period
physics     :data:`~quadform_env.physics.kernel.PHYSICS_RECORD` (M, I, g, gyroscopic k, floors)
leader      :data:`~quadform_env.control.kernels.LEADER_RECORD` (law (21): h_d, ψ_d, λ_z, λ_ψ)
limits      :data:`LIMITS_RECORD`: what ends an episode
rewards     :data:`REWARDS_RECORD`: whether and how rewards are computed
actions     :data:`ACTIONS_RECORD`: how actions become commands
law         :data:`~quadform_env.control.kernels.LAW_RECORD`: the baseline law evaluated with
            the observations (residual actions add to it)
==========  ==================================================================================
"""

from __future__ import annotations

import math

import numpy as np

from quadform_env.control.kernels import LAW_RECORD, LEADER_RECORD, fill_law, fill_leader
from quadform_env.physics.kernel import PHYSICS_RECORD, fill_physics

from .scenario import PAIRWISE_MAX_AGENTS, Scenario
from .stages.commands import DIRECT

#: Episode-ending bounds: cos(max tilt), thrust range [N], largest |Euler rate| [rad/s],
#: divergence bound on the slot error [m], collision distance [m] (0: off inside the step),
#: and the largest magnitude of a returned number (inf unless the task sets one; NaN and inf
#: are beyond any bound); the step counts the teams with an output beyond it.
LIMITS_RECORD = np.dtype(
    [
        ("cos_max_tilt", np.float64),
        ("thrust_low", np.float64),
        ("thrust_high", np.float64),
        ("max_rate", np.float64),
        ("max_slot_error", np.float64),
        ("collision_distance", np.float64),
        ("output_bound", np.float64),
    ],
    align=True,
)
#: Rewards: on/off, the weights w_p, w_v, w_ψ, w_u, w_T, and 1/ℓ of the four command limits.
REWARDS_RECORD = np.dtype(
    [
        ("enabled", np.bool_),
        ("position", np.float64),
        ("velocity", np.float64),
        ("yaw", np.float64),
        ("effort", np.float64),
        ("termination", np.float64),
        ("inverse_limits", np.float64, (4,)),
    ],
    align=True,
)
#: Actions: the mode code (:mod:`quadform_env.sim.stages.commands`), ρ, the limits ℓ, ln of the
#: ``gains`` mode's factor box per gain (ln low ≤ 0 ≤ ln high), and the ``setpoint`` mode's
#: bounds (Δp [m], Δv [m/s], Δa [m/s²], Δψ [rad]).
ACTIONS_RECORD = np.dtype(
    [
        ("mode", np.int64),
        ("residual_scale", np.float64),
        ("limits", np.float64, (4,)),
        ("gain_log_low", np.float64, (6,)),
        ("gain_log_high", np.float64, (6,)),
        ("setpoint_bounds", np.float64, (4,)),
    ],
    align=True,
)
STEP_RECORD = np.dtype(
    [
        ("dt", np.float64),
        ("substeps", np.int64),
        ("physics", PHYSICS_RECORD),
        ("leader", LEADER_RECORD),
        ("limits", LIMITS_RECORD),
        ("rewards", REWARDS_RECORD),
        ("actions", ACTIONS_RECORD),
        ("law", LAW_RECORD),
    ],
    align=True,
)


def step_settings(scenario: Scenario) -> np.ndarray:
    """The settings record (an array of one :data:`STEP_RECORD`) of ``scenario``: direct
    commands, no rewards, no baseline law (the task layer configures those)."""
    settings = np.zeros(1, dtype=STEP_RECORD)
    record = settings[0]
    record["dt"] = scenario.control_period
    record["substeps"] = scenario.substeps
    fill_physics(record["physics"], scenario.params)
    fill_leader(record["leader"], scenario.leader)
    limits, hover = scenario.limits, scenario.params.hover_thrust
    small_team = scenario.num_followers + 1 <= PAIRWISE_MAX_AGENTS
    record["limits"]["cos_max_tilt"] = math.cos(limits.max_tilt)
    record["limits"]["thrust_low"] = limits.thrust_range[0] * hover
    record["limits"]["thrust_high"] = limits.thrust_range[1] * hover
    record["limits"]["max_rate"] = limits.max_rate
    record["limits"]["max_slot_error"] = limits.max_formation_error
    record["limits"]["collision_distance"] = limits.collision_distance if small_team else 0.0
    record["limits"]["output_bound"] = np.inf
    record["actions"]["mode"] = DIRECT
    record["actions"]["limits"] = 1.0
    record["actions"]["residual_scale"] = 1.0
    fill_law(record["law"], None, scenario.gains)
    return settings


def configure_actions(
    settings: np.ndarray, mode: int, residual_scale: float, limits, gain_box=None, setpoint_bounds=None
) -> None:
    """Set how actions become commands (mode code, ρ, ℓ, the (6, 2) gain-factor box, the setpoint bounds)."""
    record = settings[0]["actions"]
    record["mode"] = mode
    record["residual_scale"] = residual_scale
    record["limits"] = limits
    box = np.ones((6, 2)) if gain_box is None else np.asarray(gain_box, dtype=np.float64)
    record["gain_log_low"] = np.log(box[:, 0])
    record["gain_log_high"] = np.log(box[:, 1])
    record["setpoint_bounds"] = 0.0 if setpoint_bounds is None else setpoint_bounds


def configure_rewards(settings: np.ndarray, weights, limits) -> None:
    """Turn rewards on with :class:`~quadform_env.sim.stages.rewards.RewardWeights` and ℓ."""
    record = settings[0]["rewards"]
    record["enabled"] = True
    for name in ("position", "velocity", "yaw", "effort", "termination"):
        record[name] = getattr(weights, name)
    record["inverse_limits"] = 1.0 / np.asarray(limits, dtype=np.float64)


def configure_output_bound(settings: np.ndarray, bound: float) -> None:
    """The largest magnitude of a number the step returns (observations, commands, metrics,
    rewards, state): the engines count the teams with an output beyond it (or NaN/inf)."""
    settings[0]["limits"]["output_bound"] = bound


def configure_law(settings: np.ndarray, variant: str | None, gains) -> None:
    """The baseline law evaluated with the observations (``feedforward``, ``printed`` or ``None``)."""
    fill_law(settings[0]["law"], variant, gains)
