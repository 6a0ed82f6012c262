r"""Stage 3, health and limits: roll back a team that blew up and flag what ends an episode.

A team whose integration produced NaN/inf keeps its last finite state and is flagged
``NONFINITE`` until its reset. Per agent (leader included): ``SINGULARITY`` where the inner loop
is singular (|ζ| below the floor, |cos φ| below the floor, or a non-finite entry),
``TILT`` where cos φ cos θ < cos(max tilt), ``THRUST`` outside the thrust range and ``RATE``
above the largest Euler rate. The slot-error bound and collisions are checked with the slot
errors (:mod:`~quadform_env.sim.stages.errors`).
"""

from __future__ import annotations

import enum

import numpy as np

from quadform_env._numba import COMPILED_ONLY, STEP_SOURCES, njit
from quadform_env.physics import layout as L
from quadform_env.physics import singularity_flags

from ..scenario import PAIRWISE_MAX_AGENTS

# Termination bits, as compiled code reads them (the enum below is built from them).
SINGULARITY, NONFINITE, TILT, THRUST, RATE, DIVERGENCE, COLLISION = 1, 2, 4, 8, 16, 32, 64
#: Set by the task layer, not by the stages: an output (observation, reward, metric or
#: command) was non-finite or beyond the output bound while the state stayed finite.
OVERFLOW = 128
#: Set by the team after the step: an agent inside an obstacle (:mod:`~quadform_env.sim.obstacles`).
OBSTACLE = 256


class Termination(enum.IntFlag):
    """Why an episode ended early (bits may combine)."""

    NONE = 0
    SINGULARITY = SINGULARITY  #: inner loop singular: thrust near zero or roll near ±90°
    NONFINITE = NONFINITE  #: the integration produced NaN/inf (the last finite state is kept)
    TILT = TILT  #: tilt above SafetyLimits.max_tilt
    THRUST = THRUST  #: thrust outside SafetyLimits.thrust_range
    RATE = RATE  #: an Euler rate above SafetyLimits.max_rate
    DIVERGENCE = DIVERGENCE  #: formation error above SafetyLimits.max_formation_error
    COLLISION = COLLISION  #: two agents closer than SafetyLimits.collision_distance
    OVERFLOW = OVERFLOW  #: an output (observation, reward, metric) non-finite or beyond the output bound
    OBSTACLE = OBSTACLE  #: an agent inside an obstacle (its surface distance below 0)

    def describe(self) -> str:
        """Reason as text, e.g. ``"tilt limit, thrust limit"`` (``"none"`` if no flag)."""
        if self == Termination.NONE:
            return "none"
        words = {
            Termination.SINGULARITY: "inner-loop singularity",
            Termination.NONFINITE: "non-finite state",
            Termination.TILT: "tilt limit",
            Termination.THRUST: "thrust limit",
            Termination.RATE: "angular rate limit",
            Termination.DIVERGENCE: "divergence bound",
            Termination.COLLISION: "collision",
            Termination.OVERFLOW: "non-finite or overflowing output",
            Termination.OBSTACLE: "obstacle hit",
        }
        return ", ".join(text for flag, text in words.items() if flag in self)


def health_numpy(arrays, scenario, settings: np.ndarray) -> None:
    """numpy twin of :func:`health_team` for all B teams."""
    state = arrays.state
    finite = np.isfinite(state).all(axis=(1, 2))
    if not finite.all():
        state[~finite] = arrays.previous[~finite]
        arrays.nonfinite[~finite] = True
    limits = settings[0]["limits"]
    cos_tilt = np.cos(state[..., L.ROLL]) * np.cos(state[..., L.PITCH])
    arrays.tilt[:] = np.arccos(np.clip(cos_tilt, -1.0, 1.0))
    thrust = state[..., L.THRUST]
    flags = np.where(singularity_flags(state, scenario.params) != 0, SINGULARITY, 0)
    flags |= np.where(cos_tilt < limits["cos_max_tilt"], TILT, 0)
    flags |= np.where((thrust < limits["thrust_low"]) | (thrust > limits["thrust_high"]), THRUST, 0)
    flags |= np.where(np.abs(state[..., L.EULER_RATES]).max(axis=-1) > limits["max_rate"], RATE, 0)
    flags[arrays.nonfinite] |= NONFINITE
    arrays.agent_flags[:] = flags


def _health_teams():
    sources = STEP_SOURCES

    @njit(cache=True, **COMPILED_ONLY)
    def health_teams(lo, hi, arrays, settings):
        """Rollback, per-agent termination bits and tilts of teams ``lo`` … ``hi − 1`` (numpy twin:
        :func:`health_numpy`). One call per range of teams, not per team: binding ``arrays`` to a
        function's argument takes a reference to each of its arrays, atomically. Cached on its
        own, keyed by the step's sources, for the compile worker
        (:mod:`quadform_env._compile_worker`)."""
        sources  # noqa: B018 - part of the cache key
        s = settings[0]
        limits, c = s.limits, s.physics
        state = arrays.state
        agents = state.shape[1]
        for b in range(lo, hi):
            finite = True
            for a in range(agents):
                for j in range(L.STATE_DIM):
                    if not np.isfinite(state[b, a, j]):
                        finite = False
            if not finite:
                for a in range(agents):
                    for j in range(L.STATE_DIM):
                        state[b, a, j] = arrays.previous[b, a, j]
                arrays.nonfinite[b] = True
            for a in range(agents):  # indexed in place: a view per agent costs a reference count
                cos_roll = np.cos(state[b, a, L.ROLL])
                cos_tilt = cos_roll * np.cos(state[b, a, L.PITCH])
                singular = not (abs(state[b, a, L.THRUST]) >= c.thrust_floor) or not (abs(cos_roll) >= c.cos_floor)
                for j in range(L.STATE_DIM):
                    if not np.isfinite(state[b, a, j]):
                        singular = True
                bits = SINGULARITY if singular else 0
                if cos_tilt < limits.cos_max_tilt:
                    bits |= TILT
                thrust = state[b, a, L.THRUST]
                if thrust < limits.thrust_low or thrust > limits.thrust_high:
                    bits |= THRUST
                rate = max(abs(state[b, a, L.ROLL_RATE]), abs(state[b, a, L.PITCH_RATE]), abs(state[b, a, L.YAW_RATE]))
                if rate > limits.max_rate:
                    bits |= RATE
                if arrays.nonfinite[b]:
                    bits |= NONFINITE
                arrays.tilt[b, a] = np.arccos(min(1.0, max(-1.0, cos_tilt)))
                arrays.agent_flags[b, a] = bits

    return health_teams


health_teams = _health_teams()


def colliding(positions: np.ndarray, distance: float) -> np.ndarray:
    """(B, A) True for agents closer than ``distance`` [m] to another agent; ``positions``
    (B, A, 3). Pairwise up to :data:`PAIRWISE_MAX_AGENTS`
    agents, a k-d tree per team above (used by both engines for large teams)."""
    count = positions.shape[1]
    if count <= PAIRWISE_MAX_AGENTS:
        gaps = np.linalg.norm(positions[:, :, None, :] - positions[:, None, :, :], axis=-1)
        gaps[:, np.arange(count), np.arange(count)] = np.inf
        return gaps.min(axis=2) < distance
    from scipy.spatial import cKDTree

    out = np.zeros(positions.shape[:2], dtype=bool)
    for b in range(positions.shape[0]):  # large teams only: a k-d tree per team
        pairs = cKDTree(positions[b]).query_pairs(distance, output_type="ndarray")
        out[b, pairs.ravel()] = True
    return out
