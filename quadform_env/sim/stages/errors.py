r"""Stage 4, flat outputs and slot errors: what every law, reward and metric reads.

Per agent the flat vector [p, ṗ, p̈, p''', ψ, ψ̇] of the nominal model; per follower the slot
error e_i = p_i − p_L − d_iL [m], ‖e_i‖, ‖ṗ_i − ṗ_L‖ [m/s] and ψ_i − ψ_L wrapped to [−π, π)
[rad]; the divergence bound and, for teams up to
:data:`~quadform_env.sim.scenario.PAIRWISE_MAX_AGENTS` agents, collisions;
the team's termination bits; and the leader's command of law (21) for the coming step.
"""

from __future__ import annotations

import numpy as np

from quadform_env._numba import COMPILED_ONLY, njit
from quadform_env.control.consensus import flat_vector
from quadform_env.control.kernels import leader_command_of
from quadform_env.physics import layout as L
from quadform_env.physics.angles import wrap_angle, wrap_angle_scalar
from quadform_env.physics.kernel import flat_vectors_teams

from .health import COLLISION, DIVERGENCE, colliding


def errors_numpy(arrays, scenario, settings: np.ndarray, reference) -> None:
    """numpy twin of :func:`errors_team` for all B teams, with the leader reference's terms
    ``reference`` (:class:`~quadform_env.sim.buffers.ReferenceTerms`) at the current times."""
    state, limits = arrays.state, settings[0]["limits"]
    arrays.flat[:] = flat_vector(state, scenario.params)
    positions = state[..., L.POSITION]
    arrays.slot_error[:] = positions[:, :-1] - positions[:, -1:] - scenario.formation.offsets
    arrays.slot_distance[:] = np.linalg.norm(arrays.slot_error, axis=-1)
    arrays.velocity_distance[:] = np.linalg.norm(state[:, :-1, L.VELOCITY] - state[:, -1:, L.VELOCITY], axis=-1)
    arrays.yaw_error[:] = wrap_angle(state[:, :-1, L.YAW] - state[:, -1:, L.YAW])
    arrays.agent_flags[:, :-1] |= np.where(arrays.slot_distance > limits["max_slot_error"], DIVERGENCE, 0)
    if limits["collision_distance"] > 0.0:  # zero for large teams: see colliding()
        arrays.agent_flags[:] |= np.where(colliding(positions, limits["collision_distance"]), COLLISION, 0)
    arrays.termination[:] = np.bitwise_or.reduce(arrays.agent_flags, axis=1)
    arrays.commands[:, -1] = scenario.leader.command_from_terms(arrays.flat[:, -1], *reference)


@njit(**COMPILED_ONLY)
def errors_teams(lo, hi, arrays, settings, links, reference):
    """Flat vectors, slot errors, the bounds, the team's termination bits and law (21) of teams
    ``lo`` … ``hi − 1`` (numpy twin: :func:`errors_numpy`), one call per range of teams (see
    :func:`~.health.health_teams`)."""
    s = settings[0]
    state, flat = arrays.state, arrays.flat
    agents = state.shape[1]
    n = agents - 1
    distance = s.limits.collision_distance
    flat_vectors_teams(state, lo, hi, s.physics, flat)
    for b in range(lo, hi):
        for i in range(n):  # indexed in place: a view per agent costs an atomic reference count
            d2 = 0.0
            v2 = 0.0
            for k in range(3):
                e = state[b, i, L.POSITION_X + k] - state[b, n, L.POSITION_X + k] - links.offsets[i, k]
                arrays.slot_error[b, i, k] = e
                d2 += e * e
                v = state[b, i, L.VELOCITY_X + k] - state[b, n, L.VELOCITY_X + k]
                v2 += v * v
            arrays.slot_distance[b, i] = np.sqrt(d2)
            arrays.velocity_distance[b, i] = np.sqrt(v2)
            if arrays.slot_distance[b, i] > s.limits.max_slot_error:
                arrays.agent_flags[b, i] |= DIVERGENCE
            arrays.yaw_error[b, i] = wrap_angle_scalar(state[b, i, L.YAW] - state[b, n, L.YAW])
        if distance > 0.0:
            for i in range(agents):
                for j in range(i + 1, agents):
                    d2 = 0.0
                    for k in range(3):
                        e = state[b, i, L.POSITION_X + k] - state[b, j, L.POSITION_X + k]
                        d2 += e * e
                    if np.sqrt(d2) < distance:
                        arrays.agent_flags[b, i] |= COLLISION
                        arrays.agent_flags[b, j] |= COLLISION
        team_flags = 0
        for a in range(agents):
            team_flags |= arrays.agent_flags[b, a]
        arrays.termination[b] = team_flags
        leader_command_of(flat[b, n], reference.ff[b], reference.ref[b], reference.lam, s.leader, arrays.commands[b, n])
