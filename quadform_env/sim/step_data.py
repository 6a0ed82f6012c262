"""The world and the built-in effects' data as one argument of the fused step.

The fused step of every world of effects reads the :class:`~quadform_env.sim.effects.World`
(28 arrays) and the data of the built-in types with a compiled stage (constant force, wind,
sensor noise, packet loss, switching links: 31 arrays). Passed as six ``NamedTuple``
arguments, numba unboxes each of those 59 arrays from its Python object at every call, about
0.2 µs each: a fifth of the step of 16 teams. :class:`StepData` holds the same six tuples in
one numba ``StructRef``, which the call unboxes as one object (one reference count). It shares
their memory: what Python writes into the arrays (a reset) the compiled step reads, and the
other way round.

Python keeps working on the ``NamedTuple`` objects; only the compiled engine asks for the
``StructRef`` (:attr:`~quadform_env.sim.effects.BoundEffects.step_arguments`), which is built
once per team batch by a cached compiled constructor, :func:`pack_step_data`, and rebuilt after
a copy (it does not pickle). The fused step reads the tuples back inside each of its loops
(``step_data.world`` …): numba's threaded loops take tuples of arrays as arguments only when
they are arguments of the function itself.
"""

from __future__ import annotations

from quadform_env._numba import AVAILABLE, njit

#: The fields of :class:`StepData`, in the order of :func:`pack_step_data`'s arguments.
FIELDS = ("world", "force", "wind", "noise", "loss", "switching")

if AVAILABLE:  # pragma: no branch - the numpy engine never builds one
    from numba.core import types
    from numba.experimental import structref

    from .effects import World

    class _Fields(types.StructRef):
        """A ``StructRef`` type whose fields are typed as their values (not as literals)."""

        def preprocess_fields(self, fields):
            return tuple((name, types.unliteral(typ)) for name, typ in fields)

    @structref.register
    class StepDataType(_Fields):
        """numba's type of :class:`StepData`: one field per tuple, typed as its value."""

    class StepData(structref.StructRefProxy):
        """The fused step's view of a team batch's world and built-in effects' data (see the
        module docstring); fields as in :data:`FIELDS`, read in compiled code only."""

    structref.define_proxy(StepData, StepDataType, list(FIELDS))

    @structref.register
    class WorldStructType(_Fields):
        """numba's type of :class:`WorldStruct`: the fields of :class:`~quadform_env.sim.effects.World`."""

    class WorldStruct(structref.StructRefProxy):
        """The :class:`~quadform_env.sim.effects.World` of a team batch as one ``StructRef`` (its
        arrays shared), the form the fused step hands its stages: a call that takes a tuple of
        28 arrays takes and drops a reference to each, atomically (0.3 µs a call, measured),
        against one for the ``StructRef``; the stages read it by field name either way."""

    structref.define_proxy(WorldStruct, WorldStructType, list(World._fields))

    @njit(cache=True)
    def pack_step_data(world, force, wind, noise, loss, switching):
        """A :class:`StepData` of the world (as a :class:`WorldStruct`) and the built-in data
        (``ForceData``, ``WindData``, ``NoiseData``, ``LossData``, ``SwitchingData``), sharing
        their arrays."""
        return StepData(WorldStruct(*world), force, wind, noise, loss, switching)

    @njit(cache=True)
    def reset_world_team(step_data, b, mass, inertia_xx, inertia_yy, inertia_zz, links):
        """Team ``b``'s rows of the world in ``step_data`` to the nominal world (what
        :func:`~quadform_env.sim.effects.reset_world` writes for one team: no force, the plant
        of mass ``mass`` [kg] and inertia (``inertia_xx``, ``inertia_yy``, ``inertia_zz``)
        [kg m²], ideal rotors, no sensor error, the static ``links`` (N, S) up, undelayed and
        received, a fresh history, every world flag cleared) and every built-in stage's data
        inactive for it, in one call: a team's reset wrote them in eighteen numpy assignments,
        a fifth of a `robust` team's per-episode draws."""
        w = step_data.world
        force, masses, inertia, rotor_on = w.force, w.mass, w.inertia, w.rotor_on
        efficiency, noise = w.rotor_efficiency, w.noise
        delay, up, received, age = w.link_delay, w.link_up, w.link_received, w.link_age
        for a in range(force.shape[1]):
            for k in range(3):
                force[b, a, k] = 0.0
            masses[b, a] = mass
            inertia[b, a, 0], inertia[b, a, 1], inertia[b, a, 2] = inertia_xx, inertia_yy, inertia_zz
            rotor_on[b, a] = False
            for k in range(efficiency.shape[2]):
                efficiency[b, a, k] = 1.0
            for k in range(noise.shape[2]):
                noise[b, a, k] = 0.0
        for i in range(up.shape[1]):
            for slot in range(up.shape[2]):
                delay[b, i, slot] = 0
                up[b, i, slot] = links[i, slot]
                received[b, i, slot] = True
                age[b, i, slot] = 0
        w.fresh[b] = True
        w.leader_reachable[b] = True
        w.plant_on[b] = False
        w.links_on[b] = False
        step_data.force.active[b] = False
        step_data.wind.active[b] = False
        step_data.noise.active[b] = False
        step_data.loss.active[b] = False
        step_data.switching.active[b] = False

else:  # pragma: no cover

    def pack_step_data(world, force, wind, noise, loss, switching):
        raise RuntimeError("the fused step's data need numba: pip install numba")

    reset_world_team = None


__all__ = ["FIELDS", "pack_step_data", "reset_world_team"]
