r"""Stage 6, observations and the baseline law: what each follower's links deliver.

Each follower's observation (see :mod:`~quadform_env.sim.observation` for the table) holds
its own flat vector and last command, then one block per link: the leader (if it hears the
leader) and its neighbours, each with mask, weight, the other's flat vector minus its own
(formation offsets removed on positions) and the other's command. While packing, the stage
accumulates the consensus sums C_i(X) = −(H_a^i rel_L + Σ_j a_ij rel_j) and the weighted
commands H_a^i r_L + Σ_j a_ij r_j, from which the baseline law of the settings
(:func:`~quadform_env.control.kernels.consensus_law`) gives the command that residual actions
add to, from exactly what the observation holds.
"""

from __future__ import annotations

import numpy as np

from quadform_env._numba import COMPILED_ONLY, STEP_SOURCES, njit
from quadform_env.control.consensus import consensus_command, consensus_terms, team_neighbourhood
from quadform_env.control.kernels import FEEDFORWARD, NO_LAW, PRINTED, consensus_law, consensus_law_terms
from quadform_env.physics import layout as L

from .. import observation as O
from .commands import GAINS
from .outputs import OBSERVATION_CHECK_ROWS, values_within

_LAW_NAMES = {FEEDFORWARD: "feedforward", PRINTED: "printed"}


def observe_numpy(arrays, scenario, settings: np.ndarray, layout, obs: np.ndarray) -> None:
    """numpy twin of :func:`observe_team` for all B teams: observations into ``obs``
    (B, N, D) and the baseline law's command into ``arrays.baseline``."""
    view = team_neighbourhood(
        arrays.flat[:, :-1],
        arrays.flat[:, -1],
        arrays.commands[:, :-1],
        arrays.commands[:, -1],
        scenario.topology,
        scenario.formation,
    )
    layout.pack(view, arrays.commands[:, :-1], out=obs)
    variant = int(settings[0]["law"]["variant"])
    if variant != NO_LAW:
        arrays.baseline[:] = consensus_command(view, scenario.gains, _LAW_NAMES[variant])
        if int(settings[0]["actions"]["mode"]) == GAINS:
            arrays.law_terms[:] = consensus_terms(view, scenario.gains)


@njit(inline="always")
def _pack_link(obs, b, i, base, weight, senders, commands, row, command_start, offsets, source, own, consensus, feed):
    """One link block at ``obs[b, i, base:]``: mask, weight, other − own (the slot offsets
    ``offsets`` (N, 3) of follower ``i`` and of the sender ``source`` removed on positions; the
    leader, ``source`` = N, has none), the other's command; accumulates C_i and the weighted
    commands. The sender's flat vector is ``senders[row, :14]`` and its command
    ``commands[row, command_start:]``; ``own`` (14,) is the follower's flat vector (a
    copy). Rows of 2-D arrays rather than a view per link: each view took and dropped a
    reference to its array, atomically (the observations of 1 024 teams of 7 on one thread
    took 0.95–0.97 ms that way, against 0.78–0.80 ms)."""
    n = offsets.shape[0]
    obs[b, i, base + O.LINK_MASK], obs[b, i, base + O.LINK_WEIGHT] = 1.0, weight
    for j in range(L.FLAT_SIZE):
        if j < L.FLAT_VELOCITY:  # positions: offsets removed
            other_offset = offsets[source, j] if source < n else 0.0
            rel = (senders[row, j] - other_offset) - (own[j] - offsets[i, j])
        else:
            rel = senders[row, j] - own[j]
        obs[b, i, base + O.LINK_RELATIVE_START + j] = rel
        consensus[j] -= weight * rel
    for j in range(L.INPUT_DIM):
        command = commands[row, command_start + j]
        obs[b, i, base + O.LINK_COMMAND_START + j] = command
        feed[j] += weight * command


def _observe_teams():
    sources = STEP_SOURCES

    @njit(cache=True, **COMPILED_ONLY)
    def observe_teams(teams, count, arrays, settings, links, obs, with_age):
        """Observations (N, D) of the ``count`` teams listed first in ``teams`` (int64) into
        ``obs[b]`` and, if the settings name a law, its command into ``arrays.baseline[b]``
        (numpy twin: :func:`observe_numpy`), with a link age of 0 in each block when ``with_age``
        (the layout of a world with link effects, for the teams whose episode has none: what they
        observe is then exact and fresh), one call per list of teams (see
        :func:`~.health.health_teams`). Returns how many of the teams have an observation that is
        not finite or beyond the output bound (stage 7), checked every
        :data:`~.outputs.OBSERVATION_CHECK_ROWS` rows as written, while they are in cache (a
        later pass over a large team's observations would read them from memory again). Cached on
        its own, keyed by the step's sources, for the compile worker
        (:mod:`quadform_env._compile_worker`)."""
        sources  # noqa: B018 - part of the cache key
        law, bound = settings[0].law, settings[0].limits.output_bound
        # every array bound to a local name once: a field read inside the loops takes and drops a
        # reference to its array at each read, atomically, where a branch parts the two (three
        # per follower, a tenth of the step of 16 teams)
        flat, commands, baseline, law_terms = arrays.flat, arrays.commands, arrays.baseline, arrays.law_terms
        access, weights, index, offsets = links.access, links.weight, links.index, links.offsets
        gains_mode = settings[0].actions.mode == GAINS
        n, degree = index.shape[0], index.shape[1]
        stride = O.LINK_SIZE + (1 if with_age else 0)
        consensus = np.empty(L.FLAT_SIZE)  # C_i of every flat quantity
        feed = np.empty(L.INPUT_DIM)
        own = np.empty(L.FLAT_SIZE)  # the follower's flat vector, a copy (see _pack_link)
        command = np.empty(L.INPUT_DIM)
        beyond = 0
        for t in range(count):
            b = teams[t]
            within, checked = True, 0
            team_flat, team_commands = flat[b], commands[b]  # (A, 14), (A, 4)
            for i in range(n):
                for j in range(L.FLAT_SIZE):
                    own[j] = team_flat[i, j]
                    obs[b, i, O.OWN_FLAT_START + j] = own[j]
                    consensus[j] = 0.0
                for j in range(L.INPUT_DIM):
                    obs[b, i, O.OWN_COMMAND_START + j] = team_commands[i, j]
                    feed[j] = 0.0
                k_norm = 0.0
                for slot in range(degree + 1):
                    base = O.OWN_SIZE + stride * slot
                    if slot == O.LEADER_SLOT:
                        weight, source = access[i], n
                    else:
                        weight, source = weights[i, slot - 1], index[i, slot - 1]
                    if weight > 0.0:
                        _pack_link(
                            obs, b, i, base, weight, team_flat, team_commands, source, 0, offsets, source, own,
                            consensus, feed,
                        )  # fmt: skip
                        if with_age:
                            obs[b, i, base + O.LINK_AGE] = 0.0
                        k_norm += weight
                    else:
                        for j in range(stride):
                            obs[b, i, base + j] = 0.0
                if law.variant != NO_LAW:
                    consensus_law(consensus, feed, k_norm, own, law, command)
                    for j in range(L.INPUT_DIM):
                        baseline[b, i, j] = command[j]
                    if gains_mode:
                        consensus_law_terms(consensus, feed, k_norm, own, law, law_terms[b, i])
                if i + 1 - checked == OBSERVATION_CHECK_ROWS or i == n - 1:  # the rows just written, in cache
                    within &= values_within(obs[b, checked : i + 1], bound)
                    checked = i + 1
            if not within:
                beyond += 1
        return beyond

    return observe_teams


observe_teams = _observe_teams()
