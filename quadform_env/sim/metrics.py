"""Pure metric functions over recorded trajectories (no simulation here)."""

from __future__ import annotations

import math

import numpy as np

from quadform_env.physics import layout as L
from quadform_env.physics.angles import wrap_angle

from .simulation import Trajectory


def slot_distances(trajectory: Trajectory) -> np.ndarray:
    """(T + 1, N) ‖p_i − p_L − d_iL‖ [m]."""
    positions = trajectory.states[..., L.POSITION]
    offsets = trajectory.scenario.formation.offsets
    return np.linalg.norm(positions[:, :-1] - positions[:, -1:] - offsets, axis=-1)


def max_formation_error(trajectory: Trajectory) -> np.ndarray:
    """(T + 1,) largest follower slot error at each time [m]."""
    return slot_distances(trajectory).max(axis=1)


def yaw_errors(trajectory: Trajectory) -> np.ndarray:
    """(T + 1, N) |ψ_i − ψ_L| wrapped to [0, π] [rad]."""
    yaw = trajectory.states[..., L.YAW]
    return np.abs(wrap_angle(yaw[:, :-1] - yaw[:, -1:]))


def settle_time(times: np.ndarray, error: np.ndarray, threshold: float, completed: bool = True) -> float | None:
    """First time after which ``error`` stays below ``threshold`` to the end; ``None`` if it
    never does, or if the run ended early (``completed=False``: staying below is not shown)."""
    if not completed:
        return None
    above = np.flatnonzero(~(error < threshold))
    if above.size == 0:
        return float(times[0])
    if above[-1] + 1 >= error.size:
        return None
    return float(times[above[-1] + 1])


def tilt_angles(trajectory: Trajectory) -> np.ndarray:
    """(T + 1, N + 1) tilt arccos(cos φ cos θ) of every agent [rad]."""
    states = trajectory.states
    cos_tilt = np.cos(states[..., L.ROLL]) * np.cos(states[..., L.PITCH])
    return np.arccos(np.clip(cos_tilt, -1.0, 1.0))


def scenario_metrics(trajectory: Trajectory) -> dict:
    """The metrics of ``quadform demo`` for one run (JSON-ready: floats or ``None``).

    Keys: ``status``, ``final_error_m`` (largest slot error at the end), ``settle_time_5cm_s``,
    ``settle_time_1cm_s``, ``final_yaw_error_rad`` (largest follower |ψ_i − ψ_L| at the end),
    ``leader_altitude_error_m`` (|z_L − h_d| at the end), ``leader_yaw_error_rad``
    (|ψ_L − ψ_d| at the end), ``max_tilt_rad``, ``thrust_min_N``, ``thrust_max_N`` (over
    all agents and times), ``end_time_s``.
    """
    scenario = trajectory.scenario
    error = max_formation_error(trajectory)
    final = trajectory.states[-1]
    thrust = trajectory.states[..., L.THRUST]
    return {
        "status": trajectory.status,
        "final_error_m": _number(error[-1]),
        "settle_time_5cm_s": settle_time(trajectory.times, error, 0.05, trajectory.completed),
        "settle_time_1cm_s": settle_time(trajectory.times, error, 0.01, trajectory.completed),
        "final_yaw_error_rad": _number(yaw_errors(trajectory)[-1].max()),
        "leader_altitude_error_m": _number(abs(final[-1, L.POSITION.stop - 1] - scenario.leader.altitude)),
        "leader_yaw_error_rad": _number(abs(wrap_angle(final[-1, L.YAW] - scenario.leader.heading))),
        "max_tilt_rad": _number(tilt_angles(trajectory).max()),
        "thrust_min_N": _number(thrust.min()),
        "thrust_max_N": _number(thrust.max()),
        "end_time_s": _number(trajectory.times[-1]),
    }


def _number(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
