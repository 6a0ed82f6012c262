r"""Certificate of a box of gain factors: every frozen gain vector in it keeps the law stable.

The ``gains`` action mode lets a policy scale the feed-forward law's gains by factors
f_k ∈ [low_k, high_k] ∋ 1 (α_p^k → f_k α_p^k, α_ψ^k → f_{4+k} α_ψ^k). This module decides, before any step,
whether *every* constant factor vector of the box gives a stable sampled-data closed loop on the
env's topology at its control period.

**Why edges suffice.** For an eigenvalue λ of K⁻¹(L + H̄), one error mode of a channel is
w[n+1] = M(α) w[n] with (see :mod:`quadform_env.control.certificate`)

.. math::

    M(α) = \begin{bmatrix} A_d − λ B_d α^T & (1 − λ) B_d \\ −λ α^T & 1 − λ \end{bmatrix}
         = M_0 − λ \begin{bmatrix} B_d \\ 1 \end{bmatrix} [α^T\ 0],

a rank-one dependence on α, so det(zI − M(α)) = det(zI − M₀)(1 + λ [αᵀ 0](zI − M₀)⁻¹[B_d; 1]) is
**affine in α**: the characteristic polynomials of the box form a polytope of monic polynomials
(fixed degree), the affine image of the box. By the Edge Theorem (Bartlett, Hollot and Lin,
1988) such a polytope is Schur stable iff its exposed edges are, and each exposed edge of the
image is the image of an edge of the box. So the box is certified if every one of its
d·2^{d−1} edges (d = 4 gains for position, 2 for yaw) is a Schur-stable segment of polynomials.

**One edge, exactly.** A segment p_t = (1 − t) p₀ + t p₁ of monic real polynomials is mapped by
w = (z + 1)/(z − 1) to q_t(w) = (w − 1)ⁿ p_t((w + 1)/(w − 1)), still affine in t; p_t is Schur iff
q_t is Hurwitz, and q_t's leading coefficient p_t(1) > 0 stays positive between two stable ends.
A root can cross the imaginary axis only where det H(q_t) = 0 (H the n×n Hurwitz matrix, affine in
t; Orlando's formula), i.e. where H(q₁)⁻¹H(q₀) has the eigenvalue −t/(1 − t) < 0. The segment is
therefore stable if both ends are and H(q₁)⁻¹H(q₀) has no negative real eigenvalue (Bialas 1985);
this test is exact up to floating point (an eigenvalue within 1e-9 of the negative real axis
counts as on it, which can only reject).

**What is guaranteed, and what is not.** Guaranteed: every factor vector f in the box, frozen in
time and the same for every follower, gives a stable closed loop of the decentralised law at
this dt on this topology (real spectrum, i.e. undirected graphs; for a directed graph's complex
λ the edges are only sampled on a grid and the result says ``exact=False``). Not covered:
**gains that switch** from step to step (a policy's normal behaviour: stability of every frozen
member does not imply stability under switching), and different factors on different followers
(the team then no longer splits into one mode per λ).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from quadform_env._validation import real_array

from .certificate import _closed_loop, consensus_spectrum
from .gains import FollowerGains
from .graph import Topology

#: Points per edge of the grid used for complex eigenvalues (directed graphs).
EDGE_GRID = 21


def box_vertices(alpha: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(2^d, d) vertices of the box α ⊙ [low, high] (factors per gain)."""
    corners = np.array(list(itertools.product(*zip(low, high, strict=True))))
    return corners * alpha[None]


def box_edges(alpha: np.ndarray, low: np.ndarray, high: np.ndarray):
    """The d·2^{d−1} edges of the box α ⊙ [low, high] as pairs of vertices (gain vectors)."""
    d = alpha.size
    for axis in range(d):
        others = [(low[k], high[k]) for k in range(d) if k != axis]
        for rest in itertools.product(*others):
            start = np.insert(np.array(rest, dtype=np.float64), axis, low[axis]) * alpha
            stop = np.insert(np.array(rest, dtype=np.float64), axis, high[axis]) * alpha
            yield start, stop


def characteristic(lam: complex, alpha: np.ndarray, dt: float, channel: str) -> np.ndarray:
    """Coefficients (highest first) of det(zI − M(α)) of one feed-forward mode."""
    return np.poly(_closed_loop("feedforward", lam, alpha, dt, channel))


def bilinear(p: np.ndarray) -> np.ndarray:
    """q(w) = (w − 1)ⁿ p((w + 1)/(w − 1)) (highest first): Schur p ⇔ Hurwitz q."""
    n = p.size - 1
    q = np.zeros(n + 1)
    for k, c in enumerate(p[::-1]):  # c multiplies z^k
        term = np.array([c])
        for _ in range(k):
            term = np.polymul(term, [1.0, 1.0])
        for _ in range(n - k):
            term = np.polymul(term, [1.0, -1.0])
        q = np.polyadd(q, term)
    return np.asarray(q, dtype=np.float64)


def hurwitz_matrix(q: np.ndarray) -> np.ndarray:
    """The n×n Hurwitz matrix H[i, j] = b_{2j − i + 1} of q = b₀wⁿ + … + b_n."""
    n = q.size - 1
    H = np.zeros((n, n), dtype=q.dtype)
    for i in range(n):
        for j in range(n):
            k = 2 * j - i + 1
            if 0 <= k <= n:
                H[i, j] = q[k]
    return H


def schur_stable(p: np.ndarray) -> bool:
    return bool(np.max(np.abs(np.roots(p))) < 1.0)


def segment_stable(p0: np.ndarray, p1: np.ndarray) -> bool:
    """Whether every (1 − t) p₀ + t p₁, t ∈ [0, 1], is Schur stable (real coefficients; exact)."""
    if not (schur_stable(p0) and schur_stable(p1)):
        return False
    q0, q1 = bilinear(p0.real), bilinear(p1.real)
    eigenvalues = np.linalg.eigvals(np.linalg.solve(hurwitz_matrix(q1), hurwitz_matrix(q0)))
    on_negative_axis = (np.abs(eigenvalues.imag) <= 1e-9 * np.maximum(1.0, np.abs(eigenvalues))) & (
        eigenvalues.real < 0
    )
    return not bool(on_negative_axis.any())


#: The ``gains`` mode's default box of factors per gain (α_p¹ … α_p⁴, α_ψ¹, α_ψ²): each in
#: [1/1.4, 1.4], except α_p⁴ in [1/1.4, 1]. Why so narrow: at the training task's dt = 0.05 s
#: raising α_p⁴ by 5 % destabilises the Nyquist mode of the largest λ (1.879) on the paper's ring,
#: and with α_p¹ … α_p³ free in [1/1.6, 1.6] a corner (α¹ up, α², α³ down) loses the slowest
#: mode (λ = 0.121). The default box is certified at dt = 0.05 and 0.01 on the paper's ring
#: (worst vertex max Re −0.067 s⁻¹).
DEFAULT_GAIN_BOX = ((1 / 1.4, 1.4),) * 3 + ((1 / 1.4, 1.0),) + ((1 / 1.4, 1.4),) * 2

#: A wider box for learning (the ``FormationRobustGains-v0`` task): α_p¹ in [1, 4.5], α_p² in
#: [1, 2], α_p³ in [0.9, 1.4], α_p⁴ in [0.7, 1], α_ψ¹ in [0.5, 4.5], α_ψ² in [0.9, 1.6]. It holds
#: the gains CMA-ES tuned on the ``standard`` suite (factors 4.0, 1.66, 0.95, 0.73, 4.0, 1.49),
#: so a policy can reach them. It sits near the edge of stability: with α_p⁴'s floor at 0.6
#: instead of 0.7 the slowest mode (λ = 0.121) is lost on the α¹ edge at α² × 2, α³ × 0.9.
#: Certified on the paper's ring at dt = 0.05 s (worst vertex max Re −0.019 s⁻¹).
LEARNING_GAIN_BOX = ((1.0, 4.5), (1.0, 2.0), (0.9, 1.4), (0.7, 1.0), (0.5, 4.5), (0.9, 1.6))


#: Gain boxes by name (the ``gain_box`` option also takes a name).
NAMED_GAIN_BOXES = {"default": DEFAULT_GAIN_BOX, "learning": LEARNING_GAIN_BOX}


def gain_box_factors(box) -> np.ndarray:
    """(6, 2) [low, high] factors from ``box``: a name of :data:`NAMED_GAIN_BOXES`, a number
    s ≥ 1 (every gain in [1/s, s]) or six (low, high) pairs with 0 < low ≤ 1 ≤ high; anything
    else raises ``ValueError`` naming ``gain_box``."""
    if isinstance(box, str):
        if box not in NAMED_GAIN_BOXES:
            raise ValueError(f"unknown gain_box {box!r}; named boxes: {sorted(NAMED_GAIN_BOXES)}")
        box = NAMED_GAIN_BOXES[box]
    factors = real_array(box, "gain_box")  # a name, a number or six pairs: nothing else
    if factors.ndim == 0:
        scale = float(factors)
        if not (math.isfinite(scale) and scale >= 1.0):
            raise ValueError(f"gain_box must be a number >= 1 or six (low, high) factor pairs, got {box!r}")
        return np.tile([1.0 / scale, scale], (6, 1))
    if factors.shape != (6, 2) or not np.all(np.isfinite(factors)):
        raise ValueError(
            f"gain_box needs six (low, high) factor pairs (alpha_p^1..4, alpha_psi^1..2), got shape {factors.shape}"
        )
    if np.any(factors[:, 0] <= 0) or np.any(factors[:, 0] > 1) or np.any(factors[:, 1] < 1):
        raise ValueError(f"gain_box factors need 0 < low <= 1 <= high (a = 0 is the law), got {factors.tolist()}")
    return factors


@dataclass(frozen=True)
class GainBoxCertificate:
    """The verdict on a box of gain factors."""

    factors: tuple  #: (6, 2) [low, high] per gain
    dt: float
    stable: bool
    exact: bool  #: True when every λ is real (edge test exact); False: edges sampled on a grid
    worst_vertex_rate: float  #: largest mode real part [1/s] over the box's vertices
    failure: str  #: "" or where the first unstable edge was found

    @property
    def verdict(self) -> str:
        word = "stable" if self.stable else "UNSTABLE"
        how = "edge theorem, exact" if self.exact else "vertices and a grid on the edges"
        text = f"gain box {[list(map(float, f)) for f in self.factors]}: {word} ({how}); worst vertex max Re = "
        return text + f"{self.worst_vertex_rate:+.4f} 1/s" + (f"; {self.failure}" if self.failure else "")


def certify_gain_box(
    topology: Topology, gains: FollowerGains = FollowerGains(), box=DEFAULT_GAIN_BOX, dt: float = 0.05
) -> GainBoxCertificate:
    """Certify the box of the feed-forward law's gains α_p ⊙ [low, high]⁴ × α_ψ ⊙ [low, high]²
    (``box`` as :func:`gain_box_factors` reads it) on ``topology`` at ``dt`` [s] (module docstring)."""
    factors = gain_box_factors(box)
    key = (topology.name, consensus_spectrum(topology).tobytes(), gains, factors.tobytes(), float(dt))
    if key not in _CACHE:
        _CACHE[key] = _certify(consensus_spectrum(topology), gains, factors, float(dt))
    return _CACHE[key]


_CACHE: dict = {}


def _certify(spectrum, gains, factors, dt) -> GainBoxCertificate:
    spectrum = np.unique(np.round(spectrum, 12))
    exact = bool(np.all(np.abs(spectrum.imag) < 1e-12))
    worst, failure = -math.inf, ""
    channels = (
        ("position", np.asarray(gains.position), factors[:4]),
        ("yaw", np.asarray(gains.yaw), factors[4:]),
    )
    for channel, alpha, box in channels:
        for lam in spectrum:
            lam = complex(lam.real, 0.0) if exact else complex(lam)
            for vertex in box_vertices(alpha, box[:, 0], box[:, 1]):
                mu = np.linalg.eigvals(_closed_loop("feedforward", lam, vertex, dt, channel))
                worst = max(worst, float(np.log(np.max(np.abs(mu))) / dt))
            if failure:
                continue
            for start, stop in box_edges(alpha, box[:, 0], box[:, 1]):
                if exact:
                    ok = segment_stable(
                        characteristic(lam.real, start, dt, channel).real,
                        characteristic(lam.real, stop, dt, channel).real,
                    )
                else:
                    ok = all(
                        schur_stable(characteristic(lam, (1 - t) * start + t * stop, dt, channel))
                        for t in np.linspace(0.0, 1.0, EDGE_GRID)
                    )
                if not ok:
                    failure = f"{channel} channel, λ = {lam.real:.4f}: edge {np.round(start, 4)} – {np.round(stop, 4)}"
                    break
    stable = not failure and worst < 0.0
    return GainBoxCertificate(tuple(map(tuple, factors)), dt, stable, exact, worst, failure)


__all__ = [
    "DEFAULT_GAIN_BOX",
    "LEARNING_GAIN_BOX",
    "NAMED_GAIN_BOXES",
    "GainBoxCertificate",
    "bilinear",
    "box_edges",
    "box_vertices",
    "certify_gain_box",
    "characteristic",
    "gain_box_factors",
    "hurwitz_matrix",
    "segment_stable",
]
