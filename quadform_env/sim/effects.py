r"""The extension point of the step: per-step effects of the robust world, one module each.

An **effect** changes one assumption of the nominal world at one *slot* of the step:

=========  ===========================================  ==========================================
slot       when its stage runs                          what it writes (:class:`World`)
=========  ===========================================  ==========================================
force      after the commands, before the RK4 step      ``world.force`` (B, A, 3) [N], zeroed first
plant      after the commands, before the RK4 step      ``world.mass`` (B, A) [kg],
           (and at each episode's reset)                ``world.inertia`` (B, A, 3) [kg m²]
actuator   after the commands, before the RK4 step      the actuator model's parameters
sensor     after the rewards, before the observations   what the agents measure
link       after the sensors, before the observations   what the links deliver
=========  ===========================================  ==========================================

The RK4 stage integrates the *plant* (:func:`~quadform_env.physics.dynamics.plant_model`:
its own mass and inertia, the external force) while the inner loop keeps inverting the
nominal model; without effects the step is the nominal one, bit for bit.

**Adding an effect** is one module with four parts:

1. its parameters: a frozen dataclass subclassing :class:`Effect`, with ``slot`` set,
   validated in ``__post_init__`` (errors name the field), equations and units in the
   docstring;
2. its data: a ``typing.NamedTuple`` of numpy arrays whose first field is ``active`` (B,)
   bool (the teams it acts on this episode; its stages skip the others), plus its parameters,
   per-episode values and state, each an array per team. :meth:`Effect.bind` allocates it
   for a team batch and :meth:`Effect.reset` fills the rows of the teams that start an
   episode, one team at a time, with per-episode draws from that team's generator. Per-step
   random numbers come from the team's stream (:mod:`~quadform_env.sim.streams`): a compiled
   stage calls :func:`~quadform_env.sim.streams.team_draws` with the team's key
   (``world.stream_seed[b]``, ``world.stream_episode[b]``), its step ``arrays.steps[b]`` and
   the effect's purpose word (a ``purpose`` (1,) uint64 field of its data, which the team
   fills), and its numpy twin :func:`~quadform_env.sim.streams.draws_numpy`; or, simpler and
   slower, :meth:`Effect.draw` fills the data from Python before each step;
3. its numpy reference, :meth:`Effect.numpy_stage` (whole batch), and its compiled stage, an
   ``@njit`` function ``stage(data, b, world, arrays, settings)`` for team ``b`` whose docstring
   names its numpy twin (or, registered with ``teams=True``, ``stage(data, lo, hi, world,
   arrays, settings)`` for teams ``lo`` … ``hi − 1``, which saves a call per team: see
   :func:`register_effect`);
4. one registration: ``register_effect(MyEffect, MyData, stage)``.

Then ``Scenario(disturbances=(MyEffect(...),))`` (or the env option ``disturbances``) runs it
inside the fused step, and an agreement test compares the two engines on the same draws.
``tests/effect_example.py`` is a worked example (linear aerodynamic drag) with its test in
``tests/test_engine.py``.

How the fused step calls it. The built-in effects
(:data:`quadform_env.disturbances.builtin.BUILTIN`) share one layout, one data tuple per type
for every world, so every world of built-in effects runs one specialisation of the fused step
and the threaded step hands their stages, called by name, to its threads (see
:class:`BoundEffects`). The other effects (a new type, or a second effect of one type in a
world) form a tuple, unrolled at compile time (``numba.literal_unroll``), on one thread;
:func:`effect_stage` is overloaded once per registered data type,
so each call compiles to a direct call of that effect's stage for a range of teams (no
dispatch at run time). A team batch with a new combination of effect types compiles the fused
step once for it (cached on disk like every kernel).
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from quadform_env._numba import AVAILABLE, COMPILED_ONLY, literal_unroll, njit
from quadform_env.physics import layout as L

from .streams import purpose

SLOTS = ("force", "plant", "actuator", "sensor", "link")
FORCE, PLANT, ACTUATOR, SENSOR, LINK = range(len(SLOTS))
#: Slots whose stages run before the RK4 step; the others run before the observations.
BEFORE_PHYSICS = (FORCE, PLANT, ACTUATOR)


class World(NamedTuple):
    """What effects write and the stages read, for B teams of A = N + 1 agents (leader last)
    and S = M + 1 link slots per follower (slot 0 the leader).

    Attributes:
        force: (B, A, 3) external force on each agent over the coming step [N] (world frame,
            z down), zeroed before the force stages of every step.
        mass: (B, A) plant mass M_p [kg] (the nominal M unless a plant effect sets it).
        inertia: (B, A, 3) plant inertia (I_xx, I_yy, I_zz)_p [kg m²].
        rotor_on: (B, A) the rotor model is in the loop (see
            :func:`~quadform_env.physics.kernel.rotor_outputs`).
        rotor_arm: (B, A) arm length l [m] of the X configuration.
        rotor_yaw: (B, A) yaw torque per unit thrust k_m [m].
        rotor_min, rotor_max: (B, A) per-rotor thrust bounds [N].
        rotor_lag: (B, A) first-order motor time constant τ_m [s] (0: no lag).
        rotor_efficiency: (B, A, 4) fraction of its commanded thrust each rotor delivers.
        rotor_thrust: (B, A, 4) the rotors' thrusts [N] (state when τ_m > 0).
        noise: (B, A, 14) measurement error of each agent's flat vector this step, zeroed
            before the sensor stages.
        measured: (B, A, 14) what each agent measures of its flat vector (flat + noise): its
            own observation and what it broadcasts.
        history: (D, B, A, 18) the last D broadcast messages [measured flat, command].
        head: (B,) index of the newest message in ``history``.
        link_delay: (B, N, S) steps by which each link's data are late.
        link_up: (B, N, S) the link exists this step (static links unless switching).
        link_received: (B, N, S) the link delivered this step (unless a packet was lost).
        link_message: (B, N, S, 18) the data each link holds (hold-last-value).
        link_age: (B, N, S) steps since that data was broadcast.
        fresh: (B,) teams that start an episode: their histories fill with the first message.
        active: (B,) teams whose sensor and link stages run now (stepping, or fresh; in the
            compiled step only those with ``links_on``): numpy stages apply to these only.
        check_leader_reachable: (1,) whether to evaluate :attr:`leader_reachable` each step.
        leader_reachable: (B,) Lemma 1 (completed) holds for the links up now: every
            follower receives the leader's information through live links.
        plant_on: (B,) the team's world has a force, plant or actuator effect this episode: its
            RK4 step integrates the plant (else the nominal model's, which is faster).
        links_on: (B,) the team's world has a sensor or link effect this episode: it observes
            through the sensor and link stages (else its observations are the true flat
            vectors, with link ages 0 where the layout has them).
        stream_seed: (B,) uint64 each team's seed, stream_episode: (B,) int64 its episode: the
            key of its per-step draws (:mod:`~quadform_env.sim.streams`; the counter's step is
            the team's step count, ``arrays.steps``).
    """

    force: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    rotor_on: np.ndarray
    rotor_arm: np.ndarray
    rotor_yaw: np.ndarray
    rotor_min: np.ndarray
    rotor_max: np.ndarray
    rotor_lag: np.ndarray
    rotor_efficiency: np.ndarray
    rotor_thrust: np.ndarray
    noise: np.ndarray
    measured: np.ndarray
    history: np.ndarray
    head: np.ndarray
    link_delay: np.ndarray
    link_up: np.ndarray
    link_received: np.ndarray
    link_message: np.ndarray
    link_age: np.ndarray
    fresh: np.ndarray
    active: np.ndarray
    check_leader_reachable: np.ndarray
    leader_reachable: np.ndarray
    plant_on: np.ndarray
    links_on: np.ndarray
    stream_seed: np.ndarray
    stream_episode: np.ndarray


#: Length of a broadcast message: the measured flat vector and the last command.
MESSAGE_SIZE = L.FLAT_SIZE + L.INPUT_DIM


def make_world(scenario, batch_size: int, history_depth: int = 1) -> World:
    """A nominal :class:`World`: no force, the nominal plant, ideal rotors, perfect links."""
    n = scenario.num_followers
    agents, slots = n + 1, scenario.topology.max_degree + 1
    b = batch_size
    world = World(
        force=np.zeros((b, agents, 3)),
        mass=np.zeros((b, agents)),
        inertia=np.zeros((b, agents, 3)),
        rotor_on=np.zeros((b, agents), dtype=np.bool_),
        rotor_arm=np.zeros((b, agents)),
        rotor_yaw=np.zeros((b, agents)),
        rotor_min=np.zeros((b, agents)),
        rotor_max=np.zeros((b, agents)),
        rotor_lag=np.zeros((b, agents)),
        rotor_efficiency=np.ones((b, agents, 4)),
        rotor_thrust=np.zeros((b, agents, 4)),
        noise=np.zeros((b, agents, L.FLAT_SIZE)),
        measured=np.zeros((b, agents, L.FLAT_SIZE)),
        history=np.zeros((max(1, int(history_depth)), b, agents, MESSAGE_SIZE)),
        head=np.zeros(b, dtype=np.int64),
        link_delay=np.zeros((b, n, slots), dtype=np.int64),
        link_up=np.zeros((b, n, slots), dtype=np.bool_),
        link_received=np.ones((b, n, slots), dtype=np.bool_),
        link_message=np.zeros((b, n, slots, MESSAGE_SIZE)),
        link_age=np.zeros((b, n, slots), dtype=np.int64),
        fresh=np.zeros(b, dtype=np.bool_),
        active=np.zeros(b, dtype=np.bool_),
        check_leader_reachable=np.zeros(1, dtype=np.bool_),
        leader_reachable=np.ones(b, dtype=np.bool_),
        plant_on=np.zeros(b, dtype=np.bool_),
        links_on=np.zeros(b, dtype=np.bool_),
        stream_seed=np.zeros(b, dtype=np.uint64),
        stream_episode=np.zeros(b, dtype=np.int64),
    )
    reset_world(world, scenario, np.arange(b))
    return world


def static_links(scenario) -> np.ndarray:
    """(N, S) the links of the topology: slot 0 where the follower hears the leader, slot
    s ≥ 1 where neighbour slot s − 1 holds a link."""
    topology = scenario.topology
    return np.concatenate([(topology.leader_access > 0.0)[:, None], topology.neighbour_weight > 0.0], axis=1)


def team_rows(teams: np.ndarray):
    """The rows of ``teams`` (an index array) to index the per-team arrays with: a slice for one
    team (a team reset), whose basic indexing takes a fifth of the time of an index array and
    keeps the leading axis of length 1; the array itself for several."""
    return slice(teams[0], teams[0] + 1) if teams.size == 1 else teams


def reset_world(world: World, scenario, teams: np.ndarray, links: np.ndarray | None = None) -> None:
    """The nominal world for ``teams`` (an index array, or :func:`team_rows` of one), before their effects draw theirs;
    ``links``: the scenario's :func:`static_links`, when the caller holds them."""
    params = scenario.params
    world.force[teams] = 0.0
    world.mass[teams] = params.mass
    world.inertia[teams] = (params.inertia_xx, params.inertia_yy, params.inertia_zz)
    world.rotor_on[teams] = False
    world.rotor_efficiency[teams] = 1.0
    world.noise[teams] = 0.0
    world.link_delay[teams] = 0
    world.link_up[teams] = static_links(scenario) if links is None else links
    world.link_received[teams] = True
    world.link_age[teams] = 0
    world.fresh[teams] = True
    world.leader_reachable[teams] = True
    world.plant_on[teams] = False
    world.links_on[teams] = False


class Effect(ABC):
    """Base of every effect: subclasses are frozen dataclasses (see the module docstring)."""

    #: One of :data:`SLOTS`.
    slot: ClassVar[str]
    #: Whether the team must evaluate Lemma 1 on its live links every step (switching links).
    checks_leader_reachable: ClassVar[bool] = False

    def history_depth(self, scenario) -> int:
        """How many past broadcasts the links must keep (1 + the largest delay in steps)."""
        return 1

    def _derived(self, key, make):
        """``make()`` the first time this effect is asked for ``key``, the same object after: what
        a reset derives from the effect's fixed parameters (filters, rows of constants), made
        once. An effect is a frozen dataclass; the values live beside its fields, outside its
        equality and hash."""
        cache = self.__dict__.setdefault("_derived_values", {})
        value = cache.get(key)
        if value is None:
            value = cache[key] = make()
        return value

    @abstractmethod
    def bind(self, scenario, batch_size: int) -> tuple:
        """The effect's data (a NamedTuple of arrays) for ``batch_size`` teams of ``scenario``;
        raise ``ValueError`` naming the field when the parameters do not fit the team."""

    def reset(self, data: tuple, rng: np.random.Generator, teams: np.ndarray, world: World, arrays, scenario) -> None:  # noqa: B027
        """Per-episode draws and state of ``teams`` (index array, the teams it is active on)
        at their reset, after their initial states are drawn (default: none). A team reset
        calls it for one team at a time, with that team's per-episode generator ``rng``."""

    def draw(self, data: tuple, streams, purpose: int, time: np.ndarray) -> None:  # noqa: B027
        """Per-step random numbers, drawn before each step at the teams' times ``time`` (B,)
        [s] (the end of the coming step), the same for both engines (default: none).

        Draw them from the teams' streams (:class:`~quadform_env.sim.streams.Streams`:
        ``streams.normals(purpose + d, data.active, buffer)`` or ``streams.uniforms(...)``, with
        d = 0, 1, … one per kind of draw, below 256), for the teams of ``data.active``: the
        stages skip the others. ``purpose`` names this effect in the team's world, so a team's
        draws do not depend on the other teams of the batch, nor on when they reset."""

    @abstractmethod
    def numpy_stage(self, data: tuple, world: World, arrays, settings: np.ndarray) -> None:
        """The numpy reference of the compiled stage, for the whole batch."""


# data type -> (effect class, slot code, compiled stage, cacheable, stage takes a range of teams)
_REGISTRY: dict[type, tuple[type, int, object, bool, bool]] = {}


def register_effect(effect_type: type, data_type: type, stage, cache: bool | None = None, teams: bool = False) -> None:
    """Register ``stage`` as the compiled stage of effects of ``effect_type``, whose
    :meth:`Effect.bind` returns ``data_type`` tuples.

    ``stage(data, b, world, arrays, settings)`` runs team ``b``; with ``teams=True`` it is
    ``stage(data, lo, hi, world, arrays, settings)`` and runs teams ``lo`` … ``hi − 1`` in one
    call. The fused step calls a stage for a range of teams; a per-team stage is called once
    per team of it, and each call binds the data, the world and the team's arrays to its
    arguments, taking a reference to each (the ``robust`` mixture's force stages per team took
    1.2 ms a step of 256 teams on one thread, over ranges 0.04 ms), so the package's own stages
    take ranges. A sensor or link stage acts only on the teams with ``world.active[b]`` set
    (stepping, or starting an episode, in a world with sensor or link effects this episode,
    ``world.links_on``): a per-team one is called for those only, a range one
    must skip the others. Force, plant and actuator stages act on every team of the range.
    Either kind skips the teams its data's ``active`` leaves out.

    ``cache``: whether the fused step compiled for this effect may be cached on disk. numba's
    cache index records the argument types, so every later process that loads it must be able
    to import ``data_type``'s module; the default caches effects of this package only, and
    compiles a fused step with other effects once per process. Pass ``True`` for an effect in
    an installed package.
    """
    if not (isinstance(effect_type, type) and issubclass(effect_type, Effect)):
        raise TypeError(f"effect_type must be an Effect subclass, got {effect_type!r}")
    if getattr(effect_type, "slot", None) not in SLOTS:
        raise ValueError(
            f"{effect_type.__name__}.slot must be one of {SLOTS}, got {getattr(effect_type, 'slot', None)!r}"
        )
    if not (isinstance(data_type, type) and issubclass(data_type, tuple) and hasattr(data_type, "_fields")):
        raise TypeError(f"data_type must be a typing.NamedTuple class, got {data_type!r}")
    if not isinstance(teams, bool):
        raise TypeError(f"teams must be True or False, got {teams!r}")
    if data_type in _REGISTRY:
        raise ValueError(f"{data_type.__name__} is already registered for {_REGISTRY[data_type][0].__name__}")
    code = SLOTS.index(effect_type.slot)
    if cache is None:
        cache = data_type.__module__.split(".")[0] == __name__.split(".")[0]
    _REGISTRY[data_type] = (effect_type, code, stage, bool(cache), teams)
    if AVAILABLE:
        _overload_stage(data_type, code, stage, teams)


def cacheable(data: tuple) -> bool:
    """Whether a fused step over these effect data may be cached on disk (see :func:`register_effect`)."""
    return all(_REGISTRY[type(item)][3] for item in data)


def effect_stage(data, slot, lo, hi, world, arrays, settings):
    """Run the stage of the effect whose data is ``data`` for teams ``lo`` … ``hi − 1`` if it
    belongs to ``slot`` (see :func:`register_effect` for which teams a stage acts on).

    Compiled code resolves this at compile time (one overload per registered data type); this
    Python body serves numba-free runs."""
    _, code, stage, _, teams = _REGISTRY[type(data)]
    if slot != code:
        return
    if teams:
        stage(data, lo, hi, world, arrays, settings)
        return
    for b in range(lo, hi):
        if code < SENSOR or world.active[b]:
            stage(data, b, world, arrays, settings)


def _overload_stage(data_type, code, stage, teams) -> None:
    from numba import types
    from numba.extending import overload

    @overload(effect_stage, inline="always")
    def _effect_stage(data, slot, lo, hi, world, arrays, settings):
        if not (isinstance(data, types.BaseNamedTuple) and data.instance_class is data_type):
            return None
        if stage is no_stage:

            def run(data, slot, lo, hi, world, arrays, settings):
                pass

        elif teams:

            def run(data, slot, lo, hi, world, arrays, settings):
                if slot == code:
                    stage(data, lo, hi, world, arrays, settings)

        else:  # a per-team stage; in the sensor and link slots (code is a constant) for the active teams

            def run(data, slot, lo, hi, world, arrays, settings):
                if slot == code:
                    for b in range(lo, hi):
                        if code < SENSOR or world.active[b]:
                            stage(data, b, world, arrays, settings)

        return run


@njit(**COMPILED_ONLY)
def effects_before_physics(lo, hi, world, effects, arrays, settings):
    """Teams ``lo`` … ``hi − 1`` before the RK4 step, after the built-in stages (which zero the
    forces): every force, plant and actuator stage of the effects outside the built-in layout
    over the range, in slot order. One unrolled loop per slot over the
    effects (each slot a constant), each stage called once for the range. Iterating over the
    effect tuple once per team instead took 9.8 ms a step of 256 teams on one thread under the
    ``robust`` mixture, and 1.3 ms under the ``links`` preset, none of whose effects has a stage
    here (once per range: 1.2 ms with per-team stages, 0.007 ms); most likely each item taken
    from the tuple takes a reference to each of its arrays. A team's stages touch only its own
    rows, so this order gives the numbers of one team at a time."""
    for effect in literal_unroll(effects):
        effect_stage(effect, FORCE, lo, hi, world, arrays, settings)
    for effect in literal_unroll(effects):
        effect_stage(effect, PLANT, lo, hi, world, arrays, settings)
    for effect in literal_unroll(effects):
        effect_stage(effect, ACTUATOR, lo, hi, world, arrays, settings)


@njit(inline="always")
def any_active(active, lo, hi):
    """Whether some team of ``lo`` … ``hi − 1`` is set in ``active`` (B,): a range stage returns
    at once when none is, before it allocates its work space (allocations inside the threaded
    step cost more than the stage's loop over inactive teams)."""
    for b in range(lo, hi):
        if active[b]:
            return True
    return False


def no_stage(data, b, world, arrays, settings):
    """The compiled stage of an effect that only sets the world at each reset (the fused step
    calls nothing for it)."""


if AVAILABLE:
    no_stage = njit(no_stage)


@dataclass(frozen=True)
class EpisodeMixture:
    """One of several effect sets per episode, drawn at every reset (the robust task's presets).

    Attributes:
        options: the effect sets; an empty one is the nominal world.
        names: one name per option (reported in the infos as the index of the drawn one).
        weights: the probability of each option (default: uniform).
    """

    options: tuple
    names: tuple
    weights: tuple | None = None

    def __post_init__(self) -> None:
        options = tuple(tuple(option) for option in self.options)
        if not options:
            raise ValueError("EpisodeMixture.options must hold at least one effect set")
        for option in options:
            for effect in option:
                if not isinstance(effect, Effect):
                    raise TypeError(f"EpisodeMixture.options must hold Effect objects, got {type(effect).__name__}")
        names = tuple(str(name) for name in self.names)
        if len(names) != len(options):
            raise ValueError(f"EpisodeMixture needs one name per option: {len(options)} options, {len(names)} names")
        object.__setattr__(self, "options", options)
        object.__setattr__(self, "names", names)
        if self.weights is not None:
            weights = np.asarray(self.weights, dtype=np.float64)
            if weights.shape != (len(options),) or not np.all(np.isfinite(weights)) or np.any(weights < 0):
                raise ValueError(
                    f"EpisodeMixture.weights must be {len(options)} finite numbers >= 0, got {self.weights!r}"
                )
            if weights.sum() <= 0:
                raise ValueError("EpisodeMixture.weights must not all be zero")
            object.__setattr__(self, "weights", tuple(float(w) for w in weights / weights.sum()))


def _occurrence(effects: tuple, membership: np.ndarray, k: int) -> int:
    """How many effects of the type of ``effects[k]`` come before it in a world that holds it."""
    kind = type(effects[k])
    rows = membership[membership[:, k]]
    earlier = [j for j in range(k) if type(effects[j]) is kind]
    return max((int(row[earlier].sum()) for row in rows), default=0)


def all_effects(disturbances) -> tuple:
    """Every effect of ``disturbances`` (effects and the options of an EpisodeMixture)."""
    out = []
    for item in disturbances:
        if isinstance(item, EpisodeMixture):
            out += [effect for option in item.options for effect in option]
        else:
            out.append(item)
    return tuple(out)


class BoundEffects:
    """The effects of a team batch with their data (what :class:`~quadform_env.sim.team.Team` holds).

    ``disturbances`` holds :class:`Effect` objects (active in every episode) and at most one
    :class:`EpisodeMixture` (one of its options per episode).

    **One data layout for every world.** The built-in effects
    (:data:`quadform_env.disturbances.builtin.BUILTIN`) share one layout, :attr:`builtin`: one
    data tuple per built-in type, always present, with every parameter an array per team and an
    ``active`` mask. Each option of a mixture writes its own parameters into the rows of the
    teams that draw it, so every preset, any list of built-in effects and the ``robust``
    mixture run the same compiled step (the nominal world runs a leaner one of its own, which
    takes none of these arrays). :attr:`extra` holds the rest, with their
    own data: effects registered by the user, and a second effect of a built-in type in one
    world (the fused step compiles once more for them).
    """

    def __init__(self, disturbances, scenario, batch_size: int) -> None:
        from quadform_env.disturbances.builtin import BUILTIN, BuiltinData, empty_data, staged_data

        effects, names, weights = [], ("all",), None
        mixtures = [item for item in disturbances if isinstance(item, EpisodeMixture)]
        if len(mixtures) > 1:
            raise ValueError("disturbances may hold at most one EpisodeMixture")
        always = [item for item in disturbances if not isinstance(item, EpisodeMixture)]
        for item in always:
            if not isinstance(item, Effect):
                raise TypeError(f"disturbances must be Effect objects, got {type(item).__name__}")
        effects += always
        membership = [[True] * len(always)]
        if mixtures:
            mixture = mixtures[0]
            names, weights = mixture.names, mixture.weights
            membership = []
            flat = [effect for option in mixture.options for effect in option]
            effects += flat
            for option in mixture.options:
                row = [True] * len(always) + [any(effect is e for e in option) for effect in flat]
                membership.append(row)
        self.effects = tuple(effects)
        self.membership = np.array(membership, dtype=bool).reshape(len(membership), len(self.effects))
        self.names, self.weights = tuple(names), weights
        #: the options' cumulative weights, as numpy's ``Generator.choice`` builds them at each call
        #: (the choice draws its option from them, the same numbers in a fifth of the time)
        self._option_cdf = None
        if weights is not None:
            cumulative = np.cumsum(np.asarray(weights, dtype=np.float64))
            self._option_cdf = cumulative / cumulative[-1]
        self.choice = np.zeros(batch_size, dtype=np.int64)  #: the option drawn for each team
        #: the effects of each option's world (indices into :attr:`effects`), and whether each
        #: acts before the RK4 step (else on the sensors and links)
        self._option_effects = tuple(tuple(np.flatnonzero(row).tolist()) for row in self.membership)
        self._before_physics = tuple(SLOTS.index(effect.slot) in BEFORE_PHYSICS for effect in self.effects)
        occurrences = [_occurrence(self.effects, self.membership, k) for k in range(len(self.effects))]
        in_builtin = [type(effect) in BUILTIN and occurrences[k] == 0 for k, effect in enumerate(self.effects)]
        slots = {}
        for kind in BUILTIN:
            members = [e for k, e in enumerate(self.effects) if in_builtin[k] and type(e) is kind]
            slots[kind] = _merged([_bound(e, scenario, batch_size) for e in members]) if members else None
            if slots[kind] is None:
                slots[kind] = empty_data(kind, scenario, batch_size)
        #: the built-in layout: one data tuple per built-in effect type
        self.builtin = BuiltinData(*(slots[kind] for kind in BUILTIN))
        data, extra = [], []
        for k, effect in enumerate(self.effects):
            if in_builtin[k]:
                data.append(slots[type(effect)])
            else:
                data.append(_bound(effect, scenario, batch_size))
                extra.append(data[-1])
        #: the data each effect writes and its stages read (a built-in slot, or its own)
        self.data = tuple(data)
        #: the data of the effects outside the built-in layout, after a placeholder that runs
        #: nothing (the fused step iterates over it, and numba cannot iterate an empty tuple)
        self.extra = (NOTHING,) + tuple(extra)
        for k, effect in enumerate(self.effects):
            if "purpose" in self.data[k]._fields:
                self.data[k].purpose[0] = purpose(_type_name(effect), occurrences[k])
        #: the purpose word of each effect's per-step draws (its type, and its occurrence among
        #: the effects of its type in a team's world)
        self.purposes = tuple(purpose(_type_name(e), occurrences[k]) for k, e in enumerate(self.effects))
        self.cacheable = cacheable(self.extra)
        depth = max([effect.history_depth(scenario) for effect in self.effects], default=1)
        self.world = make_world(scenario, batch_size, depth)
        self.world.check_leader_reachable[0] = any(effect.checks_leader_reachable for effect in self.effects)
        #: whether the observations carry the age of each link block (any link effect)
        self.link_age = any(effect.slot == "link" for effect in self.effects)
        #: whether what the agents observe goes through sensors and links (any sensor or link
        #: effect); else the observations are the true flat vectors, as in the nominal world
        self.link_world = any(effect.slot in ("sensor", "link") for effect in self.effects)
        self.scenario = scenario
        self._static_links = static_links(scenario)
        self._all_data = tuple(self.builtin) + self.extra[1:]
        # the numpy stages: a built-in type's reads only its data (its parameters are there)
        self._numpy = tuple(
            (SLOTS.index(kind.slot), functools.partial(kind.numpy_stage, None), slots[kind]) for kind in BUILTIN
        ) + tuple(
            (SLOTS.index(e.slot), e.numpy_stage, d)
            for e, d, b in zip(self.effects, self.data, in_builtin, strict=True)
            if not b
        )
        self._drawing = tuple(
            (e, d, w)
            for e, d, w in zip(self.effects, self.data, self.purposes, strict=True)
            if type(e).draw is not Effect.draw
        )
        #: whether some effect draws its per-step numbers in Python (:meth:`Effect.draw`)
        self.draws_in_python = bool(self._drawing)
        self._staged = staged_data(self.builtin)
        #: the data whose active flags a one-team reset clears in Python (the staged ones: see
        #: :func:`~quadform_env.sim.step_data.reset_world_team`)
        self._unstaged = tuple(data for data in self._all_data if not any(data is s for s in self._staged))

    #: Attribute holding the compiled step's arguments (built on first use, dropped by pickle).
    _STEP_ARGUMENTS = "_step_arguments"

    @property
    def step_arguments(self) -> tuple:
        """The fused step's arguments from the world on, the same objects at every call: the
        world and the built-in data in one :class:`~quadform_env.sim.step_data.StepData`, the
        extra effects' data and whether the world observes through sensors and links."""
        arguments = self.__dict__.get(self._STEP_ARGUMENTS)
        if arguments is None:
            from .step_data import pack_step_data

            step_data = pack_step_data(self.world, *self._staged)
            arguments = self.__dict__[self._STEP_ARGUMENTS] = (step_data, self.extra, self.link_world)
        return arguments

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop(self._STEP_ARGUMENTS, None)  # a numba object over these arrays: rebuilt on use
        return state

    def reset(self, rng, teams: np.ndarray, arrays) -> None:
        """The world of ``teams`` (index array) at their reset: the option of the mixture each
        draws, then the per-episode draws of the effects of its world, in the order of
        :attr:`effects` (a team reset calls it for one team at a time)."""
        rows = team_rows(teams)
        if teams.size == 1 and self._STEP_ARGUMENTS in self.__dict__:
            # the world's rows and the staged data's flags in one call, once the compiled step has
            # built its step data (a first reset and the numpy engine compile nothing here)
            from .step_data import reset_world_team

            params = self.scenario.params
            reset_world_team(
                self.step_arguments[0], int(teams[0]), params.mass, params.inertia_xx, params.inertia_yy,
                params.inertia_zz, self._static_links,
            )  # fmt: skip
            cleared = self._unstaged
        else:
            reset_world(self.world, self.scenario, rows, self._static_links)
            cleared = self._all_data
        if len(self.membership) > 1:  # a team reset draws its option as a scalar
            self.choice[rows] = self._choose_one(rng) if teams.size == 1 else self._choose(rng, teams.size)
        for data in cleared:
            data.active[rows] = False
        if teams.size == 1:  # a team reset: only the effects of the option it drew
            self._reset_effects(self._option_effects[self.choice[rows][0]], rng, teams, arrays)
            return
        for k in range(len(self.effects)):
            on = teams[self.membership[self.choice[teams], k]]
            if on.size:
                self._reset_effects((k,), rng, on, arrays)

    def _choose(self, rng, count: int) -> np.ndarray:
        """``count`` options of the mixture drawn from ``rng``: what
        ``rng.choice(options, size=count, p=weights)`` draws, as numpy's choice draws it (one
        uniform each, placed in the cumulative weights; without weights, integers), without
        its checks of the weights at every call (a third of the time of a team's draw)."""
        if self._option_cdf is None:
            return rng.integers(0, len(self.membership), size=count, dtype=np.int64)
        return self._option_cdf.searchsorted(rng.random(count), side="right")

    def _choose_one(self, rng) -> int:
        """One option, the draw of :meth:`_choose` with ``count`` 1 (the same bits from ``rng``:
        one bounded integer, or one uniform placed in the cumulative weights) in a third of its
        time: numpy's scalar draws, without building an array."""
        if self._option_cdf is None:
            return int(rng.integers(len(self.membership), dtype=np.int64))
        return int(self._option_cdf.searchsorted(rng.random(), side="right"))

    def _reset_effects(self, effects, rng, on: np.ndarray, arrays) -> None:
        """Activate the effects ``effects`` (indices into :attr:`effects`) on the teams ``on`` and
        make their per-episode draws, in that order."""
        rows = team_rows(on)
        for k in effects:
            effect, data = self.effects[k], self.data[k]
            data.active[rows] = True
            if self._before_physics[k]:
                self.world.plant_on[rows] = True
            else:
                self.world.links_on[rows] = True
            effect.reset(data, rng, on, self.world, arrays, self.scenario)

    def draw(self, streams, time: np.ndarray) -> None:
        """The per-step draws of the effects that make them in Python (:meth:`Effect.draw`);
        the built-in ones draw inside their stages."""
        for effect, data, word in self._drawing:
            effect.draw(data, streams, word, time)

    def numpy_stages(self, slots, arrays, settings) -> None:
        """The numpy stages of the effects in ``slots`` (slot codes), in slot order."""
        for slot in slots:
            for code, stage, data in self._numpy:
                if code == slot:
                    stage(data, self.world, arrays, settings)


class Nothing(Effect):
    """The placeholder of :attr:`BoundEffects.extra` (never in a world)."""

    slot = "force"

    def bind(self, scenario, batch_size: int):
        return NOTHING

    def numpy_stage(self, data, world, arrays, settings) -> None:
        """Nothing."""


class NothingData(NamedTuple):
    active: np.ndarray  #: (1,) always False


NOTHING = NothingData(np.zeros(1, dtype=np.bool_))
register_effect(Nothing, NothingData, no_stage)


def _type_name(effect) -> str:
    return f"{type(effect).__module__}.{type(effect).__qualname__}"


def _bound(effect, scenario, batch_size: int) -> tuple:
    bound = effect.bind(scenario, batch_size)
    if type(bound) not in _REGISTRY:
        raise TypeError(
            f"{type(effect).__name__}.bind returned {type(bound).__name__}, which has no registered stage: "
            "call register_effect(effect type, data type, stage)"
        )
    if bound._fields[:1] != ("active",):
        raise TypeError(f"{type(bound).__name__} must have 'active' (B,) bool as its first field")
    return bound


def _merged(bound: list) -> tuple:
    """One data tuple for several effects of a type (the options of a mixture): each field of
    the largest shape any of them has (zeros beyond an effect's own rows; a reset writes its
    rows)."""
    if len(bound) == 1:
        return bound[0]
    fields = []
    for arrays in zip(*bound, strict=True):
        shapes = {a.shape for a in arrays}
        if len(shapes) == 1:
            fields.append(arrays[0])
        else:
            shape = tuple(max(sizes) for sizes in zip(*shapes, strict=True))
            fields.append(np.zeros(shape, dtype=arrays[0].dtype))
    return type(bound[0])(*fields)


__all__ = [
    "SLOTS",
    "BoundEffects",
    "Effect",
    "EpisodeMixture",
    "World",
    "all_effects",
    "any_active",
    "effect_stage",
    "effects_before_physics",
    "make_world",
    "no_stage",
    "register_effect",
    "team_rows",
]
