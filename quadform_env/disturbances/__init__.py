r"""The robust world: effects that break one assumption of the nominal world each.

Every effect is a frozen, validated dataclass (equations, units and defaults in its docstring),
composable with the others in ``Scenario(disturbances=(...))`` or the env option
``disturbances`` (a list of effects or a preset name). Each parameter takes an exact value (a
number, or one per follower) or a range ``(low, high)`` drawn per episode from the env's seed
(:class:`Range`).

==========================  ========  ===============================================================
effect                      slot      what it does
==========================  ========  ===============================================================
:class:`ConstantForce`      force     a constant force on the translational dynamics
:class:`Wind`               force     mean wind + Dryden gusts + impulses, through rotor drag
:class:`ModelMismatch`      plant     plant mass, inertia and payload differ from the nominal model
:class:`Rotors`             actuator  X mixer, per-rotor thrust bounds, motor lag
:class:`SensorNoise`        sensor    Gaussian noise on what each agent measures and broadcasts
:class:`LinkDelay`          link      link data k steps old
:class:`PacketLoss`         link      Bernoulli or Gilbert–Elliott losses, hold-last-value
:class:`SwitchingTopology`  link      links drop and return (random, or scheduled outages)
==========================  ========  ===============================================================

**What the controllers know.** The inner loop inverts the *nominal* model; the observations and
the consensus laws see the flat outputs that the nominal model derives from the state, as a
vehicle derives them from its attitude and thrust. An unmodelled force or a wrong mass is
therefore invisible to them except through its effect on the motion; sensor noise comes on top,
and the links deliver what they deliver. The steady offsets this leaves are in
:mod:`quadform_env.disturbances.theory`.
"""

from ._values import Range
from .forces import ConstantForce, Wind
from .links import LinkDelay, LinkOutage, PacketLoss, SwitchingTopology
from .plant import ModelMismatch
from .presets import PRESETS, preset, robust
from .rotors import Rotors
from .sensors import SensorNoise
from .theory import steady_slot_error

__all__ = [
    "PRESETS",
    "ConstantForce",
    "LinkDelay",
    "LinkOutage",
    "ModelMismatch",
    "PacketLoss",
    "Range",
    "Rotors",
    "SensorNoise",
    "SwitchingTopology",
    "Wind",
    "preset",
    "robust",
    "steady_slot_error",
]
