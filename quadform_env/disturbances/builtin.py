"""The built-in effects' one data layout, and the calls of their compiled stages in the fused step.

Every team batch holds one data tuple per built-in effect type (:class:`BuiltinData`), in the
world or not: each parameter is an array per team, and ``active`` says which teams the effect
acts on this episode. The fused step therefore has one type for every world made of built-in
effects, and compiles once (see :class:`~quadform_env.sim.effects.BoundEffects`). Its stages are
called directly, by name, so the threaded step can hand them to its threads.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from quadform_env._numba import COMPILED_ONLY, STEP_SOURCES, njit
from quadform_env.sim.effects import any_active

from .forces import ConstantForce, ForceData, Wind, WindData, constant_force_stage, wind_stage
from .links import (
    DelayData,
    LinkDelay,
    LossData,
    PacketLoss,
    SwitchingData,
    SwitchingTopology,
    packet_loss_stage,
    switching_stage,
)
from .plant import ModelMismatch, PlantData
from .rotors import RotorData, Rotors
from .sensors import NoiseData, SensorNoise, sensor_noise_stage

#: The built-in effect types, in the order of :class:`BuiltinData`.
BUILTIN = (ConstantForce, Wind, ModelMismatch, Rotors, SensorNoise, LinkDelay, PacketLoss, SwitchingTopology)


class BuiltinData(NamedTuple):
    """The data of every built-in effect type for B teams (see the module docstring)."""

    constant_force: ForceData
    wind: WindData
    mismatch: PlantData
    rotors: RotorData
    noise: NoiseData
    delay: DelayData
    loss: LossData
    switching: SwitchingData


def empty_data(effect_type: type, scenario, batch_size: int) -> tuple:
    """The data of a built-in type that no effect of the world has: arrays of its layout, no team active."""
    if effect_type is Rotors:  # its default's checks (the motor lag against the substep) do not apply
        return RotorData(np.zeros(batch_size, dtype=bool))
    return effect_type().bind(scenario, batch_size)


def staged_data(builtin: BuiltinData) -> tuple:
    """The data of the built-in types that have a compiled stage, in the order the fused step
    takes them (each its own argument: numba's threads take tuples of arrays, not tuples of
    tuples): constant force, wind, sensor noise, packet loss, switching links."""
    return builtin.constant_force, builtin.wind, builtin.noise, builtin.loss, builtin.switching


# The three below call a stage only when some team of the range has its effect: a call that
# takes the world (28 arrays) takes and drops a reference to each of its arrays, atomically, and
# to each of the data tuple's (0.5–0.8 µs a call, the stage's own return included, against
# 0.01 µs for the test), which a piece of teams paid for every stage. The sensor and link ones
# are inlined where they are called, for the same reason; the one before physics is not: it is
# called in the threaded step's loop, where numba's parallel transform of inlined code lost
# writes (the engines disagreed).


def _builtin_before_physics():
    sources = STEP_SOURCES

    @njit(cache=True, **COMPILED_ONLY)
    def builtin_before_physics(lo, hi, world, force, wind, stage, settings):
        """Teams ``lo`` … ``hi − 1`` before the RK4 step: their forces zeroed, then the built-in
        force stages (the plant and actuator effects set the world at each reset; numpy twin:
        :meth:`~quadform_env.sim.effects.BoundEffects.numpy_stages` of the slots before physics),
        which read the team's arrays in ``stage`` (a :class:`~quadform_env.sim.buffers.StageArrays`).
        Cached on its own, keyed by the step's sources, for the compile worker
        (:mod:`quadform_env._compile_worker`)."""
        sources  # noqa: B018 - part of the cache key
        forces = world.force  # a local name: see broadcast_teams
        agents = forces.shape[1]
        for b in range(lo, hi):
            for a in range(agents):
                for k in range(3):
                    forces[b, a, k] = 0.0
        if any_active(force.active, lo, hi):
            constant_force_stage(force, lo, hi, world, stage, settings)
        if any_active(wind.active, lo, hi):
            wind_stage(wind, lo, hi, world, stage, settings)

    return builtin_before_physics


builtin_before_physics = _builtin_before_physics()


@njit(inline="always")
def builtin_sensors(lo, hi, world, noise, stage, settings):
    """The built-in sensor stage of teams ``lo`` … ``hi − 1`` (``stage``: a
    :class:`~quadform_env.sim.buffers.StageArrays`)."""
    if any_active(noise.active, lo, hi):
        sensor_noise_stage(noise, lo, hi, world, stage, settings)


@njit(inline="always")
def builtin_links(lo, hi, world, loss, switching, stage, settings):
    """The built-in link stages of teams ``lo`` … ``hi − 1`` (the delay is set at each reset;
    ``stage``: a :class:`~quadform_env.sim.buffers.StageArrays`)."""
    if any_active(loss.active, lo, hi):
        packet_loss_stage(loss, lo, hi, world, stage, settings)
    if any_active(switching.active, lo, hi):
        switching_stage(switching, lo, hi, world, stage, settings)


__all__ = [
    "BUILTIN",
    "BuiltinData",
    "builtin_before_physics",
    "builtin_links",
    "builtin_sensors",
    "empty_data",
    "staged_data",
]
