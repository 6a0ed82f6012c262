r"""Model mismatch: the plant's mass and inertia differ from the nominal ones the inner loop inverts.

The plant has M_p = s_M M + m_payload and I_p = s_I I (a payload is a point mass at the centre
of mass: it adds mass, not inertia), while the inner loop and the flat outputs keep M and I.

**Steady offset.** Hovering with the leader, a follower with M_p ≠ M settles where the nominal
model believes it accelerates by (1 − M_p/M) g e₃, and the law leaves the slot error
(:mod:`quadform_env.disturbances.theory`)

.. math::

    e_i = \frac{α_p^3}{α_p^1}\Big(\frac{M_{p,i}}{M} − 1\Big) g\, e_3
    \quad (≈ 229 m × (M_p/M − 1) along z, down, with the paper's gains),

so even 1 % of extra mass leaves 2.3 m: the paper's law needs integral action to carry a load.
An inertia mismatch leaves no steady offset (the torques vanish at rest); it changes transients.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from quadform_env.sim.effects import Effect, no_stage, register_effect, team_rows

from ._values import Values, affected_agents


@dataclass(frozen=True)
class ModelMismatch(Effect):
    """Plant mass and inertia that differ per agent from the nominal parameters.

    Attributes:
        mass_scale: s_M > 0 (default 1.01): a number, one per agent, or a range per episode.
        inertia_scale: s_I > 0 (default 1.0), same forms.
        payload: m_payload ≥ 0 [kg] (default 0), same forms.
        leader: whether the leader's plant differs too (default: followers only).
    """

    mass_scale: object = 1.01
    inertia_scale: object = 1.0
    payload: object = 0.0
    leader: bool = False
    slot: ClassVar[str] = "plant"
    _values: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        values = (
            Values(self.mass_scale, "ModelMismatch.mass_scale", minimum=0.0, strict=True),
            Values(self.inertia_scale, "ModelMismatch.inertia_scale", minimum=0.0, strict=True),
            Values(self.payload, "ModelMismatch.payload", minimum=0.0),
        )
        object.__setattr__(self, "_values", values)

    def bind(self, scenario, batch_size: int):
        count = affected_agents(scenario.num_followers, self.leader)
        for values in self._values:
            values.check_count(count, "follower and the leader" if self.leader else "follower")
        agents = scenario.num_followers + 1
        return PlantData(np.zeros(batch_size, dtype=bool), np.ones((batch_size, agents)), np.ones((batch_size, agents)))

    def reset(self, data, rng, teams, world, arrays, scenario) -> None:
        count = affected_agents(scenario.num_followers, self.leader)
        mass_scale, inertia_scale, payload = (values.draw(rng, teams.size, count) for values in self._values)
        params, rows = scenario.params, team_rows(teams)
        data.mass[rows] = params.mass
        data.mass[rows, :count] = params.mass * mass_scale + payload
        data.inertia_scale[rows] = 1.0
        data.inertia_scale[rows, :count] = inertia_scale
        world.mass[rows] = data.mass[rows]
        nominal = np.array([params.inertia_xx, params.inertia_yy, params.inertia_zz])
        world.inertia[rows] = data.inertia_scale[rows][..., None] * nominal

    def numpy_stage(self, data, world, arrays, settings) -> None:
        """Nothing per step: the plant is set at each reset."""


class PlantData(NamedTuple):
    active: np.ndarray  #: (B,)
    mass: np.ndarray  #: (B, A) M_p [kg]
    inertia_scale: np.ndarray  #: (B, A) s_I


register_effect(ModelMismatch, PlantData, no_stage)

__all__ = ["ModelMismatch"]
