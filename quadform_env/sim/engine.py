r"""The engine protocol and its two implementations: the numpy reference and the compiled one.

A :class:`~quadform_env.sim.team.Team` holds one engine and never asks which one it is. Both
run the stages of :mod:`quadform_env.sim.stages` in the same order on the team's
:class:`~quadform_env.sim.buffers.TeamArrays`, and give the same numbers to ~1e-12:

- :class:`NumpyEngine`: each stage's numpy twin over the whole batch (readable, slow);
- :class:`CompiledEngine`: one compiled call per control step that runs the compiled stages in
  sequence (the "fused step"), threaded above
  :data:`~quadform_env._numba.PARALLEL_THRESHOLD` quadrotors per call.

Both support every operation. :func:`make_engine` resolves ``"auto"``, ``"numba"`` and
``"numpy"`` once, where a team is built.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod

import numpy as np

from quadform_env._compile_lock import first_call
from quadform_env._compile_worker import compiling_alongside
from quadform_env._first_compile import STEP_COMPILE_SECONDS, announcing
from quadform_env._numba import AVAILABLE, COMPILED_ONLY, PARALLEL_THRESHOLD, STEP_SOURCES, batched, njit
from quadform_env.disturbances.builtin import builtin_before_physics
from quadform_env.physics import layout as L
from quadform_env.physics.kernel import (
    BLOCK,
    PLANT_BLOCK,
    PLANT_SCRATCH_SIZE,
    SCRATCH_SIZE,
    load_inner_functions,
    plant_rk4_team_block,
    rigid_rk4_team_block,
    rk4_team_block,
)

from .buffers import StageArrays
from .effects import BEFORE_PHYSICS, LINK, SENSOR, effects_before_physics
from .scenario import PAIRWISE_MAX_AGENTS
from .stages.commands import commands_numpy, commands_teams
from .stages.errors import errors_numpy, errors_teams
from .stages.health import COLLISION, colliding, health_numpy, health_teams
from .stages.links import (
    broadcast_numpy,
    deliver_numpy,
    observe_world_numpy,
    observe_world_teams,
    sensors_and_links_builtin,
    sensors_and_links_teams,
    sensors_and_links_uncached,
)
from .stages.observations import observe_numpy, observe_teams
from .stages.outputs import (
    OUTPUT_CHECK_ROWS,
    outputs_beyond_numpy,
    outputs_within_rows,
    outputs_within_teams,
)
from .stages.physics import physics_numpy, plant_physics_numpy
from .stages.rewards import rewards_numpy, rewards_teams

ENGINES = ("auto", "numba", "numpy")


#: ``mode`` of :meth:`Engine.step` that means the action mode configured in the team's settings.
CONFIGURED_MODE = -1


class Engine(ABC):
    """How a team's control step is computed (see the module docstring)."""

    #: ``numpy`` or ``numba``.
    name: str

    @abstractmethod
    def refresh(self, team, observations: np.ndarray | None = None, fresh_only: bool = False) -> bool:
        """Health, flat outputs, slot errors and law (21) of the current states (after a
        reset), and the observations into ``observations`` (B, N, D) when given; returns
        whether some team has an output beyond the settings' output bound (stage 7). With
        ``fresh_only`` an engine may leave alone the teams that do not start an episode (step
        count > 0) and their rows of ``observations``, which the caller then holds: the refresh
        after a partial reset. The compiled engine recomputes, in each piece of teams, the run
        from its first to its last team that starts one (the others inside the run to the same
        numbers) and skips the rest; the numpy one recomputes all."""

    @abstractmethod
    def step(self, team, actions: np.ndarray, mode: int, observations: np.ndarray | None = None) -> bool:
        """One control step of every team in place: ``actions`` (B, N, 4) float64 in action
        ``mode`` (:data:`CONFIGURED_MODE`: the one in the team's settings) to commands, the RK4
        step, health, errors, rewards and, when ``observations`` (B, N, D) is given (float64 or
        float32), the observations and the baseline law; returns whether some team has an
        output beyond the settings' output bound (stage 7)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def _large_team_collisions(team) -> None:
    """Collisions of teams above the pairwise size, by k-d tree, after the stages."""
    distance = team.scenario.limits.collision_distance
    if distance <= 0.0 or team.num_followers + 1 <= PAIRWISE_MAX_AGENTS:
        return
    arrays = team.arrays
    hit = colliding(arrays.state[..., L.POSITION], distance)
    newly = hit.any(axis=1) & (arrays.termination == 0)
    arrays.agent_flags[:] |= np.where(hit, COLLISION, 0)
    arrays.termination[:] = np.bitwise_or.reduce(arrays.agent_flags, axis=1)
    rewards = team.settings[0]["rewards"]
    if rewards["enabled"] and newly.any():
        arrays.rewards[newly] -= rewards["termination"]


class NumpyEngine(Engine):
    """The readable reference: every stage's numpy twin, in order."""

    name = "numpy"

    def refresh(self, team, observations=None, fresh_only: bool = False) -> bool:
        arrays, scenario, settings = team.arrays, team.scenario, team.settings
        health_numpy(arrays, scenario, settings)
        errors_numpy(arrays, scenario, settings, team.reference_terms())
        _large_team_collisions(team)
        self._sensors_links_observations(team, False, observations)
        return self._beyond(team, observations)

    def step(self, team, actions, mode, observations=None) -> bool:
        arrays, scenario, settings, effects = team.arrays, team.scenario, team.settings, team.effects
        if mode == CONFIGURED_MODE:
            mode = int(settings[0]["actions"]["mode"])
        arrays.time[:] += team.scenario.control_period
        arrays.steps[:] += 1
        commands_numpy(actions, mode, arrays, settings)
        if effects is None:
            physics_numpy(arrays, scenario)
        else:
            effects.world.force[:] = 0.0
            effects.numpy_stages(BEFORE_PHYSICS, arrays, settings)
            self._physics(arrays, scenario, effects.world)
        health_numpy(arrays, scenario, settings)
        errors_numpy(arrays, scenario, settings, team.reference_terms())
        rewards_numpy(arrays, settings)
        _large_team_collisions(team)
        self._sensors_links_observations(team, True, observations)
        return self._beyond(team, observations)

    @staticmethod
    def _physics(arrays, scenario, world) -> None:
        """The RK4 step: of each team's plant where ``world.plant_on`` says so, else of the nominal model."""
        plant = world.plant_on
        if not plant.any():
            physics_numpy(arrays, scenario)
            return
        if plant.all():
            plant_physics_numpy(arrays, scenario, world)
            return
        before, thrust = arrays.state.copy(), world.rotor_thrust.copy()
        physics_numpy(arrays, scenario)
        nominal = arrays.state.copy()
        arrays.state[:] = before
        plant_physics_numpy(arrays, scenario, world)
        arrays.state[~plant] = nominal[~plant]
        world.rotor_thrust[~plant] = thrust[~plant]

    @staticmethod
    def _beyond(team, observations) -> bool:
        bound = float(team.settings[0]["limits"]["output_bound"])
        return bool(outputs_beyond_numpy(team.arrays, observations, bound).any())

    @staticmethod
    def _sensors_links_observations(team, advance: bool, observations) -> None:
        arrays, scenario, settings, effects = team.arrays, team.scenario, team.settings, team.effects
        if effects is None or not effects.link_world:
            if observations is not None:
                observe_numpy(arrays, scenario, settings, team.layout, observations)
            return
        world = effects.world
        fresh = world.fresh.copy()
        world.active[:] = fresh | advance
        world.noise[world.active] = 0.0
        effects.numpy_stages((SENSOR,), arrays, settings)
        broadcast_numpy(arrays, world, fresh, advance)
        if advance:
            world.link_received[:] = True
        effects.numpy_stages((LINK,), arrays, settings)
        deliver_numpy(world, team.links, fresh, advance)
        if observations is not None:
            observe_world_numpy(arrays, scenario, settings, team.layout, world, team.links, observations)


#: Agents per call of a stage in the fused step (whole teams: at least one). A stage runs once
#: per range of teams, not once per team: binding the team's arrays to a function's arguments
#: takes a reference to each of them, atomically (about 0.4 µs per stage and call, more than a
#: small team's work); large teams still get a piece, and a thread, each.
PIECE_AGENTS = 256


def _prepare_teams():
    sources = STEP_SOURCES

    @njit(cache=True, **COMPILED_ONLY)
    def prepare_teams(lo, hi, actions, mode, arrays, settings):
        """Teams ``lo`` … ``hi − 1`` before physics: the clock by one control period, the step count
        by one, the states kept as the previous ones (for the rollback of stage 3), and the
        commands from the actions (numpy twin: the first lines of :meth:`NumpyEngine.step`). A
        function of its own, called from the fused step's loop: written inline in the threaded
        loop, numba's parallel transform dropped the clock's writes. Cached on its own, keyed by
        the step's sources, for the compile worker (:mod:`quadform_env._compile_worker`)."""
        sources  # noqa: B018 - part of the cache key
        agents = arrays.state.shape[1]
        for b in range(lo, hi):
            arrays.time[b] += settings[0].dt
            arrays.steps[b] += 1
            for a in range(agents):  # element-wise: an array assignment compiles its shape error path
                for j in range(L.STATE_DIM):
                    arrays.previous[b, a, j] = arrays.state[b, a, j]
        commands_teams(lo, hi, actions, mode, arrays, settings)

    return prepare_teams


prepare_teams = _prepare_teams()


@njit(**COMPILED_ONLY)
def rk4_teams(teams, count, arrays, dt, substeps, settings, scratch):
    """The nominal model's RK4 step of the ``count`` teams listed first in ``teams``, in blocks
    of :data:`~quadform_env.physics.kernel.BLOCK` quadrotors that span teams."""
    quadrotors = count * arrays.state.shape[1]
    for start in range(0, quadrotors, BLOCK):
        stop = min(quadrotors, start + BLOCK)
        physics = settings[0].physics
        rk4_team_block(arrays.state, arrays.commands, teams, start, stop, dt, substeps, physics, scratch)


@njit(**COMPILED_ONLY)
def plant_rk4_teams(teams, count, arrays, world, dt, substeps, settings, scratch):
    """The plant's RK4 step of the ``count`` teams listed first in ``teams`` (their own mass,
    inertia, force and rotors in ``world``), in blocks of
    :data:`~quadform_env.physics.kernel.PLANT_BLOCK`: the teams with a rotor model on some
    quadrotor through :func:`~quadform_env.physics.kernel.plant_rk4_team_block`, the others
    (a wind, a force, a mass or inertia mismatch) through the lanes without rotors,
    :func:`~quadform_env.physics.kernel.rigid_rk4_team_block` (the same numbers without the
    rotor model's work: the `wind` world's plant part 1.07× of the nominal call against 1.19×
    at B = 256), each kind in one call per block however they interleave."""
    state, commands, rotor_on = arrays.state, arrays.commands, world.rotor_on  # see broadcast_teams
    agents = state.shape[1]
    turning, rigid = np.empty(count, dtype=np.int64), np.empty(count, dtype=np.int64)
    count_turning, count_rigid = 0, 0
    for t in range(count):
        b = teams[t]
        rotors = False
        for a in range(agents):
            rotors |= rotor_on[b, a]
        if rotors:
            turning[count_turning] = b
            count_turning += 1
        else:
            rigid[count_rigid] = b
            count_rigid += 1
    physics = settings[0].physics
    for start in range(0, count_turning * agents, PLANT_BLOCK):
        stop = min(count_turning * agents, start + PLANT_BLOCK)
        plant_rk4_team_block(state, world, commands, turning, start, stop, dt, substeps, physics, scratch)
    for start in range(0, count_rigid * agents, PLANT_BLOCK):
        stop = min(count_rigid * agents, start + PLANT_BLOCK)
        rigid_rk4_team_block(state, world, commands, rigid, start, stop, dt, substeps, physics, scratch)


@njit(**COMPILED_ONLY)
def split_teams(flags, gate, lo, hi, on, off):
    """The teams of ``lo`` … ``hi − 1`` with ``gate and flags[b]`` listed in ``on``, the others
    in ``off`` (int64, each at least ``hi − lo`` long), in order; returns both counts. The fused
    step then runs each kind of team in one call per stage, however the kinds interleave: a
    call per run of teams of one kind took 0.5 ms of a 1.2 ms step of 256 teams under the
    ``robust`` mixture, whose draw per episode interleaves them (each call binds the team's
    arrays and the world, a reference to each of their arrays)."""
    count_on, count_off = 0, 0
    for b in range(lo, hi):
        if gate and flags[b]:
            on[count_on] = b
            count_on += 1
        else:
            off[count_off] = b
            count_off += 1
    return count_on, count_off


@njit(inline="always")
def observe_by_kind(lo, hi, on, off, gate, arrays, settings, links, world, observations, with_age):
    """Observations of teams ``lo`` … ``hi − 1``: those with ``gate and world.links_on[b]`` from
    what their sensors and links deliver, the others from the true flat vectors (``on`` and
    ``off``: work space of :func:`split_teams`); returns how many teams have an observation
    beyond the output bound."""
    linked, plain = split_teams(world.links_on, gate, lo, hi, on, off)
    flagged = 0
    if linked:
        flagged += observe_world_teams(on, linked, arrays, settings, links, world, observations, with_age)
    if plain:
        flagged += observe_teams(off, plain, arrays, settings, links, observations, with_age)
    return flagged


#: Digest of the sources the fused step compiles in (see :func:`quadform_env._numba.source_digest`).
SOURCES = STEP_SOURCES


@njit(inline="always")
def _piece_range(arrays, fresh_only, lo, hi):
    """The teams of the piece ``lo`` … ``hi − 1`` its stages run over: all of them, or in a
    refresh with ``fresh_only`` (the refresh after a partial reset, whose caller keeps the
    other teams' observations: :meth:`CompiledEngine.refresh`) the run from its first to its
    last team that starts an episode (step count 0), and none (``lo`` … ``lo − 1``) when no team
    of it does. A team inside the run that does not start one is recomputed from its state, to
    what its last step made of it."""
    if not fresh_only:
        return lo, hi
    first, last = hi, lo - 1
    for b in range(lo, hi):
        if arrays.steps[b] == 0:
            first = min(first, b)
            last = b
    if last < first:
        return lo, lo
    return first, last + 1


@njit(**COMPILED_ONLY)
def _step_sizes(arrays, settings, mode, advance):
    """What both forms of the fused step start from: teams B, agents per team, teams per piece
    (:data:`PIECE_AGENTS` agents, at least one team), pieces, the action mode (the configured
    one for :data:`CONFIGURED_MODE`), the control period [s], the RK4 substeps and the output
    bound."""
    batch, agents = arrays.state.shape[0], arrays.state.shape[1]
    per_piece = max(1, PIECE_AGENTS // agents)  # teams per call of a stage
    pieces = (batch + per_piece - 1) // per_piece
    if advance and mode == CONFIGURED_MODE:
        mode = settings[0].actions.mode
    s = settings[0]
    return batch, agents, per_piece, pieces, mode, s.dt, s.substeps, s.limits.output_bound


def _fused_step_nominal(loop, parallel):
    sources = SOURCES

    @njit(cache=True, parallel=parallel)
    def fused_step_nominal(
        arrays, settings, links, reference, actions, mode, advance, observations, observe, fresh_only
    ):  # fmt: skip
        """The control step of B nominal teams of at most :data:`PIECE_AGENTS` agents: the piece
        form of :func:`fused_step_pieces` without effects, a world or their data (ten
        arguments instead of fourteen: the call unboxes a few dozen arrays fewer, which is a
        third of a small team's step)."""
        sources  # noqa: B018 - part of the cache key
        batch, _, per_piece, pieces, mode, dt, substeps, bound = _step_sizes(arrays, settings, mode, advance)
        flagged = 0  # teams whose observations or outputs are beyond the output bound
        for piece in loop(pieces):
            lo = piece * per_piece
            lo, hi = _piece_range(arrays, fresh_only, lo, min(batch, lo + per_piece))
            teams = np.arange(lo, hi)
            if advance:
                prepare_teams(lo, hi, actions, mode, arrays, settings)
                rk4_teams(teams, hi - lo, arrays, dt, substeps, settings, np.empty(SCRATCH_SIZE))
            health_teams(lo, hi, arrays, settings)
            errors_teams(lo, hi, arrays, settings, links, reference)
            if advance:
                rewards_teams(lo, hi, arrays, settings)
            if observe:
                flagged += observe_teams(teams, hi - lo, arrays, settings, links, observations, False)
            if not outputs_within_teams(arrays, bound, lo, hi):
                flagged += 1
        return flagged > 0

    return fused_step_nominal


def _fused_step_pieces(loop, parallel, cache=True):
    sources = SOURCES

    @njit(cache=cache, parallel=parallel)
    def fused_step_pieces(
        arrays, settings, links, reference, actions, mode, advance, observations, observe, step_data, extra,
        link_world, with_age, fresh_only,
    ):  # fmt: skip
        """The control step of B teams of at most :data:`PIECE_AGENTS` agents in one call:
        every stage of a piece of teams in turn (commands, the effects before physics, physics,
        health, errors, rewards, sensors and links, observations, the output check), so that a
        piece's arrays (about 0.2 MB) stay in the core's cache from one stage to the next
        instead of the whole batch's streaming through memory once per stage.

        One specialisation serves every world: ``step_data`` (a
        :class:`~quadform_env.sim.step_data.StepData`: the world and the built-in effects' data,
        :func:`~quadform_env.disturbances.builtin.staged_data`, in one argument) is always
        there; a team's RK4 step integrates its plant where ``world.plant_on`` says so
        (else the nominal model's); ``link_world`` says whether the world has sensor or link
        effects, and a team observes through them where ``world.links_on`` says so (else its
        observations are the true flat vectors, as they would arrive); ``extra`` holds the
        data of effects outside the built-in layout (empty but for user effects); ``with_age``:
        the observations carry link ages; ``fresh_only``: see :func:`_piece_range`."""
        sources  # noqa: B018 - part of the cache key
        batch, _, per_piece, pieces, mode, dt, substeps, bound = _step_sizes(arrays, settings, mode, advance)
        flagged = 0  # teams whose observations or outputs are beyond the output bound
        for piece in loop(pieces):
            lo = piece * per_piece
            lo, hi = _piece_range(arrays, fresh_only, lo, min(batch, lo + per_piece))
            on, off = np.empty(hi - lo, dtype=np.int64), np.empty(hi - lo, dtype=np.int64)
            world, force, wind = step_data.world, step_data.force, step_data.wind
            noise, loss, switching = step_data.noise, step_data.loss, step_data.switching
            if advance:
                prepare_teams(lo, hi, actions, mode, arrays, settings)
                builtin_before_physics(
                    lo, hi, world, force, wind, StageArrays(arrays.state, arrays.time, arrays.steps), settings
                )
                if not parallel:  # threads cannot take the tuple; the engine keeps its teams serial
                    effects_before_physics(lo, hi, world, extra, arrays, settings)
                plant, nominal = split_teams(world.plant_on, True, lo, hi, on, off)
                if nominal:
                    rk4_teams(off, nominal, arrays, dt, substeps, settings, np.empty(SCRATCH_SIZE))
                if plant:
                    plant_rk4_teams(on, plant, arrays, world, dt, substeps, settings, np.empty(PLANT_SCRATCH_SIZE))
            health_teams(lo, hi, arrays, settings)
            errors_teams(lo, hi, arrays, settings, links, reference)
            if advance:
                rewards_teams(lo, hi, arrays, settings)
            if link_world:  # the teams that observe through sensors and links this episode
                if parallel:
                    sensors_and_links_builtin(
                        lo, hi, arrays, settings, links, world, noise, loss, switching, None, advance
                    )
                elif cache:  # a constant of the closure: the other call is pruned (see _fused_for)
                    sensors_and_links_teams(
                        lo, hi, arrays, settings, links, world, noise, loss, switching, extra, advance
                    )
                else:
                    sensors_and_links_uncached(
                        lo, hi, arrays, settings, links, world, noise, loss, switching, extra, advance
                    )
            if observe:
                flagged += observe_by_kind(
                    lo, hi, on, off, link_world, arrays, settings, links, world, observations, with_age
                )
            if not outputs_within_teams(arrays, bound, lo, hi):
                flagged += 1
        return flagged > 0

    return fused_step_pieces


def _fused_step_staged(loop, parallel, cache=True):
    sources = SOURCES

    @njit(cache=cache, parallel=parallel)
    def fused_step_staged(
        arrays, settings, links, reference, actions, mode, advance, observations, observe, step_data, extra,
        link_world, with_age, fresh_only,
    ):  # fmt: skip
        """The control step of B teams in one call, each stage over the whole batch in turn
        (teams of more than :data:`PIECE_AGENTS` agents, whose physics and output checks are
        split within a team); the arguments as for :func:`fused_step_pieces`, but a refresh
        recomputes every team whatever ``fresh_only`` says (a large team is its own piece)."""
        sources  # noqa: B018 - part of the cache key
        batch, agents, per_piece, pieces, mode, dt, substeps, bound = _step_sizes(arrays, settings, mode, advance)
        if advance:
            for piece in loop(pieces):
                lo = piece * per_piece
                prepare_teams(lo, min(batch, lo + per_piece), actions, mode, arrays, settings)
            world = step_data.world
            stage = StageArrays(arrays.state, arrays.time, arrays.steps)
            builtin_before_physics(0, batch, world, step_data.force, step_data.wind, stage, settings)  # one thread
            effects_before_physics(0, batch, world, extra, arrays, settings)
            per_team = (agents + PLANT_BLOCK - 1) // PLANT_BLOCK  # blocks of a team (a team's own model)
            everyone = np.arange(batch)  # the teams in order: quadrotor k = b A + a
            for task in loop(batch * per_team):
                b, k = task // per_team, task % per_team
                start = b * agents + k * PLANT_BLOCK
                stop = min((b + 1) * agents, start + PLANT_BLOCK)
                team_world = step_data.world  # inside the loop: see the step data's module
                if team_world.plant_on[b]:
                    plant_scratch = np.empty(PLANT_SCRATCH_SIZE)
                    if team_world.rotor_on[b].any():
                        plant_rk4_team_block(
                            arrays.state, team_world, arrays.commands, everyone, start, stop, dt, substeps,
                            settings[0].physics, plant_scratch,
                        )  # fmt: skip
                    else:
                        rigid_rk4_team_block(
                            arrays.state, team_world, arrays.commands, everyone, start, stop, dt, substeps,
                            settings[0].physics, plant_scratch,
                        )  # fmt: skip
                else:
                    scratch = np.empty(SCRATCH_SIZE)
                    rk4_team_block(
                        arrays.state, arrays.commands, everyone, start, stop, dt, substeps, settings[0].physics,
                        scratch,
                    )  # fmt: skip
        # the threaded step checks a large team's outputs in pieces of its agents, after the loop
        rows = (agents + OUTPUT_CHECK_ROWS - 1) // OUTPUT_CHECK_ROWS if parallel else 1  # pieces per team
        beyond = 0  # teams whose observations or outputs are beyond the output bound
        for piece in loop(pieces):
            lo = piece * per_piece
            hi = min(batch, lo + per_piece)
            health_teams(lo, hi, arrays, settings)
            errors_teams(lo, hi, arrays, settings, links, reference)
            if advance:
                rewards_teams(lo, hi, arrays, settings)
            if not link_world and observe:
                beyond += observe_teams(np.arange(lo, hi), hi - lo, arrays, settings, links, observations, False)
            if rows == 1 and not outputs_within_teams(arrays, bound, lo, hi):  # the last writes are done
                beyond += 1
        if link_world and cache:  # a constant of the closure: the other call is pruned (see _fused_for)
            sensors_and_links_teams(
                0, batch, arrays, settings, links, step_data.world, step_data.noise, step_data.loss,
                step_data.switching, extra, advance,
            )  # fmt: skip
        elif link_world:
            sensors_and_links_uncached(
                0, batch, arrays, settings, links, step_data.world, step_data.noise, step_data.loss,
                step_data.switching, extra, advance,
            )  # fmt: skip
        if link_world and observe:  # what arrives, after the sensor and link stages of every team
            for piece in loop(pieces):
                lo = piece * per_piece
                hi = min(batch, lo + per_piece)
                on, off = np.empty(hi - lo, dtype=np.int64), np.empty(hi - lo, dtype=np.int64)
                beyond += observe_by_kind(
                    lo, hi, on, off, True, arrays, settings, links, step_data.world, observations, with_age
                )
        if rows > 1:
            for task in loop(batch * rows):
                start = (task % rows) * OUTPUT_CHECK_ROWS
                if not outputs_within_rows(arrays, bound, task // rows, start, start + OUTPUT_CHECK_ROWS):
                    beyond += 1
        return beyond > 0

    return fused_step_staged


#: The fused step's forms, each serial and threaded (see :mod:`quadform_env._numba`): a piece
#: of teams through every stage (:data:`fused_step_pieces`: teams of at most
#: :data:`PIECE_AGENTS` agents; :data:`fused_step_nominal` the same without effects, for the
#: nominal world), or each stage over the whole batch (:data:`fused_step_staged`: larger
#: teams, every world). Each has one specialisation for every world of built-in effects. Two
#: functions rather than one with both branches: a team compiles only the form it runs, and
#: numba's threaded form compiles each of its loops as a function of its own that links every
#: stage it calls (the first step of 128 teams compiled for 51 s with both forms in one function).
fused_step_nominal = batched(_fused_step_nominal)
fused_step_pieces = batched(_fused_step_pieces)
fused_step_staged = batched(_fused_step_staged)
_uncached: dict = {}


def _runs_staged(team) -> bool:
    """Whether a team runs the staged form of the fused step (else the piece form)."""
    return team.arrays.state.shape[1] > PIECE_AGENTS


def _runs_nominal(team) -> bool:
    """Whether a team runs the nominal world's form of the fused step (no effects, pieces)."""
    return team.effects is None and not _runs_staged(team)


def fused_step_arguments(
    team, actions, mode, advance: bool, observations, observe: bool, fresh_only: bool = False
) -> tuple:  # fmt: skip
    """The arguments of a team's fused step (its form's signature): the team's arrays, settings,
    links and reference, the step's ``actions`` (B, N, 4) float64, ``mode``, ``advance``, the
    ``observations`` buffer and whether to fill it, unless the team runs the nominal form the
    world and the effects' data (:attr:`~quadform_env.sim.effects.BoundEffects.step_arguments`)
    and whether the observations carry link ages, and last ``fresh_only`` (:func:`_piece_range`)."""
    return _with_world(team, _team_arguments(team, actions, mode, advance, observations, observe)) + (fresh_only,)


def _team_arguments(team, actions, mode, advance: bool, observations, observe: bool) -> tuple:
    """The first nine arguments of :func:`fused_step_arguments`, those of every form."""
    return (
        team.arrays, team.settings, team.links, team.reference_terms(ahead=advance), actions, mode, advance,
        observations, observe,
    )  # fmt: skip


def _with_world(team, args: tuple) -> tuple:
    """The nine arguments of every form and, unless the team runs the nominal form, the world's."""
    if _runs_nominal(team):
        return args
    return args + team.bound.step_arguments + (team.layout.link_age,)


def world_type_of(bound):
    """The numba type of the world the fused step of ``bound`` (its effects) hands its stages
    (a :class:`~quadform_env.sim.step_data.WorldStruct`)."""
    from numba import typeof

    return typeof(bound.step_arguments[0]).field_dict["world"]


def worker_items(team, args: tuple, threaded: bool) -> list:
    """What the compile worker (:mod:`quadform_env._compile_worker`) builds while this process
    compiles the rest of a team's fused step (``args``: the step's first nine arguments, those of
    every form, :func:`fused_step_arguments`; ``threaded``: its threaded form), each function
    with the numba types of the arguments the step calls it with. For the nominal world's step:
    the commands, health, observations and output check (the step's lanes, RK4 and errors
    compile here); for the piece form of a world of built-in effects: the built-in stages before
    physics, the sensor and link path, the observations through the links, the health stage and
    the output check (with the last two, the first process waited for the worker in one run of
    two and finished 2–3 s sooner; with the commands and the plain observations too, it waited
    8–9 s). About half of the compile either way. Empty for the staged form and for effects outside the built-in layout.

    No item may call a fast-math function that numba does not inline (the lanes, the flat
    vectors of the errors stage): loaded from the cache in another process, an item would run
    the copy linked into its own library, which LLVM optimised with it and which rounds
    differently from the one the other callers run (tested: ``tests/test_warmup.py``)."""
    nominal = _runs_nominal(team)
    if not nominal and (_runs_staged(team) or len(team.bound.extra) != 1):
        return []
    from numba import typeof
    from numba.core import types

    from quadform_env._compile_worker import Item

    arrays, settings, links, actions = (typeof(args[k]) for k in (0, 1, 2, 4))
    observations = typeof(args[7])
    index, flag, teams = types.int64, types.boolean, types.Array(types.int64, 1, "C")
    if nominal:
        stages = "quadform_env.sim.stages."
        return [
            Item("quadform_env.sim.engine", "prepare_teams", (index, index, actions, index, arrays, settings)),
            Item(stages + "health", "health_teams", (index, index, arrays, settings)),
            Item(stages + "observations", "observe_teams",
                 (teams, index, arrays, settings, links, observations, types.literal(False))),
            Item(stages + "outputs", "outputs_within_teams", (arrays, types.float64, index, index)),
        ]  # fmt: skip
    bound = team.bound
    force, wind, noise, loss, switching = (typeof(data) for data in bound._staged)
    stage = typeof(StageArrays(team.arrays.state, team.arrays.time, team.arrays.steps))
    world = world_type_of(bound)
    # the threaded step's threads call the stages without the tuple of other effects
    sensors, effects = (
        ("sensors_and_links_builtin", types.none) if threaded else ("sensors_and_links_teams", typeof(bound.extra))
    )
    builtin, stages = "quadform_env.disturbances.builtin", "quadform_env.sim.stages."
    return [
        Item(builtin, "builtin_before_physics", (index, index, world, force, wind, stage, settings)),
        Item(stages + "links", sensors,
             (index, index, arrays, settings, links, world, noise, loss, switching, effects, flag)),
        Item(stages + "links", "observe_world_teams",
             (teams, index, arrays, settings, links, world, observations, flag)),
        Item(stages + "health", "health_teams", (index, index, arrays, settings)),
        Item(stages + "outputs", "outputs_within_teams", (arrays, types.float64, index, index)),
    ]  # fmt: skip


def _fused_for(bound, staged: bool):
    """The form of the fused step to call, cached, or, for effects outside the built-in layout
    that may not be cached (see :func:`~quadform_env.sim.effects.register_effect`), compiled
    once per process. The uncached form calls the uncached twin of the sensor and link stage
    (:data:`~quadform_env.sim.stages.links.sensors_and_links_uncached`), chosen by the form's
    ``cache``, a constant of its closure (a dispatcher held in the closure would enter numba's
    cache key, which then differed in every process: the cached form was never found)."""
    if bound.cacheable:
        return fused_step_staged if staged else fused_step_pieces
    if staged not in _uncached:
        factory = _fused_step_staged if staged else _fused_step_pieces
        _uncached[staged] = batched(functools.partial(factory, cache=False))
    return _uncached[staged]


#: Attribute of a team holding its compiled entry points (dropped when the team is pickled).
COMPILED_ENTRIES = "_compiled_entries"


def _array_kind(array: np.ndarray) -> tuple:
    """What numba's type of ``array`` depends on: dtype, dimensions, and the flags (layout,
    alignment, writeability; the flag word holds a few more, which only split the key)."""
    return array.dtype.num, array.ndim, array.flags.num


def _entry_point(kernel, args):
    """The compiled overload of ``kernel`` for exactly the types of ``args`` (the dispatcher
    itself when there is none)."""
    signature = tuple(kernel.typeof_pyval(arg) for arg in args)
    overload = kernel.overloads.get(signature)
    return getattr(overload, "entry_point", None) or kernel


def describe_step(bound, threaded: bool) -> str:
    """What the fused step of a team is, in words, for the first-compile line: the nominal
    world's (``bound`` None), the one for every world of built-in effects, or one for the
    effects outside that layout (their types), and whether it is the threaded form."""
    form = f"threaded: {PARALLEL_THRESHOLD} quadrotors or more per call" if threaded else "serial"
    if bound is None:
        return f"the environment step (the nominal world; {form})"
    extra = []
    for effect, data in zip(bound.effects, bound.data, strict=True):
        if any(data is other for other in bound.extra[1:]) and type(effect).__name__ not in extra:
            extra.append(type(effect).__name__)
    world = "every world of built-in effects" if not extra else "a world with " + ", ".join(extra)
    return f"the environment step ({world}; {form})"


class CompiledEngine(Engine):
    """The compiled stages in one call per control step (numba)."""

    name = "numba"

    def __init__(self) -> None:
        if not AVAILABLE:
            raise RuntimeError("the compiled engine needs numba: pip install numba")

    def _run(self, team, actions, mode, advance, observations, fresh_only=False) -> bool:
        arrays, bound = team.arrays, team.bound
        observe = observations is not None
        if not observe:
            observations = team.no_observations
        # Every argument but the observations has the same numba type at every call of a team
        # (the team hands over float64 C-contiguous actions): after the first call through the
        # dispatcher, call the compiled overload directly, which skips typing its arguments
        # (about 10 µs for eighteen, a third of a small step).
        entries = team.__dict__.get(COMPILED_ENTRIES)
        if entries is None:
            entries = team.__dict__[COMPILED_ENTRIES] = {}
        key = _array_kind(observations)
        entry = entries.get(key)
        if entry is None:
            staged, nominal = _runs_staged(team), _runs_nominal(team)
            quadrotors = arrays.state.shape[0] * arrays.state.shape[1]
            # effects outside the built-in layout run their stages in the piece loop: serial
            threaded = quadrotors >= PARALLEL_THRESHOLD and (staged or len(bound.extra) == 1)
            kernel = (fused_step_nominal if nominal else _fused_for(bound, staged)).pick(
                PARALLEL_THRESHOLD if threaded else 0
            )
            what = functools.partial(describe_step, None if nominal else bound, threaded)
            seconds = STEP_COMPILE_SECONDS["nominal" if nominal else "effects", "threaded" if threaded else "serial"]
            args = _team_arguments(team, actions, mode, advance, observations, observe)
            # one process of the machine compiles it; others wait, then load; the line if one compiles;
            # the compile worker
            with (
                first_call(kernel, args, what),
                announcing(what, seconds, kernel),
                compiling_alongside(worker_items(team, args, threaded)),
            ):
                args = _with_world(team, args) + (fresh_only,)  # (the step data's constructor compiles here)
                # before the fused step loads: see its docstring
                load_inner_functions(world_type=None if nominal else world_type_of(bound), fused_step=True)
                beyond = kernel(*args)
            entries[key] = _entry_point(kernel, args)
        else:
            beyond = entry(*fused_step_arguments(team, actions, mode, advance, observations, observe, fresh_only))
        _large_team_collisions(team)
        return beyond

    def refresh(self, team, observations=None, fresh_only: bool = False) -> bool:
        return self._run(team, team.no_actions, 0, False, observations, fresh_only)

    def step(self, team, actions, mode, observations=None) -> bool:
        return self._run(team, actions, mode, True, observations)


def make_engine(engine: str | Engine = "auto") -> Engine:
    """An engine from its name (``auto`` takes the compiled one when numba is installed)."""
    if isinstance(engine, Engine):
        return engine
    if engine not in ENGINES:
        raise ValueError(f"unknown backend {engine!r}; choose one of {list(ENGINES)}")
    if engine == "numpy" or (engine == "auto" and not AVAILABLE):
        return NumpyEngine()
    return CompiledEngine()
