r"""Observation bounds derived from the scenario's safety limits, the command limits and the graph.

Every observation of a state inside the :class:`~quadform_env.sim.scenario.SafetyLimits` (that
is, every observation except possibly the one that comes with ``terminated=True``, which shows
the state that broke a limit) lies in the box ``[low, high]`` of :func:`observation_bounds`.
With E the divergence bound ``max_formation_error`` [m], ζ/M ∈ [κ_lo g, κ_hi g] the thrust range,
θ_max the tilt limit, ω_max the rate limit and ℓ the command limits:

- slot errors: e_i = p_i − p_L − d_iL with ‖e_i‖ ≤ E, so the leader link's relative position
  −e_i is within ±E and a neighbour link's e_j − e_i within ±2E per component;
- accelerations: p̈ = g e₃ − (ζ/M) a with a the unit thrust axis, a_z = cos φ cos θ ≥ cos θ_max,
  so p̈_x, p̈_y ∈ ±κ_hi g sin(min(θ_max, π/2)) and p̈_z ∈ [g − κ_hi g, g − g min(κ_lo c, κ_hi c)],
  c = cos θ_max; the relative accelerations of the links span twice these widths;
- yaw rate ψ̇ = γ ∈ ±ω_max (the Euler-rate limit), relative yaw rates ±2 ω_max;
- commands: a follower's applied command is saturated at ±ℓ in both action modes (own and
  neighbour commands); masks are in [0, 1], link weights in [0, max H_a] (leader) and
  [0, max a_ij] (neighbours).

What stays unbounded, and why: own position p and yaw ψ (absolute; the leader's reference may
carry the team anywhere, and ψ is not wrapped), velocities and jerks, own and relative (no safety
limit bounds ṗ or the thrust rate ξ in p''' = −(ξ/M) a − (ζ/M) J ω), relative yaws (unwrapped
differences) and the leader's current command (law (21) is not saturated). Bounds that would
hold there only follow from integrating over the horizon and would be loose by orders of
magnitude (e.g. |ψ − ψ₀| ≤ ω_max T = 300 rad on the training task), which helps no learner.

Obstacle slots: masks and cylinder flags in [0, 1], radii in [0, R_max], velocities within
±v_max per component (the layout's largest radius and speed) and relative positions within
±(ρ + R_max) per component, ρ the sensing range (an obstacle is sensed within ρ of its
surface).

In the robust world, link ages are in [0, ∞) [s]; with sensor noise the measured flat vectors
(own, and relative on the links) are unbounded (Gaussian errors); delayed or held data come
from past states inside the limits and keep the bounds.
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np

from quadform_env.sim.effects import all_effects
from quadform_env.sim.observation import (
    LINK_AGE,
    LINK_COMMAND,
    LINK_MASK,
    LINK_RELATIVE,
    LINK_WEIGHT,
    OWN_COMMAND,
    OWN_FLAT,
    ObservationLayout,
)
from quadform_env.sim.obstacles import SLOT_RADIUS, SLOT_RELATIVE, SLOT_VELOCITY
from quadform_env.task.task import OBSERVATION_DTYPES, check_observation_dtype

#: Relative widening of every finite bound, so that values computed at a limit in floating
#: point (e.g. p̈_z at the largest thrust) are not rounded just outside the box.
ROUNDING_SLACK = 1e-9

# offsets inside a flat block [p (3), ṗ (3), p̈ (3), p''' (3), ψ, ψ̇]
_POSITION, _ACCELERATION, _YAW_RATE = slice(0, 3), slice(6, 9), 13


def observation_bounds(task) -> tuple[np.ndarray, np.ndarray]:
    """Per-entry bounds (low, high), each of shape (D,) float64, of a follower's observation.

    Args:
        task: a :class:`~quadform_env.task.FormationTask` (its scenario's limits, params,
            topology and its command limits are read).

    Returns:
        ``(low, high)``: finite where the module docstring derives a bound, ±inf elsewhere.
    """
    scenario = task.scenario
    limits, params = scenario.limits, scenario.params
    layout: ObservationLayout = task.layout
    g = params.gravity
    thrust_low, thrust_high = limits.thrust_range
    cos_tilt = math.cos(limits.max_tilt)
    sin_tilt = math.sin(min(limits.max_tilt, math.pi / 2))
    acc_low = np.array([-thrust_high * g * sin_tilt] * 2 + [g - thrust_high * g])
    acc_high = np.array([thrust_high * g * sin_tilt] * 2 + [g - g * min(thrust_low * cos_tilt, thrust_high * cos_tilt)])
    commands = np.asarray(task.command_limits, dtype=np.float64)
    error, rate = limits.max_formation_error, limits.max_rate

    low = np.full(layout.size, -np.inf)
    high = np.full(layout.size, np.inf)
    own = np.arange(layout.size)[OWN_FLAT]
    low[own[_ACCELERATION]], high[own[_ACCELERATION]] = acc_low, acc_high
    low[own[_YAW_RATE]], high[own[_YAW_RATE]] = -rate, rate
    low[OWN_COMMAND], high[OWN_COMMAND] = -commands, commands

    topology = scenario.topology
    weights = topology.adjacency.data
    max_weight = {0: float(topology.leader_access.max()), 1: float(weights.max()) if weights.size else 0.0}
    low_links, high_links = layout.links(low[None])[0], layout.links(high[None])[0]  # views (M + 1, 20)
    for slot in range(layout.num_links):
        leader = slot == 0
        span = 1.0 if leader else 2.0  # −e_i for the leader, e_j − e_i for a neighbour
        low_links[slot, LINK_MASK], high_links[slot, LINK_MASK] = 0.0, 1.0
        low_links[slot, LINK_WEIGHT], high_links[slot, LINK_WEIGHT] = 0.0, max_weight[0 if leader else 1]
        relative_low = low_links[slot, LINK_RELATIVE]
        relative_high = high_links[slot, LINK_RELATIVE]
        relative_low[_POSITION], relative_high[_POSITION] = -span * error, span * error
        width = acc_high - acc_low
        relative_low[_ACCELERATION], relative_high[_ACCELERATION] = -width, width
        relative_low[_YAW_RATE], relative_high[_YAW_RATE] = -2.0 * rate, 2.0 * rate
        if not leader:  # the leader's command comes from law (21), which is not saturated
            low_links[slot, LINK_COMMAND], high_links[slot, LINK_COMMAND] = -commands, commands
    if layout.link_age:  # link effects: the age of each block's data
        low_links[:, LINK_AGE], high_links[:, LINK_AGE] = 0.0, np.inf
    if any(effect.slot == "sensor" for effect in all_effects(scenario.disturbances)):
        # measurement noise is Gaussian: measured flat vectors (own and relative) have no bound
        low[OWN_FLAT], high[OWN_FLAT] = -np.inf, np.inf
        low_links[:, LINK_RELATIVE], high_links[:, LINK_RELATIVE] = -np.inf, np.inf
    if layout.obstacle_slots:
        layout_of_obstacles = scenario.obstacles
        reach = scenario.obstacle_sensing.sensing_range + layout_of_obstacles.max_radius
        speed = layout_of_obstacles.max_speed
        slot_low, slot_high = layout.obstacles(low[None])[0], layout.obstacles(high[None])[0]  # (K, 9) views
        slot_low[:], slot_high[:] = 0.0, 1.0  # masks and cylinder flags
        slot_low[:, SLOT_RELATIVE], slot_high[:, SLOT_RELATIVE] = -reach, reach
        slot_low[:, SLOT_VELOCITY], slot_high[:, SLOT_VELOCITY] = -speed, speed
        slot_high[:, SLOT_RADIUS] = layout_of_obstacles.max_radius
    finite = np.isfinite(low)
    low[finite] -= ROUNDING_SLACK * np.maximum(1.0, np.abs(low[finite]))
    finite = np.isfinite(high)
    high[finite] += ROUNDING_SLACK * np.maximum(1.0, np.abs(high[finite]))
    return low, high


def observation_space(task, dtype=np.float32, repeat: int = 1) -> gymnasium.spaces.Box:
    """The Box of :func:`observation_bounds`, tiled ``repeat`` times (the team env's joint
    observation), of ``dtype``. Rounding to float32 is monotonic, so an observation within a
    float64 bound stays within the bound rounded to float32 (a bound beyond float32's range
    becomes ±inf, which is wider)."""
    with np.errstate(over="ignore"):
        low, high = (np.tile(bound, repeat).astype(dtype) for bound in observation_bounds(task))
    return gymnasium.spaces.Box(low, high, dtype=dtype)


#: The ``observation_dtype`` option, as the task checks it.
observation_dtype = check_observation_dtype


__all__ = [
    "OBSERVATION_DTYPES",
    "ROUNDING_SLACK",
    "observation_bounds",
    "observation_dtype",
    "observation_space",
]
