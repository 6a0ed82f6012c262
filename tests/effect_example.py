r"""A worked example of a new per-step effect: linear aerodynamic drag on every follower.

.. math::

    F_i = −c\,ṗ_i \quad [N],\qquad c \text{ in } N\,s/m,

held over each control step like the command. It is the whole recipe of
:mod:`quadform_env.sim.effects`: the parameters (a frozen dataclass with its slot), the data
(a NamedTuple of arrays), the numpy reference, the compiled stage, one registration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from quadform_env._numba import njit
from quadform_env._validation import check_nonnegative
from quadform_env.physics import layout as L
from quadform_env.sim.effects import Effect, register_effect


@dataclass(frozen=True)
class LinearDrag(Effect):
    """Drag F_i = −c ṗ_i on the followers (and on the leader if ``leader``).

    Attributes:
        coefficient: c ≥ 0 [N s/m].
        leader: whether the leader feels it too.
    """

    coefficient: float = 0.3
    leader: bool = False
    slot: ClassVar[str] = "force"

    def __post_init__(self) -> None:
        check_nonnegative(self.coefficient, "LinearDrag.coefficient")

    def bind(self, scenario, batch_size: int) -> DragData:
        coefficient = np.full((batch_size, scenario.num_followers + 1), self.coefficient)
        if not self.leader:
            coefficient[:, -1] = 0.0
        return DragData(np.ones(batch_size, dtype=bool), coefficient)

    def numpy_stage(self, data, world, arrays, settings) -> None:
        drag = data.coefficient[..., None] * arrays.state[..., L.VELOCITY]
        world.force[:] -= np.where(data.active[:, None, None], drag, 0.0)


class DragData(NamedTuple):
    active: np.ndarray  #: (B,) the teams it acts on
    coefficient: np.ndarray  #: (B, A) c per agent [N s/m]


@njit
def drag_stage(data, b, world, arrays, settings):
    """Drag of team ``b`` added to ``world.force`` (numpy twin: :meth:`LinearDrag.numpy_stage`)."""
    if not data.active[b]:
        return
    for a in range(world.force.shape[1]):
        c = data.coefficient[b, a]
        for k in range(3):
            world.force[b, a, k] -= c * arrays.state[b, a, L.VELOCITY_X + k]


register_effect(LinearDrag, DragData, drag_stage)


# ------------------------------------------------------- a per-team stage in the sensor slot
@dataclass(frozen=True)
class CountedBias(Effect):
    """A constant bias b [m] on every agent's measured x position, which counts the steps its
    stage ran per team: the fused step must call a per-team sensor stage for the teams that
    step or start an episode only (``world.active``), as the numpy stage does.

    Attributes:
        bias: b [m].
    """

    bias: float = 0.01
    slot: ClassVar[str] = "sensor"

    def bind(self, scenario, batch_size: int) -> BiasData:
        return BiasData(np.ones(batch_size, dtype=bool), np.full(batch_size, self.bias), np.zeros(batch_size, np.int64))

    def numpy_stage(self, data, world, arrays, settings) -> None:
        on = world.active & data.active
        world.noise[on, :, L.FLAT_POSITION] += data.bias[on, None]
        data.calls[on] += 1


class BiasData(NamedTuple):
    active: np.ndarray  #: (B,) the teams it acts on
    bias: np.ndarray  #: (B,) b per team [m]
    calls: np.ndarray  #: (B,) int64, how often the stage ran for each team


@njit
def bias_stage(data, b, world, arrays, settings):
    """Bias of team ``b`` (numpy twin: :meth:`CountedBias.numpy_stage`)."""
    if not data.active[b]:
        return
    for a in range(world.noise.shape[1]):
        world.noise[b, a, L.FLAT_POSITION] += data.bias[b]
    data.calls[b] += 1


register_effect(CountedBias, BiasData, bias_stage)
