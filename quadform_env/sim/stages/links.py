r"""The robust world's sensors and links: what each agent measures, broadcasts and receives.

Runs after the rewards, before the observations, and only with effects
(:mod:`quadform_env.sim.effects`; the nominal world packs the true flat vectors directly):

1. the sensor effects add their measurement errors to ``world.noise``;
2. :func:`broadcast_teams`: each agent measures ``measured = flat + noise`` and broadcasts the
   message [measured flat vector, last command] into its history of the last D messages;
3. the link effects mark the links that are down (``link_up``) and the packets that are lost
   (``link_received``), and set each link's delay in steps (``link_delay``);
4. :func:`deliver_teams`: every live link that received this step holds the message its source
   broadcast ``link_delay`` steps ago, with that age; a lost packet keeps the last message
   (hold-last-value) and its age grows by one step; a team that starts an episode fills its
   history with its first message (age 0).

The observation (:func:`observe_world_teams`) then holds the follower's own measurement and
what each live link holds, and the baseline law acts on exactly that.
"""

from __future__ import annotations

import numpy as np

from quadform_env._numba import COMPILED_ONLY, STEP_SOURCES, literal_unroll, njit
from quadform_env.control.consensus import Neighbourhood, consensus_command, consensus_terms
from quadform_env.control.kernels import FEEDFORWARD, NO_LAW, PRINTED, consensus_law, consensus_law_terms
from quadform_env.disturbances.builtin import builtin_links, builtin_sensors
from quadform_env.physics import layout as L
from quadform_env.sim.buffers import StageArrays

from .. import observation as O
from ..effects import LINK, SENSOR, effect_stage, static_links
from .commands import GAINS
from .observations import _pack_link
from .outputs import OBSERVATION_CHECK_ROWS, values_within

_LAW_NAMES = {FEEDFORWARD: "feedforward", PRINTED: "printed"}


def link_sources(links) -> np.ndarray:
    """(N, S) the agent each link slot listens to: the leader (index N) in slot 0, then the
    neighbour slots (padding points at the follower itself)."""
    n = links.index.shape[0]
    return np.concatenate([np.full((n, 1), n, dtype=np.int64), np.asarray(links.index, dtype=np.int64)], axis=1)


def link_weights(links) -> np.ndarray:
    """(N, S) the weight of each link slot: H_a^i in slot 0, a_ij in the neighbour slots."""
    return np.concatenate([np.asarray(links.access)[:, None], np.asarray(links.weight)], axis=1)


# --------------------------------------------------------------------------- numpy twins
def broadcast_numpy(arrays, world, fresh: np.ndarray, advance: bool) -> None:
    """numpy twin of :func:`broadcast_teams` for the teams in the mask ``fresh`` (first
    message of an episode) and, if ``advance``, all the others."""
    message = np.concatenate([arrays.flat + world.noise, arrays.commands], axis=-1)
    world.measured[:] = np.where((fresh | advance)[:, None, None], message[..., : L.FLAT_SIZE], world.measured)
    depth = world.history.shape[0]
    if advance:
        stepping = ~fresh
        world.head[stepping] = (world.head[stepping] + 1) % depth
        rows = np.flatnonzero(stepping)
        world.history[world.head[rows], rows] = message[rows]
    world.history[:, fresh] = message[fresh]


def deliver_numpy(world, links, fresh: np.ndarray, advance: bool) -> None:
    """numpy twin of :func:`deliver_teams`."""
    sources, depth = link_sources(links), world.history.shape[0]
    b = np.arange(world.head.size)[:, None, None]
    slot = (world.head[:, None, None] - world.link_delay) % depth
    delayed = world.history[slot, b, sources[None]]  # (B, N, S, 18)
    take = world.link_received & world.link_up & advance
    world.link_message[:] = np.where(take[..., None], delayed, world.link_message)
    world.link_age[:] = np.where(take, world.link_delay, world.link_age + (1 if advance else 0))
    rows = np.flatnonzero(fresh)[:, None, None]
    world.link_message[fresh] = world.history[world.head[rows], rows, sources[None]]
    world.link_age[fresh] = 0
    if world.check_leader_reachable[0]:
        world.leader_reachable[:] = leader_reachable_numpy(world.link_up, sources)
    world.fresh[:] = False


def leader_reachable_numpy(up: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """(B,) Lemma 1 (completed) on the live links ``up`` (B, N, S): every follower receives the
    leader's information through a chain of live links."""
    batch, n = up.shape[0], up.shape[1]
    reached = np.zeros((batch, n + 1), dtype=bool)
    reached[:, n] = True
    for _ in range(n):
        hears = (up & reached[np.arange(batch)[:, None, None], sources[None]]).any(axis=2)
        new = reached[:, :n] | hears
        if np.array_equal(new, reached[:, :n]):
            break
        reached[:, :n] = new
    return reached[:, :n].all(axis=1)


def world_neighbourhood(world, links, layout, dt: float):
    """(Neighbourhood (B, N), own commands (B, N, 4), ages (B, N, S) [s]) of what arrives."""
    n = links.index.shape[0]
    weights = link_weights(links)[None] * world.link_up
    message = world.link_message
    own = world.measured[:, :n]
    own_shifted = own.copy()
    own_shifted[..., :3] -= links.offsets
    other = message[..., : L.FLAT_SIZE].copy()
    offsets = np.concatenate([np.zeros((n, 1, 3)), np.asarray(links.offsets)[links.index]], axis=1)  # (N, S, 3)
    other[..., :3] -= offsets
    relative = np.where((weights > 0.0)[..., None], other - own_shifted[..., None, :], 0.0)
    command = np.where((weights > 0.0)[..., None], message[..., L.FLAT_SIZE :], 0.0)
    view = Neighbourhood(
        own=own,
        neighbour_weight=weights[..., 1:],
        neighbour_relative=relative[..., 1:, :],
        neighbour_command=command[..., 1:, :],
        leader_weight=weights[..., 0],
        leader_relative=relative[..., 0, :],
        leader_command=command[..., 0, :],
    )
    ages = np.where(weights > 0.0, world.link_age * dt, 0.0)
    return view, ages


def observe_world_numpy(arrays, scenario, settings, layout, world, links, obs) -> None:
    """numpy twin of :func:`observe_world_teams` for all B teams."""
    n = links.index.shape[0]
    view, ages = world_neighbourhood(world, links, layout, scenario.control_period)
    layout.pack(view, arrays.commands[:, :n], out=obs, ages=ages if layout.link_age else None)
    variant = int(settings[0]["law"]["variant"])
    if variant != NO_LAW:
        arrays.baseline[:] = consensus_command(view, scenario.gains, _LAW_NAMES[variant])
        if int(settings[0]["actions"]["mode"]) == GAINS:
            arrays.law_terms[:] = consensus_terms(view, scenario.gains)


# ------------------------------------------------------------------------ compiled stages
def _sensors_and_links(serial, cache=True):
    sources = STEP_SOURCES
    # (numba names a cache index after the function's first line: this line moved it, so that an
    # index written before sensors_and_links_uncached, which may hold such overloads, is not read)

    @njit(cache=cache, **COMPILED_ONLY)
    def sensors_and_links_teams(lo, hi, arrays, settings, links, world, noise, loss, switching, effects, advance):
        """Steps 1 – 4 of the module docstring for the teams of ``lo`` … ``hi − 1`` that step or
        start an episode and observe through sensors and links this episode (``world.links_on``),
        which it marks in ``world.active`` (numpy twin:
        :meth:`~quadform_env.sim.engine.NumpyEngine` runs the numpy twins in this order): each
        step over the whole range before the next, the built-in stages (``noise``, ``loss``,
        ``switching``: their data) and then, in the serial form, each stage of the other
        ``effects`` called once for it (see :func:`~quadform_env.sim.effects.effects_before_physics`).
        A team's steps touch only its own rows, so this order gives the numbers of one team at a
        time. Cached on its own, keyed by the step's sources, for the compile worker
        (:mod:`quadform_env._compile_worker`)."""
        sources  # noqa: B018 - part of the cache key
        errors, active, received = world.noise, world.active, world.link_received
        agents = errors.shape[1]
        n, slots = received.shape[1], received.shape[2]
        for b in range(lo, hi):
            stepping = (advance or world.fresh[b]) and world.links_on[b]
            active[b] = stepping
            if stepping:
                for a in range(agents):
                    for j in range(L.FLAT_SIZE):
                        errors[b, a, j] = 0.0
        stage = StageArrays(arrays.state, arrays.time, arrays.steps)  # what the built-in stages read
        builtin_sensors(lo, hi, world, noise, stage, settings)
        if serial:
            for effect in literal_unroll(effects):  # a constant slot, as in effects_before_physics
                effect_stage(effect, SENSOR, lo, hi, world, arrays, settings)
        broadcast_teams(lo, hi, arrays, world, advance)
        if advance:
            for b in range(lo, hi):
                if not active[b]:
                    continue
                for i in range(n):
                    for s in range(slots):
                        received[b, i, s] = True
        builtin_links(lo, hi, world, loss, switching, stage, settings)
        if serial:
            for effect in literal_unroll(effects):
                effect_stage(effect, LINK, lo, hi, world, arrays, settings)
        deliver_teams(lo, hi, world, links, advance)

    return sensors_and_links_teams


#: The sensor and link stages of a range of teams: with the effects outside the built-in layout
#: (``serial``), and without them (for the threaded step, whose threads cannot take their tuple).
sensors_and_links_teams = _sensors_and_links(True)
sensors_and_links_builtin = _sensors_and_links(False)
#: The serial form for effects that may not be cached (the fused step compiled once per process
#: for them calls it): numba's cache index of a function records the argument types of each of
#: its overloads, and a process loads the whole index, so an overload cached over such an
#: effect's data made every later process that could not import its module fail to load
#: :data:`sensors_and_links_teams` (``ModuleNotFoundError``, in the first step of any world
#: with sensor or link effects).
sensors_and_links_uncached = _sensors_and_links(True, cache=False)


@njit(**COMPILED_ONLY)
def broadcast_teams(lo, hi, arrays, world, advance):
    """Measurements and the broadcast of the teams of ``lo`` … ``hi − 1`` marked in
    ``world.active`` (numpy twin: :func:`broadcast_numpy`). The world's arrays are bound to
    local names once (here and in the other stages that take the world): the fused step hands
    the world as a ``StructRef`` (:class:`~quadform_env.sim.step_data.WorldStruct`), whose
    fields the compiler reloads from memory at each use inside a loop that writes arrays."""
    flat, commands, noise, measured, history = arrays.flat, arrays.commands, world.noise, world.measured, world.history
    head, fresh, active = world.head, world.fresh, world.active
    agents, depth = flat.shape[1], history.shape[0]
    for b in range(lo, hi):
        if not active[b]:
            continue
        if not fresh[b]:
            head[b] = (head[b] + 1) % depth
        newest = head[b]
        for a in range(agents):
            for j in range(L.FLAT_SIZE):
                value = flat[b, a, j] + noise[b, a, j]
                measured[b, a, j] = value
                history[newest, b, a, j] = value
            for j in range(L.INPUT_DIM):
                history[newest, b, a, L.FLAT_SIZE + j] = commands[b, a, j]
        if fresh[b]:
            for d in range(depth):
                if d != newest:
                    for a in range(agents):
                        for j in range(history.shape[3]):
                            history[d, b, a, j] = history[newest, b, a, j]


@njit(**COMPILED_ONLY)
def deliver_teams(lo, hi, world, links, advance):
    """What each link of the teams of ``lo`` … ``hi − 1`` marked in ``world.active`` holds after
    this step (numpy twin: :func:`deliver_numpy`)."""
    link_up, received, delay, message = world.link_up, world.link_received, world.link_delay, world.link_message
    age, history, head, fresh, index = world.link_age, world.history, world.head, world.fresh, links.index
    n, slots = link_up.shape[1], link_up.shape[2]
    depth, size = history.shape[0], message.shape[3]
    check_reachable = world.check_leader_reachable[0]
    reached = np.empty(n + 1, dtype=np.bool_)  # work space of Lemma 1
    for b in range(lo, hi):
        starting = fresh[b]
        if not world.active[b]:
            continue
        for i in range(n):
            for s in range(slots):
                source = n if s == O.LEADER_SLOT else index[i, s - 1]
                if starting:
                    row, late = head[b], 0
                elif advance and link_up[b, i, s] and received[b, i, s]:
                    late = delay[b, i, s]
                    row = (head[b] - late) % depth
                else:
                    if advance:
                        age[b, i, s] += 1
                    continue
                for j in range(size):
                    message[b, i, s, j] = history[row, b, source, j]
                age[b, i, s] = late
        if check_reachable:
            world.leader_reachable[b] = leader_reachable_team(b, link_up, index, reached)
        fresh[b] = False


@njit(**COMPILED_ONLY)
def leader_reachable_team(b, link_up, index, reached):
    """Lemma 1 on the live links of team ``b`` (numpy twin: :func:`leader_reachable_numpy`):
    ``link_up`` (B, N, S) ``world.link_up``, ``index`` (N, M) the neighbour of each slot
    (``links.index``), ``reached`` (N + 1,) bool work space. It takes these two arrays and not
    the world and the links: it runs once per team and step, and a call takes a reference to
    each array of its arguments."""
    n, slots = link_up.shape[1], link_up.shape[2]
    for i in range(n):
        reached[i] = False
    reached[n] = True
    changed = True
    while changed:
        changed = False
        for i in range(n):
            if reached[i]:
                continue
            for s in range(slots):
                source = n if s == O.LEADER_SLOT else index[i, s - 1]
                if link_up[b, i, s] and reached[source]:
                    reached[i] = True
                    changed = True
                    break
    for i in range(n):
        if not reached[i]:
            return False
    return True


def _observe_world_teams():
    sources = STEP_SOURCES

    @njit(cache=True, **COMPILED_ONLY)
    def observe_world_teams(teams, count, arrays, settings, links, world, obs, with_age):
        """Observations of the ``count`` teams listed first in ``teams`` (int64) from what arrives
        (own measurement, what each live link holds, its age [s] when ``with_age``) and the
        baseline law on them (numpy twin: :func:`observe_world_numpy`). Returns how many of the
        teams have an observation that is not finite or beyond the output bound, checked as they
        are written (as :func:`~.observations.observe_teams` does). Cached on its own, keyed by
        the step's sources, for the compile worker (:mod:`quadform_env._compile_worker`)."""
        sources  # noqa: B018 - part of the cache key
        law, dt, bound = settings[0].law, settings[0].dt, settings[0].limits.output_bound
        link_up, link_age, link_message, measured = world.link_up, world.link_age, world.link_message, world.measured
        # bound to local names once, as in observe_teams
        commands, baseline, law_terms = arrays.commands, arrays.baseline, arrays.law_terms
        access, weights, index, offsets = links.access, links.weight, links.index, links.offsets
        gains_mode = settings[0].actions.mode == GAINS
        n, slots = link_up.shape[1], link_up.shape[2]
        stride = O.LINK_SIZE + (1 if with_age else 0)
        consensus = np.empty(L.FLAT_SIZE)
        feed = np.empty(L.INPUT_DIM)
        own = np.empty(L.FLAT_SIZE)  # a copy (see observations._pack_link)
        command = np.empty(L.INPUT_DIM)
        beyond = 0
        for t in range(count):
            b = teams[t]
            within, checked = True, 0
            for i in range(n):
                messages = link_message[b, i]  # (slots, 18): flat vector and command per link
                for j in range(L.FLAT_SIZE):
                    own[j] = measured[b, i, j]
                    obs[b, i, O.OWN_FLAT_START + j] = own[j]
                    consensus[j] = 0.0
                for j in range(L.INPUT_DIM):
                    obs[b, i, O.OWN_COMMAND_START + j] = commands[b, i, j]
                    feed[j] = 0.0
                k_norm = 0.0
                for s in range(slots):
                    base = O.OWN_SIZE + stride * s
                    if s == O.LEADER_SLOT:
                        weight, source = access[i], n
                    else:
                        weight, source = weights[i, s - 1], index[i, s - 1]
                    if weight > 0.0 and link_up[b, i, s]:
                        _pack_link(
                            obs, b, i, base, weight, messages, messages, s, L.FLAT_SIZE, offsets, source, own,
                            consensus, feed,
                        )  # fmt: skip
                        if with_age:
                            obs[b, i, base + O.LINK_AGE] = link_age[b, i, s] * dt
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

    return observe_world_teams


observe_world_teams = _observe_world_teams()


__all__ = [
    "broadcast_numpy",
    "broadcast_teams",
    "deliver_numpy",
    "deliver_teams",
    "leader_reachable_numpy",
    "observe_world_numpy",
    "observe_world_teams",
    "sensors_and_links_teams",
    "sensors_and_links_uncached",
    "static_links",
]
