"""Physical parameters of one quadrotor (SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields


@dataclass(frozen=True)
class QuadrotorParams:
    """Mass, inertia and gravity of the paper's quadrotor (section V).

    Attributes:
        mass: total mass M [kg] (paper: 1.5).
        inertia_xx: moment of inertia I_xx about the body x axis [kg m^2] (paper: 0.03).
        inertia_yy: moment of inertia I_yy about the body y axis [kg m^2] (paper: 0.03).
        inertia_zz: moment of inertia I_zz about the body z axis [kg m^2] (paper: 0.04).
        gravity: gravitational acceleration g [m/s^2] (paper: 9.81); it points along +z,
            because the paper's z axis points down.

    Every value must be finite and positive; anything else raises ``ValueError``.
    """

    mass: float = 1.5
    inertia_xx: float = 0.03
    inertia_yy: float = 0.03
    inertia_zz: float = 0.04
    gravity: float = 9.81

    def __post_init__(self) -> None:
        for field in fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError(f"QuadrotorParams.{field.name} must be a real number, got {value!r}")
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"QuadrotorParams.{field.name} must be finite and > 0, got {value!r}")
            object.__setattr__(self, field.name, float(value))

    @property
    def hover_thrust(self) -> float:
        """Thrust that balances gravity, ζ = M g [N]."""
        return self.mass * self.gravity

    @property
    def euler_coupling(self) -> tuple[float, float, float]:
        """Gyroscopic coefficients of eq. (3): ((Iyy−Izz)/Ixx, (Izz−Ixx)/Iyy, (Ixx−Iyy)/Izz)."""
        ixx, iyy, izz = self.inertia_xx, self.inertia_yy, self.inertia_zz
        return ((iyy - izz) / ixx, (izz - ixx) / iyy, (ixx - iyy) / izz)
