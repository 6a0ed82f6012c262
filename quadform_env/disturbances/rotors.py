r"""Rotors between the inner loop and the dynamics: an X-configuration mixer, per-rotor thrust
bounds from a thrust-to-weight ratio, first-order motor lag (equations, and what saturation does
to the realised thrust and torques, in :mod:`quadform_env.physics.actuators`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from quadform_env.physics import layout as L
from quadform_env.sim.effects import Effect, no_stage, register_effect, team_rows

from ._values import Values, affected_agents


@dataclass(frozen=True)
class Rotors(Effect):
    r"""Four rotors per affected agent.

    Each rotor delivers at most f_max = (T/W) M g / 4 [N] (the nominal M: the rotors are sized
    for the vehicle) and at least ``min_thrust_fraction`` · f_max, follows its command with the
    time constant τ_m, and delivers ``efficiency`` of it.

    Attributes:
        thrust_to_weight: T/W > 1 (a quadrotor with T/W ≤ 1 cannot hover); default 1.6, a
            number, one per agent, or a range per episode.
        arm: l [m] from the centre to each rotor (default 0.25).
        yaw_coefficient: k_m [m], yaw torque per unit thrust (default 0.016).
        time_constant: τ_m ≥ 0 [s] (default 0.03; 0: no lag), same forms as T/W.
        min_thrust_fraction: f_min / f_max in [0, 1) (default 0).
        efficiency: η ∈ (0, 1] (default 1): one number for every rotor, one per agent (its four
            rotors alike), or a range drawn per rotor and episode (unequal rotors also bias the
            torques, which the inner loop does not know).
        leader: whether the leader has them too (default: followers only).
    """

    thrust_to_weight: object = 1.6
    arm: float = 0.25
    yaw_coefficient: float = 0.016
    time_constant: object = 0.03
    min_thrust_fraction: float = 0.0
    efficiency: object = 1.0
    leader: bool = False
    slot: ClassVar[str] = "actuator"
    _values: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        values = (
            Values(self.thrust_to_weight, "Rotors.thrust_to_weight", minimum=1.0, strict=True),
            Values(self.time_constant, "Rotors.time_constant", minimum=0.0),
            Values(self.efficiency, "Rotors.efficiency", minimum=0.0, maximum=1.0, strict=False),
        )
        if np.any((values[2].fixed if values[2].fixed is not None else values[2].low) <= 0.0):
            raise ValueError(f"Rotors.efficiency must be > 0, got {self.efficiency!r}")
        Values(self.arm, "Rotors.arm", minimum=0.0, strict=True)
        Values(self.yaw_coefficient, "Rotors.yaw_coefficient", minimum=0.0, strict=True)
        fraction = Values(self.min_thrust_fraction, "Rotors.min_thrust_fraction", minimum=0.0)
        if fraction.fixed is None or fraction.fixed.ndim or not fraction.fixed < 1.0:
            raise ValueError(
                f"Rotors.min_thrust_fraction must be one number in [0, 1), got {self.min_thrust_fraction!r}"
            )
        object.__setattr__(self, "_values", values)

    def bind(self, scenario, batch_size: int):
        count = affected_agents(scenario.num_followers, self.leader)
        for values in self._values:
            values.check_count(count, "follower and the leader" if self.leader else "follower")
        substep = scenario.control_period / scenario.substeps
        lag = self._values[1]
        shortest = float(np.min(lag.fixed if lag.fixed is not None else lag.low))
        if 0.0 < shortest < substep / 2.0:  # RK4 is stable for |λ h| < 2.78; keep a margin
            raise ValueError(
                f"Rotors.time_constant {shortest} s is shorter than the RK4 substep can integrate "
                f"({substep / 2.0:.3g} s = half the substep {substep:.3g} s); use 0 for no lag, or more substeps"
            )
        return RotorData(np.zeros(batch_size, dtype=bool))

    def reset(self, data, rng, teams, world, arrays, scenario) -> None:
        count = affected_agents(scenario.num_followers, self.leader)
        ratio, lag = (values.draw(rng, teams.size, count) for values in self._values[:2])
        efficiency = self._values[2]
        if efficiency.random:  # each rotor its own draw
            efficiency = efficiency.draw(rng, teams.size, 4 * count).reshape(teams.size, count, 4)
        else:
            efficiency = efficiency.draw(rng, teams.size, count)[..., None] * np.ones(4)
        upper = ratio * scenario.params.hover_thrust / 4.0
        rows = team_rows(teams)  # the teams' first ``count`` agents (one team: slices, not an open mesh)
        sub = (rows, slice(0, count)) if isinstance(rows, slice) else np.ix_(teams, np.arange(count))
        world.rotor_on[sub] = True
        world.rotor_arm[sub] = self.arm
        world.rotor_yaw[sub] = self.yaw_coefficient
        world.rotor_max[sub] = upper
        world.rotor_min[sub] = self.min_thrust_fraction * upper
        world.rotor_lag[sub] = lag
        world.rotor_efficiency[sub] = efficiency
        # each rotor starts delivering its share of the initial thrust (hovering): the targets of
        # rotor_targets for the wrench (ζ, 0, 0, 0), whose commands M⁻¹ (ζ, 0, 0, 0) are ζ/4 each
        # exactly (the torque terms add zeros: l, k_m > 0)
        share = arrays.state[rows, :count, L.THRUST] / 4.0
        clipped = np.minimum(np.maximum(share, world.rotor_min[sub]), world.rotor_max[sub])  # np.clip's numbers
        world.rotor_thrust[sub] = efficiency * clipped[..., None]

    def numpy_stage(self, data, world, arrays, settings) -> None:
        """Nothing per step: the rotors are part of the plant's RK4 step."""


class RotorData(NamedTuple):
    active: np.ndarray  #: (B,)


register_effect(Rotors, RotorData, no_stage)

__all__ = ["Rotors"]
