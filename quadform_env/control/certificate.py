r"""Stability certificate of a consensus law on a topology: its closed-loop error modes.

Let e_i = p_i − d_iL − p_L be follower i's slot error and u_i = r_i − r_L its command
relative to the leader's. With P = K⁻¹(L + H̄) (eigenvalues λ) and K⁻¹A = I − P, every law is
a polynomial in P, so the team's error dynamics split into one small system per λ
(exactly, also for a non-diagonalisable P, through a Schur form):

==============  ============================================================================
law             error mode for an eigenvalue λ of P (continuous time)
==============  ============================================================================
joint           χ_α(s) = s⁴ + α⁴s³ + α³s² + α²s + α¹ (any admissible graph)
printed (9)     s⁴ + λ(α⁴s³ + α³s² + α²s + α¹)
printed (10)    s² + ((α_ψ² + 1)λ − 1) s + α_ψ¹ λ
feedforward     χ_α(s), plus the mismatch of the delayed neighbour commands (below)
==============  ============================================================================

The environments hold r over each control period dt (zero-order hold), so the certificate
uses the exact sampled-data closed loop. For the chain x = (e, ė, …) with
x⁺ = A_d x + B_d u:

- printed: u = −λ αᵀx;  joint: u = −αᵀx;
- feedforward: u[n] = −λ αᵀx[n] + (1 − λ) u[n−1], a state of its own.

A discrete eigenvalue μ is reported as the continuous-equivalent rate ln(μ)/dt [s⁻¹] and the
verdict is "stable" iff every |μ| < 1. (The leader's own command enters only as a forcing
term: it causes the constant offset of the printed law and no instability.)

**Link delay.** With every link's data k control steps old (``delay_steps=k``; own
measurements current), the modes are those of the augmented state (x[n], …, x[n−k], u[n−1],
…, u[n−1−k]) (:func:`_delayed_closed_loop`); :func:`critical_delays` scans k, and
:func:`delay_margin` gives a small-gain bound under which a law is stable at every delay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from quadform_env._validation import check_memory

from .consensus import check_variant
from .gains import FollowerGains
from .graph import Topology

DENSE_SPECTRUM_LIMIT = 4000


def check_spectrum_size(num_followers: int) -> None:
    """Refuse a spectrum whose dense N x N eigenvalue problem cannot fit in memory (before the
    topology is even built, when called with the size alone)."""
    check_memory(
        8.0 * 4 * float(num_followers) ** 2,
        f"the stability certificate of {num_followers} followers (a dense N x N eigenvalue problem)",
    )


def consensus_spectrum(topology: Topology) -> np.ndarray:
    """Eigenvalues λ of P = K⁻¹(L + H̄), sorted by real part (real for undirected graphs).

    P does not change when every weight is scaled by one factor c > 0 (K and L + H̄ both scale
    by c), so it is computed from the weights divided by the largest: any finite weights give
    finite sums (weights of 1e308 overflowed K to inf, and the eigensolver failed to converge).

    Raises:
        ValueError: the eigenvalue problem failed anyway; the message names the topology's
            weights (numpy's ``LinAlgError`` never leaves the certificate).
    """
    n = topology.num_followers
    if n > DENSE_SPECTRUM_LIMIT:
        raise ValueError(
            f"the certificate needs the whole spectrum of K^-1 (L + H): N = {n} exceeds {DENSE_SPECTRUM_LIMIT}"
        )
    check_spectrum_size(topology.num_followers)
    adjacency, access = topology.adjacency, topology.leader_access
    largest = max(float(adjacency.data.max(initial=0.0)), float(access.max()))  # > 0: some follower hears the leader
    adjacency, access = adjacency / largest, access / largest
    k = np.asarray(adjacency.sum(axis=1)).ravel() + access  # K_i / largest
    matrix = (sp.diags_array(k) - adjacency).toarray()  # (L + H̄) / largest = diag(K) − A
    try:
        if not topology.directed:
            scale = 1.0 / np.sqrt(k)  # similar to the symmetric K^-1/2 (L + H) K^-1/2
            return np.sort(np.linalg.eigvalsh(scale[:, None] * matrix * scale[None, :])).astype(np.complex128)
        values = np.linalg.eigvals(matrix / k[:, None])
    except np.linalg.LinAlgError as error:
        raise ValueError(
            f"the spectrum of K^-1 (L + H) of topology {topology.name!r} cannot be computed ({error}): check the "
            f"topology's weights (adjacency and leader_access; largest {largest:g})"
        ) from None
    return values[np.argsort(values.real)]


def chain_discretisation(order: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold model of the integrator chain x^{(order)} = u over dt."""
    A = np.zeros((order, order))
    B = np.zeros(order)
    for row in range(order):
        for col in range(row, order):
            A[row, col] = dt ** (col - row) / math.factorial(col - row)
        B[row] = dt ** (order - row) / math.factorial(order - row)
    return A, B


def _closed_loop(law: str, lam: complex, alpha: np.ndarray, dt: float, channel: str, delay: int = 0) -> np.ndarray:
    """Discrete closed-loop matrix of one error mode (eigenvalue ``lam``), with link data
    ``delay`` control steps old."""
    order = alpha.size
    A, B = chain_discretisation(order, dt)
    if law == "joint":
        return A - np.outer(B, alpha)
    if delay == 0 and law == "printed":
        gain = lam * alpha
        if channel == "yaw":  # eq. (10): the rate term adds (1 − λ) ψ̇ feedback
            gain = gain.astype(np.complex128)
            gain[1] -= 1.0 - lam
        return A - np.outer(B, gain)
    if delay == 0:  # feedforward: state (x, u_prev)
        M = np.zeros((order + 1, order + 1), dtype=np.complex128)
        M[:order, :order] = A - lam * np.outer(B, alpha)
        M[:order, order] = (1.0 - lam) * B
        M[order, :order] = -lam * alpha
        M[order, order] = 1.0 - lam
        return M
    return _delayed_closed_loop(law, lam, alpha, A, B, channel, delay)


def _delayed_closed_loop(law, lam, alpha, A, B, channel, k):
    r"""State (x[n], x[n−1], …, x[n−k], u[n−1], …, u[n−1−k]) of one mode with link data k
    steps old: the follower's own state is current, its neighbours' and the leader's are
    x[n−k], their commands u[n−1−k], so

    feedforward: u[n] = −αᵀx[n] + (1 − λ) αᵀx[n−k] + (1 − λ) u[n−1−k];
    printed:     u[n] = −αᵀ(x[n] − (1 − λ) x[n−k]) (+ (1 − λ) ẋ[n−k] on the yaw channel).
    """
    order = alpha.size
    size = order * (k + 1) + (k + 1)
    M = np.zeros((size, size), dtype=np.complex128)
    command = np.zeros(size, dtype=np.complex128)  # u[n] as a row over the state
    command[:order] = -alpha
    command[order * k : order * (k + 1)] += (1.0 - lam) * alpha
    if law == "feedforward":
        command[order * (k + 1) + k] = 1.0 - lam
    elif channel == "yaw":
        command[order * k + 1] += 1.0 - lam
    M[:order, :order] = A
    M[:order] += np.outer(B, command)
    for j in range(1, k + 1):  # x[n−j] ← x[n−j+1]
        M[order * j : order * (j + 1), order * (j - 1) : order * j] = np.eye(order)
    base = order * (k + 1)
    M[base] = command  # u[n−1] ← u[n]
    for j in range(1, k + 1):  # u[n−1−j] ← u[n−j]
        M[base + j, base + j - 1] = 1.0
    return M


def continuous_modes(law: str, lam: complex, alpha: np.ndarray, channel: str) -> np.ndarray:
    """Roots of the continuous-time error polynomial of one mode (dt → 0; for ``feedforward``
    the delay vanishes and the modes are those of ``joint``)."""
    coefficients = np.concatenate([[1.0], alpha[::-1]]).astype(np.complex128)
    if law == "printed":
        coefficients[1:] *= lam
        if channel == "yaw":  # s² + ((α_ψ² + 1)λ − 1)s + α_ψ¹λ
            coefficients[1] += lam - 1.0
    return np.roots(coefficients)


@dataclass(frozen=True)
class ChannelCertificate:
    """Error modes of one channel (position or yaw)."""

    law: str
    modes: np.ndarray  #: continuous-equivalent rates ln(μ)/dt [1/s], complex
    max_real_part: float  #: largest real part [1/s]
    continuous_max_real_part: float  #: the same for the continuous-time law (dt → 0)
    stable: bool

    def to_dict(self) -> dict:
        return {
            "law": self.law,
            "max_real_part": self.max_real_part,
            "continuous_max_real_part": self.continuous_max_real_part,
            "stable": self.stable,
        }


@dataclass(frozen=True)
class Certificate:
    """Closed-loop error modes of a topology, gains and law, with a verdict."""

    topology: str
    dt: float
    spectrum: np.ndarray  #: eigenvalues λ of K⁻¹(L + H̄)
    position: ChannelCertificate
    yaw: ChannelCertificate
    delay_steps: int = 0  #: age of the link data [control steps]

    @property
    def stable(self) -> bool:
        return self.position.stable and self.yaw.stable

    @property
    def verdict(self) -> str:
        parts = []
        for name, channel in (("position", self.position), ("yaw", self.yaw)):
            word = "stable" if channel.stable else "UNSTABLE"
            parts.append(f"{name} ({channel.law}): {word}, max Re = {channel.max_real_part:+.4f} 1/s")
        return "; ".join(parts)

    def to_dict(self) -> dict:
        return {
            "topology": self.topology,
            "dt": self.dt,
            "delay_steps": self.delay_steps,
            "lambda_min": float(self.spectrum.real.min()),
            "lambda_max": float(self.spectrum.real.max()),
            "position": self.position.to_dict(),
            "yaw": self.yaw.to_dict(),
            "stable": self.stable,
            "verdict": self.verdict,
        }


def _channel(
    law: str, spectrum: np.ndarray, alpha: np.ndarray, dt: float, channel: str, delay: int = 0
) -> ChannelCertificate:
    rates = []
    continuous = []
    for lam in np.unique(np.round(spectrum, 12)):
        mu = np.linalg.eigvals(_closed_loop(law, lam, alpha, dt, channel, delay))
        rate = np.empty(mu.shape, dtype=np.complex128)
        with np.errstate(divide="ignore"):  # μ = 0 (a deadbeat mode) maps to −inf
            rate.real = np.log(np.abs(mu)) / dt
        rate.imag = np.angle(mu) / dt
        rates.append(rate)
        continuous.append(continuous_modes(law, lam, alpha, channel))
    modes = np.concatenate(rates)
    finite = modes[np.isfinite(modes.real)]
    max_real = float(finite.real.max()) if finite.size else -math.inf
    return ChannelCertificate(
        law=law,
        modes=modes,
        max_real_part=max_real,
        continuous_max_real_part=float(np.concatenate(continuous).real.max()),
        stable=max_real < 0.0,
    )


def stability_certificate(
    topology: Topology,
    gains: FollowerGains = FollowerGains(),
    variant: str = "feedforward",
    yaw_variant: str | None = None,
    dt: float = 0.01,
    delay_steps: int = 0,
) -> Certificate:
    """Closed-loop error modes of the position and yaw channels and a verdict.

    Args:
        topology: the follower graph and leader access.
        gains: α_p, α_ψ.
        variant: position law (``feedforward``, ``joint`` or ``printed``).
        yaw_variant: yaw law (defaults to ``variant``).
        dt: control period [s] of the zero-order hold.
        delay_steps: k ≥ 0, how many control steps old the data of every link are (own
            measurements are current); the modes are exact for a hovering leader. ``joint``
            is centralised and takes no delay.

    Returns:
        A :class:`Certificate`. On the paper's ring (λ_min = 0.121), ``printed`` gives
        max Re ≈ +0.043 s⁻¹ (position) and ≈ +0.65 s⁻¹ (yaw).
    """
    variant = check_variant(variant)
    yaw_variant = variant if yaw_variant is None else check_variant(yaw_variant, "yaw_variant")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
    if isinstance(delay_steps, bool) or not isinstance(delay_steps, (int, np.integer)) or delay_steps < 0:
        raise ValueError(f"delay_steps must be a whole number >= 0, got {delay_steps!r}")
    if delay_steps and "joint" in (variant, yaw_variant):
        raise ValueError("the joint law is centralised: it has no link delay (delay_steps must be 0)")
    spectrum = consensus_spectrum(topology)
    try:
        position = _channel(variant, spectrum, np.asarray(gains.position), dt, "position", int(delay_steps))
        yaw = _channel(yaw_variant, spectrum, np.asarray(gains.yaw), dt, "yaw", int(delay_steps))
    except np.linalg.LinAlgError as error:
        raise ValueError(
            f"the closed-loop modes on topology {topology.name!r} cannot be computed ({error}): check the "
            f"topology's weights, the gains and dt={dt}"
        ) from None
    return Certificate(
        topology=topology.name,
        dt=float(dt),
        spectrum=spectrum,
        position=position,
        yaw=yaw,
        delay_steps=int(delay_steps),
    )


def critical_delays(
    topology: Topology,
    gains: FollowerGains = FollowerGains(),
    variant: str = "feedforward",
    yaw_variant: str | None = None,
    dt: float = 0.01,
    max_steps: int = 40,
) -> list[tuple[int, bool]]:
    """The link delays k ≤ ``max_steps`` [control steps] at which the certificate's verdict
    changes, as ``(k, stable from k on)`` pairs, after ``(0, stable at 0)``; a scan of every k."""
    changes, previous = [], None
    for k in range(max_steps + 1):
        stable = stability_certificate(topology, gains, variant, yaw_variant, dt=dt, delay_steps=k).stable
        if stable != previous:
            changes.append((k, stable))
            previous = stable
    return changes


def delay_margin(
    topology: Topology,
    gains: FollowerGains = FollowerGains(),
    variant: str = "feedforward",
    dt: float = 0.01,
    channel: str = "position",
    frequencies: int = 4096,
) -> float:
    r"""The small-gain margin of the delayed laws: below 1, the law is stable for *every* delay.

    Per eigenvalue λ the delayed mode's characteristic equation is
    1 + Φ(z) = (1 − λ) z^{−k} (Φ(z) + z^{−1}) for ``feedforward`` and
    1 + Φ(z) = (1 − λ) z^{−k} Φ(z) for ``printed`` (position), with Φ(z) = αᵀ(zI − A_d)⁻¹B_d
    the chain's loop gain. The own, undelayed feedback 1 + Φ is the joint law's (stable), so if

    .. math::

        \max_λ \max_{|z| = 1} \frac{|1 − λ|\,|Φ(z) + z^{−1}|}{|1 + Φ(z)|} < 1,

    no root can cross the unit circle for any k: the law is delay-independently stable. Returns
    that maximum (on a grid of ``frequencies`` points of the upper unit circle).
    """
    check_variant(variant)
    if variant == "joint":
        raise ValueError("the joint law is centralised: it has no link delay")
    alpha = np.asarray(gains.position if channel == "position" else gains.yaw, dtype=np.float64)
    A, B = chain_discretisation(alpha.size, dt)
    z = np.exp(1j * np.linspace(1e-6, math.pi, frequencies))
    eye = np.eye(alpha.size)
    phi = np.array([alpha @ np.linalg.solve(zz * eye - A, B) for zz in z])
    delayed = phi + (1.0 / z if variant == "feedforward" else 0.0)
    ratio = np.abs(delayed) / np.abs(1.0 + phi)
    spectrum = consensus_spectrum(topology)
    return float(max(abs(1.0 - lam) for lam in spectrum) * ratio.max())
