r"""B teams of a scenario, stepped together, with the per-step quantities computed once.

State of all teams: ``(B, N + 1, 14)`` with the leader last. A :class:`Team` holds an engine
(:mod:`quadform_env.sim.engine`: the compiled one, or the numpy reference) and the arrays it
works on (:class:`~quadform_env.sim.buffers.TeamArrays`). Each control step, in the order of
:mod:`quadform_env.sim.stages`:

1. the followers' commands r_i (B, N, 4) come in (from a law, or from a policy's actions);
2. all B (N + 1) quadrotors advance by one control period in one physics call, the leader
   with the command of law (21) computed at the end of the previous step;
3. health, flat outputs, slot errors and termination flags (:class:`StepQuantities`), rewards
   and observations are computed once; everything else reads them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadform_env._validation import check_count, check_memory, check_seed
from quadform_env.control.leader import ReferenceDraw, ReferenceMixture
from quadform_env.physics import layout as L

from .buffers import LinkTables, ReferenceTerms, TeamArrays, allocate
from .effects import BoundEffects, team_rows
from .engine import COMPILED_ENTRIES, CONFIGURED_MODE, ENGINES, Engine, make_engine
from .observation import ObservationLayout
from .obstacles import PATH_INTERVAL, TeamObstacles
from .scenario import Scenario
from .settings import step_settings
from .stages.commands import DIRECT
from .stages.health import Termination
from .streams import MAX_SEED, Streams

BACKENDS = ENGINES

#: Bytes of one stored number, for the size estimate of a batch of teams (about three
#: observation buffers and a hundred-odd state, flat-output and command entries per agent).
BYTES_PER_AGENT_VALUE = 8


@dataclass(frozen=True)
class StepQuantities:
    """Per-step quantities of B teams, computed once per step (views of the team's arrays,
    updated in place by every step).

    Attributes:
        slot_error: (B, N, 3) p_i − p_L − d_iL [m].
        slot_distance: (B, N) ‖slot_error‖ [m].
        velocity_distance: (B, N) ‖ṗ_i − ṗ_L‖ [m/s].
        yaw_error: (B, N) ψ_i − ψ_L wrapped to [−π, π) [rad].
        tilt: (B, N + 1) arccos(cos φ cos θ) [rad].
        agent_termination: (B, N + 1) :class:`Termination` bits per agent.
        termination: (B,) OR of the team's agent bits (team-wide events included).
    """

    slot_error: np.ndarray
    slot_distance: np.ndarray
    velocity_distance: np.ndarray
    yaw_error: np.ndarray
    tilt: np.ndarray
    agent_termination: np.ndarray
    termination: np.ndarray


class Team:
    """``batch_size`` independent teams of ``scenario``.

    Args:
        scenario: the task's physics, graph, formation, leader and limits.
        batch_size: number of teams B.
        backend: ``auto`` (the compiled engine when numba is installed), ``numba``, ``numpy``
            or an :class:`~quadform_env.sim.engine.Engine`. Both engines give the same numbers
            to ~1e-12.

    Attributes (after :meth:`reset`):
        engine: the :class:`~quadform_env.sim.engine.Engine`.
        arrays: the :class:`~quadform_env.sim.buffers.TeamArrays` the engine works on.
        settings: the :data:`~quadform_env.sim.settings.STEP_RECORD` (one record).
        state: (B, N + 1, 14) quadrotor states, leader last.
        flat: (B, N + 1, 14) flat vectors [p, ṗ, p̈, p''', ψ, ψ̇].
        time: (B,) time since each team's reset [s].
        steps: (B,) control steps since each team's reset.
        follower_commands: (B, N, 4) the followers' last applied commands.
        leader_command: (B, 4) the leader's command for the coming step (law (21)).
        quantities: :class:`StepQuantities` of the current state.
        beyond_bound: whether some team's last step, reset or refresh returned a number beyond the output bound.
    """

    def __init__(self, scenario: Scenario, batch_size: int = 1, backend: str | Engine = "auto") -> None:
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
        self.scenario = scenario
        self.engine = make_engine(backend)
        self.batch_size = check_count(batch_size, "batch_size")
        n = self.num_followers = scenario.num_followers
        observation_size = ObservationLayout(scenario.topology.max_degree, link_age=True).size
        check_memory(
            BYTES_PER_AGENT_VALUE * self.batch_size * (n + 1) * (3 * observation_size + 120),
            f"{self.batch_size} team(s) of {n} followers",
        )
        self.arrays: TeamArrays = allocate(self.batch_size, n)
        self.settings = step_settings(scenario)
        topology = scenario.topology
        #: read-only, like the topology's own tables, and so at every call: see kernel_array
        self.links = LinkTables(
            *(
                _read_only(np.ascontiguousarray(table))
                for table in (topology.neighbour_index, topology.neighbour_weight, topology.leader_access)
            ),
            _read_only(np.ascontiguousarray(scenario.formation.offsets, dtype=np.float64)),
        )
        #: the effects' data and world, in every world (the fused step's arguments)
        self.bound = BoundEffects(scenario.disturbances, scenario, self.batch_size)
        #: the scenario's disturbances with their data, or None in the nominal world
        self.effects = self.bound if scenario.disturbances else None
        self.layout = ObservationLayout(
            topology.max_degree, link_age=self.effects is not None and self.effects.link_age
        )
        a = self.arrays
        self.quantities = StepQuantities(
            a.slot_error, a.slot_distance, a.velocity_distance, a.yaw_error, a.tilt, a.agent_flags, a.termination
        )
        self.no_actions = np.zeros((self.batch_size, n, L.INPUT_DIM))  #: placeholder actions of a refresh
        self.no_observations = np.zeros((1, 1, self.layout.size))  #: placeholder when no observations are asked
        #: each team's stream: its seed, episode and step (see :mod:`~quadform_env.sim.streams`)
        self.streams = Streams(self.batch_size, self.bound.world.stream_seed, self.bound.world.stream_episode)
        self._seeded = np.zeros(self.batch_size, dtype=bool)
        self._reference_cache: ReferenceTerms | None = None
        #: a ReferenceMixture's draw (option and angle per team), or None
        self.reference_draw: ReferenceDraw | None = None
        if isinstance(scenario.leader.reference, ReferenceMixture):
            self.reference_draw = ReferenceDraw(np.zeros(self.batch_size, dtype=np.int64), np.zeros(self.batch_size))
        #: the teams' obstacles (:mod:`~quadform_env.sim.obstacles`), or None in free space
        self.obstacles: TeamObstacles | None = None
        if scenario.obstacles is not None:
            self.obstacles = TeamObstacles(scenario.obstacles, scenario.obstacle_sensing, self.batch_size, n + 1)
        self._ready = False
        self.beyond_bound = False

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop(COMPILED_ENTRIES, None)  # compiled functions: found again at the first call
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        for table in self.links:  # read-only again (a copied array is writeable): see kernel_array
            table.flags.writeable = False

    # ------------------------------------------------------------------ views
    @property
    def backend(self) -> str:
        """``numba`` or ``numpy``: the engine's name."""
        return self.engine.name

    @property
    def state(self) -> np.ndarray:
        return self.arrays.state

    @property
    def flat(self) -> np.ndarray:
        return self.arrays.flat

    @property
    def time(self) -> np.ndarray:
        return self.arrays.time

    @property
    def steps(self) -> np.ndarray:
        return self.arrays.steps

    @property
    def follower_commands(self) -> np.ndarray:
        return self.arrays.commands[:, :-1]

    @property
    def leader_command(self) -> np.ndarray:
        return self.arrays.commands[:, -1]

    @property
    def rewards(self) -> np.ndarray:
        """(B, N) rewards of the last step (zero unless the task enabled them)."""
        return self.arrays.rewards

    @property
    def nonfinite(self) -> np.ndarray:
        """(B,) teams whose integration blew up since their reset (their last finite state is kept)."""
        return self.arrays.nonfinite

    # ------------------------------------------------------------------ lifecycle
    def reset(
        self, seed=None, teams=None, observations: np.ndarray | None = None, others_current: bool = False
    ) -> np.ndarray:  # fmt: skip
        """Draw new initial states for ``teams`` (indices or a boolean mask; default all) and
        recompute the derived quantities of every team (and the observations, when a buffer is
        given); returns the indices of the teams reset (sorted, int64).

        ``others_current``: the rows of ``observations`` of the teams not reset hold their
        current observations (the buffer the last step filled), and nothing of theirs changed
        since (their states, the last step within the output bound): the engine may then leave
        those teams alone (:meth:`~quadform_env.sim.engine.Engine.refresh` with ``fresh_only``;
        the compiled one recomputes, in each piece of teams, only the run from the first to the
        last team that starts an episode, which makes a partial reset of one team of 256 refresh
        that team instead of 256).

        Each team draws from its own stream (:mod:`~quadform_env.sim.streams`), keyed by its seed
        and episode:

        - ``seed`` an int s: team b (its index in the batch) gets the seed s + b and starts
          episode 0, as a single team reset with seed s + b (Gymnasium's ``SyncVectorEnv``
          seeds sub-environment b with s + b);
        - ``seed`` a sequence: one seed per team reset, in the order of the sorted indices;
        - ``seed`` None: each team reset starts its next episode; a team never seeded gets a
          seed from fresh entropy.

        Raises:
            ValueError: a seed that is negative or above 2**64 − 1 (s + b included), or a sequence
                of the wrong length; the message names ``seed``.
        """
        index = np.arange(self.batch_size) if teams is None else np.flatnonzero(_as_mask(teams, self.batch_size))
        fresh_only = others_current and teams is not None and self._ready and not self.beyond_bound
        if index.size == 0 and self._ready:
            if observations is not None:  # nothing to draw, but the buffer is to be filled
                self.beyond_bound = self.engine.refresh(self, observations, fresh_only)
            return index
        self._seed_streams(seed, index)
        sc, a = self.scenario, self.arrays
        rows = team_rows(index)
        a.time[rows] = 0.0
        a.steps[rows] = 0
        a.commands[rows, :-1] = 0.0
        a.own_part[rows] = 0.0
        a.rewards[rows] = 0.0
        a.nonfinite[rows] = False
        self.streams.steps[rows] = 0
        mixture = self.reference_draw is not None
        for b in index.tolist():
            rng = self.streams.reset_generator(b)
            a.state[b] = sc.initial_state.sample(rng, sc.formation, sc.params, (1,))[0]
            if mixture:
                drawn = self.scenario.leader.reference.draw(rng, 1)
                self.reference_draw.choice[b], self.reference_draw.angle[b] = drawn.choice[0], drawn.angle[0]
            if self.effects is not None:
                self.effects.reset(rng, np.array([b]), self.arrays)
            if self.obstacles is not None:
                self.obstacles.reset(b, rng, self.reference_path(b), a.state[b, :, L.POSITION])
        a.previous[rows] = a.state[rows]
        self._ready = True
        self.beyond_bound = self.engine.refresh(self, observations, fresh_only)
        self._check_obstacles()
        return index

    def _seed_streams(self, seed, index: np.ndarray) -> None:
        """Seeds and episode numbers of the teams ``index`` about to reset (see :meth:`reset`)."""
        streams = self.streams
        if seed is None:
            fresh = index[~self._seeded[index]]
            if fresh.size:
                base = int(np.random.SeedSequence().generate_state(1, np.uint64)[0]) >> 1
                streams.seeds[fresh] = np.uint64(base) + fresh.astype(np.uint64)
                streams.episodes[fresh] = -1
                self._seeded[fresh] = True
            streams.episodes[index] += 1
            return
        if isinstance(seed, (list, tuple, np.ndarray)):
            seeds = [check_seed(value, f"seed[{k}]") for k, value in enumerate(seed)]
            if len(seeds) != index.size:
                raise ValueError(f"seed must hold one seed per team reset ({index.size}), got {len(seeds)}")
            if any(value is None for value in seeds):
                raise ValueError("seed must hold int seeds >= 0, not None")
        else:
            first = check_seed(seed)
            seeds = [first + int(b) for b in index]
        if seeds and max(seeds) > MAX_SEED:
            raise ValueError(f"seed must be at most 2**64 - 1 for every team (seed + team index), got {max(seeds)}")
        streams.seeds[index] = np.array(seeds, dtype=np.uint64)
        streams.episodes[index] = 0
        self._seeded[index] = True

    def refresh(self, observations: np.ndarray | None = None) -> StepQuantities:
        """Recompute the derived quantities of the current states (after changing them by
        hand) and, when a buffer (B, N, D) is given, the observations."""
        if not self._ready:
            raise RuntimeError("call reset() before refreshing the team")
        self.beyond_bound = self.engine.refresh(self, observations)
        self._check_obstacles()
        return self.quantities

    def step(self, actions: np.ndarray, observations: np.ndarray | None = None) -> StepQuantities:
        """One control step with normalised ``actions`` (B, N, 4) in the configured action mode
        (see :mod:`~quadform_env.sim.stages.commands`; any real dtype, used as float64);
        observations into ``observations`` (B, N, D), float64 or float32."""
        return self._step(kernel_array(actions), CONFIGURED_MODE, observations)

    def advance(self, follower_commands: np.ndarray, observations: np.ndarray | None = None) -> StepQuantities:
        """Apply (B, N, 4) follower commands [m/s⁴, rad/s²] and the leader's law for one
        control period (the direct simulation of a law); observations into ``observations``."""
        commands = kernel_array(follower_commands)
        if commands.shape != (self.batch_size, self.num_followers, L.INPUT_DIM):
            raise ValueError(
                f"follower_commands must have shape {(self.batch_size, self.num_followers, L.INPUT_DIM)}, "
                f"got {commands.shape}"
            )
        return self._step(commands, DIRECT, observations)

    def _step(self, actions, mode, observations) -> StepQuantities:
        if not self._ready:
            raise RuntimeError("call reset() before stepping the team")
        if self.effects is not None and self.effects.draws_in_python:
            self.streams.steps[:] = self.arrays.steps + 1
            self.effects.draw(self.streams, self.time + self.scenario.control_period)
        self.beyond_bound = self.engine.step(self, actions, mode, observations)
        self._check_obstacles()
        return self.quantities

    def _check_obstacles(self) -> None:
        """With obstacles: every agent's distances and clearance, and ``Termination.OBSTACLE`` on
        the agents inside one (and their teams)."""
        if self.obstacles is None:
            return
        a = self.arrays
        inside = self.obstacles.update(a.state[:, :, L.POSITION], a.time)
        if inside.any():
            a.agent_flags[inside] |= int(Termination.OBSTACLE)
            a.termination[inside.any(axis=1)] |= int(Termination.OBSTACLE)

    def reference_path(self, b: int) -> np.ndarray:
        """(T, 3) positions of team ``b``'s leader reference at the times 0, PATH_INTERVAL, … up to
        the horizon, at the leader's altitude (what obstacle layouts are placed along)."""
        sc = self.scenario
        times = np.arange(0.0, sc.horizon + PATH_INTERVAL / 2, PATH_INTERVAL)
        reference = sc.leader.reference
        if self.reference_draw is not None:
            draw = ReferenceDraw(
                np.full(times.shape, self.reference_draw.choice[b]), np.full(times.shape, self.reference_draw.angle[b])
            )
            xy = reference.xy_terms(times, sc.leader.gains, draw=draw)[1][:, 0]
        elif hasattr(reference, "derivatives"):
            xy = reference.derivatives(times)[:, 0]
        else:  # a reference without a path: its feedback target, or where the leader starts
            xy = reference.xy_terms(times, sc.leader.gains)[1][:, 0]
        path = np.empty((times.size, 3))
        path[:, :2] = xy
        path[:, 2] = sc.leader.altitude
        return path

    # ------------------------------------------------------------------- derived
    def reference_terms(self, ahead: bool = False) -> ReferenceTerms:
        """The leader reference's terms at the current times, or with ``ahead`` at the end of
        the coming step (time + control period), where a step evaluates law (21) (cached when
        time-invariant)."""
        if self._reference_cache is not None:
            return self._reference_cache
        leader = self.scenario.leader
        extra = {} if self.reference_draw is None else {"draw": self.reference_draw}
        time = self.time + self.scenario.control_period if ahead else self.time
        ff, ref, lam = (kernel_array(term) for term in leader.reference.xy_terms(time, leader.gains, **extra))
        terms = ReferenceTerms(ff, ref, lam)
        if leader.reference.time_invariant:
            self._reference_cache = terms
        return terms


def kernel_array(values) -> np.ndarray:
    """``values`` as the fused step takes a per-call array: float64, C-contiguous and writeable
    (a copy when it is not). numba types a read-only array apart from a writeable one, so a
    read-only input (a one-team broadcast of a constant reference, an array a user froze) would
    compile the step once more, 8 – 40 s; the team's link tables, read-only, stay so."""
    array = np.ascontiguousarray(values, dtype=np.float64)
    return array if array.flags.writeable else array.copy()


def _read_only(array: np.ndarray) -> np.ndarray:
    """``array`` if it is read-only, else a read-only copy."""
    if array.flags.writeable:
        array = array.copy()
        array.flags.writeable = False
    return array


def _as_mask(teams, batch_size: int) -> np.ndarray:
    teams = np.asarray(teams)
    if teams.dtype == bool:
        if teams.shape != (batch_size,):
            raise ValueError(f"team mask must have shape ({batch_size},), got {teams.shape}")
        return teams
    if teams.size and (not np.issubdtype(teams.dtype, np.integer) or teams.min() < 0 or teams.max() >= batch_size):
        raise ValueError(f"team indices must be integers in 0 … {batch_size - 1}, got {teams.tolist()}")
    mask = np.zeros(batch_size, dtype=bool)
    mask[teams.astype(np.int64)] = True
    return mask


__all__ = ["BACKENDS", "StepQuantities", "Team", "Termination"]
