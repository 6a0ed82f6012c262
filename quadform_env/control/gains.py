r"""Controller gains with the paper's values and a Routh–Hurwitz check on construction.

The paper orders gains from the error itself upward: ``α¹`` multiplies the error, ``α²`` its
first derivative, and so on. The polynomial of a gain vector ``c = (c¹, …, cⁿ)`` is therefore

.. math::

    χ_c(s) = s^n + c^n s^{n−1} + … + c^2 s + c^1,

and the error dynamics ``e^{(n)} = −Σ_k c^k e^{(k−1)}`` converge iff χ_c is Hurwitz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadform_env._validation import real_array


class NotHurwitzError(ValueError):
    """A gain vector whose characteristic polynomial has a root with non-negative real part."""


def characteristic_polynomial(gains) -> np.ndarray:
    """Coefficients of χ_c(s), highest power first: ``[1, cⁿ, …, c¹]``."""
    gains = np.asarray(gains, dtype=np.float64).ravel()
    return np.concatenate([[1.0], gains[::-1]])


def format_polynomial(gains) -> str:
    """χ_c(s) as text, e.g. ``s^2 + 1.3 s + 0.4``."""
    coefficients = characteristic_polynomial(gains)
    n = coefficients.size - 1
    terms = []
    for power, c in zip(range(n, -1, -1), coefficients, strict=True):
        monomial = "" if power == 0 else ("s" if power == 1 else f"s^{power}")
        if power == n:
            terms.append(monomial or "1")
            continue
        sign = "-" if c < 0 else "+"
        body = f"{abs(c):.6g}" + (f" {monomial}" if monomial else "")
        terms.append(f"{sign} {body}")
    return " ".join(terms)


def routh_first_column(coefficients) -> np.ndarray:
    """First column of the Routh array of a polynomial (highest power first).

    A zero pivot (marginal or unstable case) is replaced by a tiny ε > 0, the textbook
    device; the polynomial is Hurwitz iff every entry is > 0.
    """
    coefficients = np.asarray(coefficients, dtype=np.float64)
    n = coefficients.size - 1
    rows = [coefficients[0::2].copy(), coefficients[1::2].copy()]
    width = rows[0].size
    rows = [np.pad(row, (0, width - row.size)) for row in rows]
    eps = 1e-12 * max(1.0, float(np.max(np.abs(coefficients))))
    for _ in range(n - 1):
        above, pivot_row = rows[-2], rows[-1]
        pivot = pivot_row[0] if pivot_row[0] != 0.0 else eps
        new = np.zeros(width)
        new[:-1] = (pivot * above[1:] - above[0] * pivot_row[1:]) / pivot
        rows.append(new)
    return np.array([row[0] for row in rows[: n + 1]])


def is_hurwitz(gains) -> bool:
    """True iff every root of χ_c has a negative real part (Routh–Hurwitz criterion)."""
    return bool(np.all(routh_first_column(characteristic_polynomial(gains)) > 0.0))


def check_hurwitz(gains, name: str) -> tuple[float, ...]:
    """Return ``gains`` as a tuple, or raise :class:`NotHurwitzError` naming the polynomial."""
    values = tuple(float(g) for g in real_array(gains, name).ravel())
    if not values or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name} must be a non-empty vector of finite numbers, got {gains!r}")
    column = routh_first_column(characteristic_polynomial(values))
    if not np.all(column > 0.0):
        changes = int(np.sum(np.diff(np.sign(column)) != 0))
        roots = np.roots(characteristic_polynomial(values))
        raise NotHurwitzError(
            f"{name} = {values} gives χ(s) = {format_polynomial(values)}, which is not Hurwitz: "
            f"the Routh array's first column {np.array2string(column, precision=4)} "
            f"has {changes} sign change(s); largest root real part {roots.real.max():+.4g}"
        )
    return values


@dataclass(frozen=True)
class FollowerGains:
    """Gains of the follower laws (9) and (10).

    Attributes:
        position: (α_p¹, α_p², α_p³, α_p⁴), paper [0.0938, 0.7813, 2.1875, 2.5] ≈ the
            coefficients of (s + 0.25)(s + 0.5)(s + 0.75)(s + 1).
        yaw: (α_ψ¹, α_ψ²), paper [0.4, 1.3] = (s + 0.5)(s + 0.8).
    """

    position: tuple[float, ...] = (0.0938, 0.7813, 2.1875, 2.5)
    yaw: tuple[float, ...] = (0.4, 1.3)

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", check_hurwitz(self.position, "FollowerGains.position (alpha_p)"))
        object.__setattr__(self, "yaw", check_hurwitz(self.yaw, "FollowerGains.yaw (alpha_psi)"))
        if len(self.position) != 4:
            raise ValueError(f"FollowerGains.position needs 4 gains (snap chain), got {len(self.position)}")
        if len(self.yaw) != 2:
            raise ValueError(f"FollowerGains.yaw needs 2 gains (yaw chain), got {len(self.yaw)}")


@dataclass(frozen=True)
class LeaderGains:
    """Gains of the leader law (21) and of its x/y reference tracking.

    Attributes:
        altitude: (λ_z¹ … λ_z⁴), paper [0.0052, 0.0797, 0.4475, 1.1] (slowest pole −0.175 s⁻¹).
        yaw: (λ_ψ¹, λ_ψ²), paper [1, 2] = (s + 1)².
        track: gains of the x/y tracking law used by trajectory references (not in the paper;
            default (s + 1)⁴ = [1, 4, 6, 4]).
    """

    altitude: tuple[float, ...] = (0.0052, 0.0797, 0.4475, 1.1)
    yaw: tuple[float, ...] = (1.0, 2.0)
    track: tuple[float, ...] = (1.0, 4.0, 6.0, 4.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "altitude", check_hurwitz(self.altitude, "LeaderGains.altitude (lambda_z)"))
        object.__setattr__(self, "yaw", check_hurwitz(self.yaw, "LeaderGains.yaw (lambda_psi)"))
        object.__setattr__(self, "track", check_hurwitz(self.track, "LeaderGains.track"))
        for name, size in (("altitude", 4), ("yaw", 2), ("track", 4)):
            if len(getattr(self, name)) != size:
                raise ValueError(f"LeaderGains.{name} needs {size} gains, got {len(getattr(self, name))}")
