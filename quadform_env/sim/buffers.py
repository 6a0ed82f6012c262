"""The arrays a team batch lives in, as the engines read and write them (named, in place).

:class:`TeamArrays` is the whole working set of B teams of N followers and one leader
(A = N + 1 agents, the leader last); every stage of both engines reads and writes these
arrays in place. :class:`LinkTables` is the graph as the stages gather along it and
:class:`ReferenceTerms` the leader's x/y reference at the current time.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from quadform_env.physics import layout as L


class TeamArrays(NamedTuple):
    """Per-step arrays of B teams (A = N + 1 agents, leader last); units as in the layouts.

    Attributes:
        state: (B, A, 14) quadrotor states.
        previous: (B, A, 14) the states before the last step (a team that blew up rolls back).
        nonfinite: (B,) bool, teams whose integration produced NaN/inf since their reset.
        commands: (B, A, 4) virtual inputs: the followers' last applied commands and, in row
            N, the leader's command of law (21) for the coming step [m/s⁴, rad/s²].
        own_part: (B, N, 4) the followers' own part of their commands (charged as effort).
        flat: (B, A, 14) flat vectors [p, ṗ, p̈, p''', ψ, ψ̇].
        slot_error: (B, N, 3) p_i − p_L − d_iL [m].
        slot_distance: (B, N) ‖slot_error‖ [m].
        velocity_distance: (B, N) ‖ṗ_i − ṗ_L‖ [m/s].
        yaw_error: (B, N) ψ_i − ψ_L wrapped to [−π, π) [rad].
        tilt: (B, A) arccos(cos φ cos θ) [rad].
        agent_flags: (B, A) int64 termination bits per agent.
        termination: (B,) int64 OR of a team's agent bits.
        rewards: (B, N) rewards of the last step (zero unless enabled).
        baseline: (B, N, 4) the baseline law's command on the current observations.
        law_terms: (B, N, 5, 4) that law split by gain (``gains`` action mode only; see
            :func:`~quadform_env.control.kernels.consensus_law_terms`).
        time: (B,) time since each team's reset [s] (a step adds the control period).
        steps: (B,) int64 control steps since each team's reset.
    """

    state: np.ndarray
    previous: np.ndarray
    nonfinite: np.ndarray
    commands: np.ndarray
    own_part: np.ndarray
    flat: np.ndarray
    slot_error: np.ndarray
    slot_distance: np.ndarray
    velocity_distance: np.ndarray
    yaw_error: np.ndarray
    tilt: np.ndarray
    agent_flags: np.ndarray
    termination: np.ndarray
    rewards: np.ndarray
    baseline: np.ndarray
    law_terms: np.ndarray
    time: np.ndarray
    steps: np.ndarray


def allocate(batch: int, followers: int) -> TeamArrays:
    """Zeroed :class:`TeamArrays` for ``batch`` teams of ``followers`` followers."""
    agents = followers + 1
    return TeamArrays(
        state=np.zeros((batch, agents, L.STATE_DIM)),
        previous=np.zeros((batch, agents, L.STATE_DIM)),
        nonfinite=np.zeros(batch, dtype=np.bool_),
        commands=np.zeros((batch, agents, L.INPUT_DIM)),
        own_part=np.zeros((batch, followers, L.INPUT_DIM)),
        flat=np.zeros((batch, agents, L.FLAT_SIZE)),
        slot_error=np.zeros((batch, followers, 3)),
        slot_distance=np.zeros((batch, followers)),
        velocity_distance=np.zeros((batch, followers)),
        yaw_error=np.zeros((batch, followers)),
        tilt=np.zeros((batch, agents)),
        agent_flags=np.zeros((batch, agents), dtype=np.int64),
        termination=np.zeros(batch, dtype=np.int64),
        rewards=np.zeros((batch, followers)),
        baseline=np.zeros((batch, followers, L.INPUT_DIM)),
        law_terms=np.zeros((batch, followers, 5, L.INPUT_DIM)),
        time=np.zeros(batch),
        steps=np.zeros(batch, dtype=np.int64),
    )


class StageArrays(NamedTuple):
    """The team arrays the built-in effects' compiled stages read, as the fused step hands them
    over: a call takes and drops a reference to each array of its tuple arguments, atomically
    (18 for :class:`TeamArrays`, about 10 ns each), and these stages read three. A user effect's
    stage gets the whole :class:`TeamArrays`.

    Attributes:
        state: (B, A, 14) quadrotor states.
        time: (B,) time since each team's reset [s].
        steps: (B,) int64 control steps since each team's reset.
    """

    state: np.ndarray
    time: np.ndarray
    steps: np.ndarray


class LinkTables(NamedTuple):
    """The topology and formation as gathers read them.

    Attributes:
        index: (N, M) neighbour indices per slot (padding points at the follower itself).
        weight: (N, M) a_ij per slot (0 in padding).
        access: (N,) H_a^i.
        offsets: (N, 3) slots d_iL [m].
    """

    index: np.ndarray
    weight: np.ndarray
    access: np.ndarray
    offsets: np.ndarray


class ReferenceTerms(NamedTuple):
    """The leader's x/y reference at the current time: feed-forward snap ``ff`` (B, 2)
    [m/s⁴], reference flat state ``ref`` (B, 4, 2) and feedback gains ``lam`` (4,)."""

    ff: np.ndarray
    ref: np.ndarray
    lam: np.ndarray
