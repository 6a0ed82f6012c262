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
2. its data: a ``typing.NamedTuple`` of numpy arrays (per-episode values, state, per-step
   random draws) that :meth:`Effect.bind` allocates for a team batch, :meth:`Effect.reset`
   fills for the teams that start an episode and :meth:`Effect.draw` refreshes before each
   step (random numbers are drawn here, with numpy, from the team's seeded generator, so both
   engines consume the same draws);
3. its numpy reference, :meth:`Effect.numpy_stage` (whole batch), and its compiled stage, an
   ``@njit`` function ``stage(data, b, world, arrays, settings)`` for team ``b`` whose docstring
   names its numpy twin;
4. one registration: ``register_effect(MyEffect, MyData, stage)``.

Then ``Scenario(disturbances=(MyEffect(...),))`` (or the env option ``disturbances``) runs it
inside the fused step, and an agreement test compares the two engines on the same draws.
``tests/effect_example.py`` is a worked example (linear aerodynamic drag) with its test in
``tests/test_engine.py``.

How the fused step calls it: the team's effect data form a tuple, unrolled at compile time
(``numba.literal_unroll``); :func:`effect_stage` is overloaded once per registered data type,
so each call compiles to a direct call of that effect's stage (no dispatch at run time). A
team batch with a new combination of effect types compiles the fused step once for it (cached
on disk like every kernel).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple

import numpy as np

from quadform_env._numba import AVAILABLE, literal_unroll, njit

SLOTS = ("force", "plant", "actuator", "sensor", "link")
FORCE, PLANT, ACTUATOR, SENSOR, LINK = range(len(SLOTS))
#: Slots whose stages run before the RK4 step; the others run before the observations.
BEFORE_PHYSICS = (FORCE, PLANT, ACTUATOR)


class World(NamedTuple):
    """What effects write and the stages read, for B teams of A = N + 1 agents (leader last).

    Attributes:
        force: (B, A, 3) external force on each agent over the coming step [N] (world frame,
            z down), zeroed before the force stages of every step.
        mass: (B, A) plant mass M_p [kg] (the nominal M unless a plant effect sets it).
        inertia: (B, A, 3) plant inertia (I_xx, I_yy, I_zz)_p [kg m²].
    """

    force: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray


def make_world(scenario, batch_size: int) -> World:
    """A nominal :class:`World`: no force, the nominal mass and inertia."""
    agents = scenario.num_followers + 1
    params = scenario.params
    world = World(
        force=np.zeros((batch_size, agents, 3)),
        mass=np.full((batch_size, agents), params.mass),
        inertia=np.empty((batch_size, agents, 3)),
    )
    world.inertia[:] = (params.inertia_xx, params.inertia_yy, params.inertia_zz)
    return world


def reset_world(world: World, scenario, teams: np.ndarray) -> None:
    """Nominal plant for ``teams`` (index array) before the plant effects draw theirs."""
    params = scenario.params
    world.force[teams] = 0.0
    world.mass[teams] = params.mass
    world.inertia[teams] = (params.inertia_xx, params.inertia_yy, params.inertia_zz)


class Effect(ABC):
    """Base of every effect: subclasses are frozen dataclasses (see the module docstring)."""

    #: One of :data:`SLOTS`.
    slot: ClassVar[str]

    @abstractmethod
    def bind(self, scenario, batch_size: int) -> tuple:
        """The effect's data (a NamedTuple of arrays) for ``batch_size`` teams of ``scenario``;
        raise ``ValueError`` naming the field when the parameters do not fit the team."""

    def reset(self, data: tuple, rng: np.random.Generator, teams: np.ndarray, world: World, scenario) -> None:  # noqa: B027
        """Per-episode draws and state of ``teams`` (index array) at their reset (default: none)."""

    def draw(self, data: tuple, rng: np.random.Generator) -> None:  # noqa: B027
        """Per-step random numbers, drawn before each step, the same for both engines (default: none)."""

    @abstractmethod
    def numpy_stage(self, data: tuple, world: World, arrays, settings: np.ndarray) -> None:
        """The numpy reference of the compiled stage, for the whole batch."""


# data type -> (effect class, slot code, compiled stage, cacheable)
_REGISTRY: dict[type, tuple[type, int, object, bool]] = {}


def register_effect(effect_type: type, data_type: type, stage, cache: bool | None = None) -> None:
    """Register ``stage(data, b, world, arrays, settings)`` as the compiled stage of effects
    of ``effect_type``, whose :meth:`Effect.bind` returns ``data_type`` tuples.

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
    if data_type in _REGISTRY:
        raise ValueError(f"{data_type.__name__} is already registered for {_REGISTRY[data_type][0].__name__}")
    code = SLOTS.index(effect_type.slot)
    if cache is None:
        cache = data_type.__module__.split(".")[0] == __name__.split(".")[0]
    _REGISTRY[data_type] = (effect_type, code, stage, bool(cache))
    if AVAILABLE:
        _overload_stage(data_type, code, stage)


def cacheable(data: tuple) -> bool:
    """Whether a fused step over these effect data may be cached on disk (see :func:`register_effect`)."""
    return all(_REGISTRY[type(item)][3] for item in data)


def effect_stage(data, slot, b, world, arrays, settings):
    """Run the stage of the effect whose data is ``data`` if it belongs to ``slot``.

    Compiled code resolves this at compile time (one overload per registered data type); this
    Python body serves numba-free runs."""
    _, code, stage, _ = _REGISTRY[type(data)]
    if slot == code:
        stage(data, b, world, arrays, settings)


def _overload_stage(data_type, code, stage) -> None:
    from numba import types
    from numba.extending import overload

    @overload(effect_stage, inline="always")
    def _effect_stage(data, slot, b, world, arrays, settings):
        if isinstance(data, types.BaseNamedTuple) and data.instance_class is data_type:

            def run(data, slot, b, world, arrays, settings):
                if slot == code:
                    stage(data, b, world, arrays, settings)

            return run
        return None


@njit
def effects_before_physics(b, world, effects, arrays, settings):
    """Zero team ``b``'s force, then run the force, plant and actuator stages of ``effects``
    (a tuple of effect data), in slot order (numpy twin: :meth:`BoundEffects.numpy_stages`)."""
    world.force[b] = 0.0
    for slot in BEFORE_PHYSICS:
        for effect in literal_unroll(effects):
            effect_stage(effect, slot, b, world, arrays, settings)


@njit
def effects_before_observations(b, world, effects, arrays, settings):
    """Run the sensor, then the link stages of ``effects`` for team ``b``."""
    for slot in (SENSOR, LINK):
        for effect in literal_unroll(effects):
            effect_stage(effect, slot, b, world, arrays, settings)


class BoundEffects:
    """The effects of a team batch with their data (what :class:`~quadform_env.sim.team.Team` holds)."""

    def __init__(self, effects, scenario, batch_size: int) -> None:
        self.effects = tuple(effects)
        data = []
        for effect in self.effects:
            if not isinstance(effect, Effect):
                raise TypeError(f"disturbances must be Effect objects, got {type(effect).__name__}")
            bound = effect.bind(scenario, batch_size)
            if type(bound) not in _REGISTRY:
                raise TypeError(
                    f"{type(effect).__name__}.bind returned {type(bound).__name__}, which has no registered stage: "
                    "call register_effect(effect type, data type, stage)"
                )
            data.append(bound)
        self.data = tuple(data)
        self.cacheable = cacheable(self.data)
        self.world = make_world(scenario, batch_size)
        self.scenario = scenario

    def reset(self, rng, teams: np.ndarray) -> None:
        reset_world(self.world, self.scenario, teams)
        for effect, data in zip(self.effects, self.data, strict=True):
            effect.reset(data, rng, teams, self.world, self.scenario)

    def draw(self, rng) -> None:
        for effect, data in zip(self.effects, self.data, strict=True):
            effect.draw(data, rng)

    def numpy_stages(self, slots, arrays, settings) -> None:
        """The numpy stages of the effects in ``slots`` (slot codes), in slot order."""
        for slot in slots:
            for effect, data in zip(self.effects, self.data, strict=True):
                if SLOTS.index(effect.slot) == slot:
                    effect.numpy_stage(data, self.world, arrays, settings)


__all__ = [
    "SLOTS",
    "BoundEffects",
    "Effect",
    "World",
    "effect_stage",
    "make_world",
    "register_effect",
]
