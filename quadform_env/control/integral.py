r"""The proof-consistent consensus law with integral action, and its stability certificate.

**Law.** Each follower accumulates its own position consensus error (what its links give it,
the same C_i(S¹) that the law already uses),

.. math::

    Z_i[n] = Z_i[n−1] + dt\,C_i(S^1)[n],\qquad Z_i[−1] = 0,

and adds it to the feed-forward law as a fifth, integral level:

.. math::

    r̄_i = \frac{1}{K_i}\Big[−α_p^0 Z_i − Σ_{k=1}^{4} α_p^k C_i(S^k) + H_a^i r̄_L + Σ_j a_{ij} r̄_j\Big],

with the neighbours' commands of the previous control step (decentralised, as ``feedforward``).
The yaw channel is the proof-consistent feed-forward law with α_ψ (no constant yaw torque acts
in the robust world, so it has no steady yaw offset to remove). A follower whose links are all
down (K_i = 0) brakes as the plain law does and holds Z_i.

**Error modes.** With e_i the slot error and C(S^k) = (L + H̄) e^{(k−1)}, the joint (exact) law
gives every follower e'''' = −α⁰∫e − Σ α^k e^{(k−1)}: the 5th-order polynomial

.. math::

    χ_I(s) = s^5 + α^4 s^4 + α^3 s^3 + α^2 s^2 + α^1 s + α^0

for every eigenvalue λ of P = K⁻¹(L + H̄); the decentralised law adds the mismatch of the
delayed neighbour commands, as for ``feedforward``. The certificate uses the exact sampled-data
loop of what is implemented: for each λ, the state w[n] = (x[n], z[n−1], u[n−1]) with x the
4-chain (e, ė, ë, e''') held by a zero-order hold over dt, z the accumulator and u the command
relative to the leader's,

.. math::

    z[n] = z[n−1] + dt\,x_1[n],\quad u[n] = −λ\big(α^0 z[n] + Σ_k α^k x_k[n]\big) + (1 − λ)\,u[n−1],
    \quad x[n+1] = A_d x[n] + B_d u[n],

a 6×6 matrix per λ (:func:`integral_closed_loop`); stable iff every eigenvalue μ has |μ| < 1.

**Offsets.** At an equilibrium the accumulator is constant, so C(S¹) = (L + H̄) e = 0 and, L + H̄
being nonsingular (Lemma 1), e = 0: the steady slot errors that a constant unmodelled force or a
mass error leave under the plain law (:mod:`quadform_env.disturbances.theory`) vanish.

**Default gains** (:data:`DEFAULT_POSITION_POLES`), by pole placement:
χ_I(s) = (s + 0.25)(s + 0.5)³(s + 0.75), i.e. α_p = [0.0234375, 0.265625, 1.15625, 2.4375, 2.5].
How they were chosen: the decentralised law's critical mode at the training task's dt = 0.05 s is
the Nyquist mode (μ ≈ −1) of the largest λ (1.879 on the paper's ring), and its margin is set by
the high-frequency gain α⁴ = Σ poles. The paper's four poles plus a fifth raise α⁴ above 2.5 and
that mode goes unstable (poles 0.25 … 1 and −0.2: max Re = +0.128 s⁻¹ at dt = 0.05, stable at
dt = 0.01). So the five poles keep the paper's sum 2.5: the family {c, 0.25, 0.5, 0.75, 1 − c}
(the paper's −1 split in two) has the paper law's margin (max Re = −0.0727 s⁻¹ at dt = 0.05), and
c = 0.5 had the lowest cost among c ∈ {0.1, 0.15, …, 0.5} on the training task, nominal and
under the ``mismatch`` and ``wind`` presets, on tuning seeds 100 … 105 (never evaluation seeds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .certificate import (
    Certificate,
    ChannelCertificate,
    _channel,
    chain_discretisation,
    consensus_spectrum,
)
from .gains import FollowerGains, NotHurwitzError, check_hurwitz, format_polynomial
from .graph import Topology

#: Poles −p [1/s] of the default χ_I: the paper's −1 split into two at −0.5 (module docstring).
DEFAULT_POSITION_POLES = (0.25, 0.5, 0.5, 0.5, 0.75)

#: The paper's position poles [1/s]: α_p ≈ (s + 0.25)(s + 0.5)(s + 0.75)(s + 1).
PAPER_POSITION_POLES = (0.25, 0.5, 0.75, 1.0)


def gains_from_poles(poles) -> tuple[float, ...]:
    """Gains (c¹ … cⁿ, lowest order first) of Π (s + p) for real poles −p (p > 0)."""
    coefficients = np.poly(-np.asarray(poles, dtype=np.float64))  # highest power first, monic
    return tuple(float(c) for c in coefficients[1:][::-1])


@dataclass(frozen=True)
class IntegralGains:
    """Gains of the integral law.

    Attributes:
        position: (α_p⁰, α_p¹, α_p², α_p³, α_p⁴): α⁰ multiplies the accumulated error Z, α¹ the
            error itself, …; χ_I(s) = s⁵ + α⁴s⁴ + α³s³ + α²s² + α¹s + α⁰ must be Hurwitz.
            Default (:data:`DEFAULT_POSITION_POLES`): (s + 0.25)(s + 0.5)³(s + 0.75) =
            [0.0234375, 0.265625, 1.15625, 2.4375, 2.5] (the paper's 4th-order gains for
            comparison: [0.0938, 0.7813, 2.1875, 2.5]).
        yaw: (α_ψ¹, α_ψ²) of the feed-forward yaw law, paper [0.4, 1.3].
    """

    position: tuple[float, ...] = gains_from_poles(DEFAULT_POSITION_POLES)
    yaw: tuple[float, ...] = (0.4, 1.3)

    def __post_init__(self) -> None:
        if len(np.asarray(self.position).ravel()) != 5:
            raise ValueError(
                f"IntegralGains.position needs 5 gains (alpha^0 ... alpha^4), got {len(np.ravel(self.position))}"
            )
        object.__setattr__(self, "position", check_hurwitz(self.position, "IntegralGains.position (alpha_p^0..4)"))
        object.__setattr__(self, "yaw", FollowerGains(yaw=tuple(self.yaw)).yaw)

    @classmethod
    def from_poles(cls, poles, yaw=(0.4, 1.3)) -> IntegralGains:
        """Gains of Π (s + p) over five poles −p [1/s] (each p > 0)."""
        poles = tuple(float(p) for p in poles)
        if len(poles) != 5 or not all(math.isfinite(p) and p > 0 for p in poles):
            raise ValueError(f"from_poles needs five finite poles p > 0 (roots at -p), got {poles!r}")
        return cls(gains_from_poles(poles), tuple(yaw))

    @property
    def feedback(self) -> tuple[float, ...]:
        """(α¹ … α⁴): the gains on the error and its derivatives."""
        return self.position[1:]

    def polynomial(self) -> str:
        """χ_I(s) as text."""
        return format_polynomial(self.position)


def integral_closed_loop(lam: complex, alpha: np.ndarray, dt: float) -> np.ndarray:
    """The 6×6 sampled-data matrix of one position error mode of the decentralised integral
    law (module docstring), state (x₁ … x₄, z[n−1], u[n−1]); ``alpha`` = (α⁰ … α⁴)."""
    alpha = np.asarray(alpha, dtype=np.float64)
    A, B = chain_discretisation(4, dt)
    command = np.zeros(6, dtype=np.complex128)  # u[n] as a row over w[n]
    command[:4] = -lam * alpha[1:]
    command[0] += -lam * alpha[0] * dt  # z[n] = z[n−1] + dt x₁[n]
    command[4] = -lam * alpha[0]
    command[5] = 1.0 - lam
    M = np.zeros((6, 6), dtype=np.complex128)
    M[:4, :4] = A
    M[:4] += np.outer(B, command)
    M[4, 0], M[4, 4] = dt, 1.0
    M[5] = command
    return M


def integral_continuous_modes(alpha) -> np.ndarray:
    """Roots of χ_I(s) (the dt → 0 limit of every mode)."""
    return np.roots(np.concatenate([[1.0], np.asarray(alpha, dtype=np.float64)[::-1]]))


def integral_certificate(topology: Topology, gains: IntegralGains = IntegralGains(), dt: float = 0.01) -> Certificate:
    """Closed-loop error modes of the integral law on ``topology`` at control period ``dt`` [s].

    The position channel's modes are the eigenvalues of :func:`integral_closed_loop` for every
    λ of K⁻¹(L + H̄), as continuous-equivalent rates ln(μ)/dt [1/s]; the yaw channel is the
    ``feedforward`` certificate with α_ψ. Link delays are not covered (``delay_steps`` = 0).
    """
    if not isinstance(gains, IntegralGains):
        raise TypeError(f"gains must be IntegralGains, got {type(gains).__name__}")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
    spectrum = consensus_spectrum(topology)
    alpha = np.asarray(gains.position)
    rates = []
    for lam in np.unique(np.round(spectrum, 12)):
        mu = np.linalg.eigvals(integral_closed_loop(lam, alpha, dt))
        rate = np.empty(mu.shape, dtype=np.complex128)
        with np.errstate(divide="ignore"):
            rate.real = np.log(np.abs(mu)) / dt
        rate.imag = np.angle(mu) / dt
        rates.append(rate)
    modes = np.concatenate(rates)
    finite = modes[np.isfinite(modes.real)]
    max_real = float(finite.real.max()) if finite.size else -math.inf
    position = ChannelCertificate(
        law="integral",
        modes=modes,
        max_real_part=max_real,
        continuous_max_real_part=float(integral_continuous_modes(alpha).real.max()),
        stable=max_real < 0.0,
    )
    yaw = _channel("feedforward", spectrum, np.asarray(gains.yaw), dt, "yaw")
    return Certificate(topology=topology.name, dt=float(dt), spectrum=spectrum, position=position, yaw=yaw)


def check_integral_gains(topology: Topology, gains: IntegralGains, dt: float, name: str = "gains") -> Certificate:
    """The certificate, or :class:`NotHurwitzError` naming ``name`` when it is not stable."""
    certificate = integral_certificate(topology, gains, dt)
    if not certificate.stable:
        raise NotHurwitzError(
            f"{name}: the integral law with alpha_p = {gains.position} is unstable on {topology.name} at "
            f"dt = {dt} s ({certificate.verdict})"
        )
    return certificate


__all__ = [
    "DEFAULT_POSITION_POLES",
    "PAPER_POSITION_POLES",
    "IntegralGains",
    "check_integral_gains",
    "gains_from_poles",
    "integral_certificate",
    "integral_closed_loop",
    "integral_continuous_modes",
]
