r"""Stage 7, the bound on returned numbers: which teams return a number beyond it.

Every number a step hands out (observations, commands, slot and velocity distances, yaw
errors, tilts, rewards) and the 14-states (the global state returns them) must be finite and
at most ``settings[0].limits.output_bound`` in magnitude (the task layer sets 1e18; see
:func:`~quadform_env.sim.settings.configure_output_bound`). The compiled step checks it in the
same call: the observation stages check their rows as they write them, and
:func:`outputs_within_teams` the rest of a piece of teams once its last stage has written them
(the threaded step checks a team of more than :data:`OUTPUT_CHECK_ROWS` agents in pieces of its
agents at the end, :func:`outputs_within_rows`). Only when some number
is beyond it does the task find the teams (:func:`outputs_beyond_numpy`), end their episodes
(``Termination.OVERFLOW``) and clip what they return.
"""

from __future__ import annotations

import numpy as np

from quadform_env._numba import COMPILED_ONLY, STEP_SOURCES, njit


def outputs_beyond_numpy(arrays, observations: np.ndarray | None, bound: float) -> np.ndarray:
    """numpy twin of :func:`outputs_within_teams`, per team: (B,) True where team ``b``
    has a non-finite entry, or one above ``bound`` in magnitude, in an output (``observations``
    (B, N, D) included when given) or its state."""
    outputs = [
        arrays.commands, arrays.slot_distance, arrays.velocity_distance, arrays.yaw_error, arrays.tilt,
        arrays.rewards, arrays.state,
    ]  # fmt: skip
    if observations is not None:
        outputs.append(observations)
    beyond = np.zeros(arrays.state.shape[0], dtype=bool)
    for array in outputs:
        beyond |= ~(np.abs(array.reshape(array.shape[0], -1)) <= bound).all(axis=1)  # NaN compares False
    return beyond


@njit(inline="always")
def values_within(array, bound):
    """Whether every entry of ``array`` (C-ordered) is finite and at most ``bound`` in magnitude."""
    values = array.ravel()  # the engine's arrays are C-ordered: a view
    # compare in the array's own type (a float32 row: 2.4x faster than promoting every entry),
    # against the largest number of that type at most ``bound``, so the answer is exact
    limit = values.dtype.type(bound)
    if limit > bound:
        limit = np.nextafter(limit, values.dtype.type(0))
    within = True
    for i in range(values.size):  # no early exit: the loop vectorises
        within &= abs(values[i]) <= limit  # NaN compares False
    return within


def _outputs_within_teams():
    sources = STEP_SOURCES

    @njit(cache=True, **COMPILED_ONLY)
    def outputs_within_teams(arrays, bound, lo, hi):
        """Whether the outputs and states of teams ``lo`` … ``hi − 1`` are finite and at most
        ``bound`` in magnitude (numpy twin: :func:`outputs_beyond_numpy`, which also says which
        teams are not), in one pass over each array's rows of those teams, which are contiguous.
        The observations are checked by the stages that write them. Cached on its own, keyed by
        the step's sources, for the compile worker (:mod:`quadform_env._compile_worker`)."""
        sources  # noqa: B018 - part of the cache key
        return (
            values_within(arrays.commands[lo:hi], bound)
            & values_within(arrays.slot_distance[lo:hi], bound)
            & values_within(arrays.velocity_distance[lo:hi], bound)
            & values_within(arrays.yaw_error[lo:hi], bound)
            & values_within(arrays.tilt[lo:hi], bound)
            & values_within(arrays.rewards[lo:hi], bound)
            & values_within(arrays.state[lo:hi], bound)
        )

    return outputs_within_teams


outputs_within_teams = _outputs_within_teams()


#: Observation rows the observation stages write between two checks (a few tens of kB: they
#: are checked while in cache; one check per row costs more).
OBSERVATION_CHECK_ROWS = 32


#: Agents per piece of :func:`outputs_within_rows` in the threaded step: a large team is
#: checked in pieces across the threads; small teams whole, several per piece
#: (:func:`outputs_within_teams`).
OUTPUT_CHECK_ROWS = 256


@njit(**COMPILED_ONLY)
def outputs_within_rows(arrays, bound, b, start, stop):
    """:func:`outputs_within_teams` for agents ``start`` … ``stop − 1`` of team ``b`` only (the
    threaded step checks a large team in pieces of :data:`OUTPUT_CHECK_ROWS` agents)."""
    n = arrays.slot_distance.shape[1]  # followers; the per-agent arrays have n + 1 rows
    end = min(stop, n)
    return (
        values_within(arrays.commands[b, start:stop], bound)
        & values_within(arrays.tilt[b, start:stop], bound)
        & values_within(arrays.state[b, start:stop], bound)
        & values_within(arrays.slot_distance[b, start:end], bound)
        & values_within(arrays.velocity_distance[b, start:end], bound)
        & values_within(arrays.yaw_error[b, start:end], bound)
        & values_within(arrays.rewards[b, start:end], bound)
    )
