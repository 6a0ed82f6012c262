r"""The leader: law (21) for altitude and heading, and references for its x/y motion.

The leader is a quadrotor with the same inner loop, so it too obeys p_L'''' = r̄_L,
ψ_L'' = r_L⁴. Law (21), with ``z_L^k`` the z component of ``S_L^k``:

.. math::

    r_L^3 = −λ_z^1 (z_L − h_d) − λ_z^2 ż_L − λ_z^3 z̈_L − λ_z^4 z_L''',\qquad
    r_L^4 = −λ_ψ^1 (ψ_L − ψ_d) − λ_ψ^2 ψ̇_L.

The paper's z axis points down, so h_d = 12 drives z_L to +12 m, as (21) literally says.
For x and y the paper uses a function of time, r_L¹(t) = 0.0002 m/s⁴, r_L²(t) = 0
(:class:`ConstantSnap`); trajectory references (:class:`Circle`, :class:`Waypoints`) are
tracked with ``r = p_ref'''' − Σ_k λ_track^k (S^k − p_ref^{(k−1)})``. :class:`FigureEight` is a
lemniscate; :class:`ReferenceMixture` draws one reference per team and episode (the training
distribution ``leader_reference="random"``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from quadform_env._validation import check_positive, real_array

from .gains import LeaderGains

#: Largest derivative (velocity … snap, SI units) a trajectory reference may ask of the
#: leader; beyond it the reference cannot be flown and its numbers overflow downstream.
MAX_REFERENCE_DERIVATIVE = 1e6


def _check_peaks(peaks, what: str, remedy: str = "lengthen it") -> None:
    """``peaks`` (4,): the largest |velocity|, |acceleration|, |jerk|, |snap| of a reference."""
    names = ("velocity", "acceleration", "jerk", "snap")
    for name, peak in zip(names, peaks, strict=True):
        if not peak <= MAX_REFERENCE_DERIVATIVE:
            raise ValueError(
                f"{what} asks for a peak {name} of {peak:.3g} (SI units), above {MAX_REFERENCE_DERIVATIVE:g}; {remedy}"
            )


def _powers(base: float, scale: float = 1.0) -> list[float]:
    """``scale · base^k`` for k = 1 … 4 in float64, inf where it overflows (Python's own ``**``
    raises ``OverflowError`` instead: a period of 1e-300 s gives ω⁴ ≈ 1.6e1203)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return [float(np.float64(scale) * np.float64(base) ** k) for k in range(1, 5)]


def tracking_command(ff: np.ndarray, ref: np.ndarray, lam: np.ndarray, S_xy: np.ndarray) -> np.ndarray:
    """x/y snap [m/s⁴] (..., 2) of a reference's terms: r = ff − Σ_k λ_k (S^k_xy − ref^k), with
    ``ff`` (..., 2), ``ref`` and the leader's flat x/y state ``S_xy`` (..., 4, 2), ``lam`` (4,)."""
    return ff - np.einsum("k,...kj->...j", lam, S_xy - ref)


class LeaderReference(ABC):
    """How the leader moves in the horizontal plane.

    Every reference is a feed-forward snap plus, optionally, state feedback towards a
    reference path: ``r_xy = ff(t) − Σ_k λ_k (S^k_xy − ref^k(t))`` for k = 1 … 4
    (position, velocity, acceleration, jerk).
    """

    name: str = "reference"
    #: True when ``xy_terms`` does not depend on time (callers may cache it).
    time_invariant: bool = False

    @abstractmethod
    def xy_terms(self, t: np.ndarray, gains: LeaderGains) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(ff, ref, lam)``: feed-forward snap (..., 2) [m/s⁴], reference flat x/y state
        (..., 4, 2) and feedback gains (4,), for times ``t`` of shape (...,)."""

    def xy_command(self, t: np.ndarray, S_xy: np.ndarray, gains: LeaderGains) -> np.ndarray:
        """Snap command for x and y.

        Args:
            t: time since the episode start [s], shape (...,).
            S_xy: the leader's flat x/y state, shape (..., 4, 2) (position, velocity,
                acceleration, jerk).
            gains: the leader's gains (``track`` is used by trajectory references).

        Returns:
            (..., 2) snap [m/s⁴].
        """
        return tracking_command(*self.xy_terms(np.broadcast_to(t, np.shape(S_xy)[:-2]), gains), S_xy)

    def describe(self) -> str:
        return self.name


class ConstantSnap(LeaderReference):
    """Open-loop constant snap, the paper's choice r_L¹ = 0.0002, r_L² = 0 [m/s⁴].

    From rest the leader then travels ``snap · t⁴ / 24`` (833 m in x after 100 s).
    ``ConstantSnap((0, 0))`` holds the leader still in x and y ("hover").
    """

    def __init__(self, snap=(0.0002, 0.0)) -> None:
        snap = real_array(snap, "snap")
        if snap.shape != (2,) or not np.all(np.isfinite(snap)):
            raise ValueError(f"snap must be two finite numbers [m/s^4], got {snap!r}")
        _check_peaks([0.0, 0.0, 0.0, float(np.abs(snap).max())], f"the constant snap {snap.tolist()} m/s^4", "lower it")
        self.snap = snap
        self.name = "hover" if not np.any(snap) else "constant_snap"
        self.time_invariant = True

    def xy_terms(self, t, gains):
        shape = np.shape(t)
        return np.broadcast_to(self.snap, shape + (2,)), np.zeros(shape + (4, 2)), np.zeros(4)

    def derivatives(self, t: np.ndarray) -> np.ndarray:
        """The path that constant snap s draws from rest at the origin, (..., 5, 2):
        p = s t⁴/24, ṗ = s t³/6, p̈ = s t²/2, then s t and s."""
        t = np.asarray(t, dtype=np.float64)[..., None, None]
        powers = np.concatenate([t**4 / 24.0, t**3 / 6.0, t**2 / 2.0, t, np.ones_like(t)], axis=-2)
        return powers * self.snap

    def describe(self) -> str:
        return f"constant snap {self.snap.tolist()} m/s^4"

    def __repr__(self) -> str:
        return f"ConstantSnap(snap={self.snap.tolist()})"


class TrajectoryReference(LeaderReference):
    """A smooth x/y path, tracked with the feed-forward of its snap plus state feedback."""

    @abstractmethod
    def derivatives(self, t: np.ndarray) -> np.ndarray:
        """Reference position and its first four derivatives, shape (..., 5, 2)."""

    def xy_terms(self, t, gains):
        ref = self.derivatives(np.asarray(t, dtype=np.float64))
        return ref[..., 4, :], ref[..., :4, :], np.asarray(gains.track)


class Circle(TrajectoryReference):
    """Circle of ``radius`` [m] flown with ``period`` [s], starting at the origin heading +y.

    p_ref(t) = c + R (cos ωt, sin ωt) with c = (−R, 0), ω = 2π / period. The reference starts
    with speed R ω while the leader starts at rest, so the tracking law has a transient.
    """

    def __init__(self, radius: float = 5.0, period: float = 60.0) -> None:
        self.radius = check_positive(radius, "radius")
        self.period = check_positive(period, "period")
        self.name = "circle"
        omega = 2.0 * math.pi / self.period  # inf for a subnormal period
        _check_peaks(_powers(omega, self.radius), f"the circle period {period} s")

    def derivatives(self, t):
        omega = 2.0 * math.pi / self.period
        phase = omega * np.asarray(t)[..., None]
        out = np.empty(np.shape(t) + (5, 2))
        for k in range(5):
            # d^k/dt^k of (cos, sin)(ωt) = ω^k (cos, sin)(ωt + kπ/2)
            out[..., k, 0] = self.radius * omega**k * np.cos(phase[..., 0] + k * math.pi / 2)
            out[..., k, 1] = self.radius * omega**k * np.sin(phase[..., 0] + k * math.pi / 2)
        out[..., 0, 0] -= self.radius
        return out

    def describe(self) -> str:
        return f"circle of radius {self.radius} m, period {self.period} s"

    def __repr__(self) -> str:
        return f"Circle(radius={self.radius}, period={self.period})"


def _smoothstep9(tau: np.ndarray) -> np.ndarray:
    """σ(τ) = 126τ⁵ − 420τ⁶ + 540τ⁷ − 315τ⁸ + 70τ⁹ and its first four derivatives, (..., 5).

    σ rises from 0 to 1 with its first four derivatives zero at both ends, so a path made of
    such segments has a continuous snap.
    """
    tau = np.clip(tau, 0.0, 1.0)
    return np.power(np.asarray(tau, dtype=np.float64)[..., None], np.arange(10.0)) @ _SMOOTHSTEP_MATRIX


#: (10, 5): column k holds the coefficients of the k-th derivative of σ, by power of τ (so that
#: the powers (1, τ, …, τ⁹) times it give σ and its first four derivatives at once).
_SMOOTHSTEP_MATRIX = np.zeros((10, 5))
for _k in range(5):
    _coefficients = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70]).deriv(_k).coef
    _SMOOTHSTEP_MATRIX[: _coefficients.size, _k] = _coefficients
del _k, _coefficients


class Waypoints(TrajectoryReference):
    """Rest-to-rest segments through ``points`` (K, 2) [m], ``segment_time`` [s] each.

    Each segment follows ``p_a + (p_b − p_a) σ(τ)`` with the 9th-order smoothstep σ, so
    velocity to snap vanish at every waypoint. After the last point the reference holds it;
    with ``loop=True`` it returns to the first point and repeats.
    """

    def __init__(self, points, segment_time: float = 20.0, loop: bool = False) -> None:
        points = real_array(points, "waypoints")
        if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 2:
            raise ValueError(f"waypoints must have shape (K, 2) with K >= 2, got {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError("waypoints must be finite")
        self.segment_time = check_positive(segment_time, "segment_time")
        if not isinstance(loop, (bool, np.bool_)):
            raise TypeError(f"loop must be True or False, got {loop!r}")
        self.loop = bool(loop)
        self.points = np.vstack([points, points[:1]]) if self.loop else points
        self.name = "waypoints"
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # inf: refused just below
            longest = float(np.max(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))
            inverse = _powers(1.0 / self.segment_time)  # (1/T)^k: no OverflowError from T^k at T = 1e200
            peaks = [longest * _SMOOTHSTEP_PEAKS[k] * inverse[k - 1] if longest else 0.0 for k in range(1, 5)]
        _check_peaks(peaks, f"segment_time={segment_time} s over {longest:.3g} m")

    def derivatives(self, t):
        t = np.asarray(t, dtype=np.float64)
        segments = self.points.shape[0] - 1
        position = t / self.segment_time
        if self.loop:
            position = np.mod(position, segments)
        index = np.clip(np.floor(position).astype(np.int64), 0, segments - 1)
        tau = np.clip(position - index, 0.0, 1.0)
        tau = np.where(position >= segments, 1.0, tau)
        sigma = _smoothstep9(tau)  # (..., 5)
        scale = self.segment_time ** -np.arange(5.0)
        start, stop = self.points[index], self.points[index + 1]  # (..., 2)
        out = (sigma * scale)[..., :, None] * (stop - start)[..., None, :]
        out[..., 0, :] += start
        return out

    def describe(self) -> str:
        return f"{self.points.shape[0]} waypoints, {self.segment_time} s per segment"

    def __repr__(self) -> str:
        return f"Waypoints(points={self.points.tolist()}, segment_time={self.segment_time}, loop={self.loop})"


class FigureEight(TrajectoryReference):
    """A figure eight (lemniscate of Gerono) ``size`` [m] wide, flown once per ``period`` [s].

    p_ref(t) = (A sin ωt, (A/2) sin 2ωt) with A = size/2, ω = 2π / period: it starts at the
    origin heading along (1, 1) and crosses itself there every half period. The derivatives
    are d^k/dt^k sin(ct) = c^k sin(ct + kπ/2). Like the circle it starts at speed A ω √2 while
    the leader starts at rest.
    """

    def __init__(self, size: float = 10.0, period: float = 60.0) -> None:
        self.size = check_positive(size, "size")
        self.period = check_positive(period, "period")
        self.name = "figure8"
        omega = 2.0 * math.pi / self.period  # inf for a subnormal period
        # x has A ω^k, y has (A/2)(2ω)^k
        x, y = _powers(omega, 0.5 * self.size), _powers(2.0 * omega, 0.25 * self.size)
        peaks = [max(a, b) for a, b in zip(x, y, strict=True)]
        _check_peaks(peaks, f"the figure eight period {period} s")

    def derivatives(self, t):
        omega = 2.0 * math.pi / self.period
        amplitude = 0.5 * self.size
        t = np.asarray(t, dtype=np.float64)
        out = np.empty(np.shape(t) + (5, 2))
        for k in range(5):
            out[..., k, 0] = amplitude * omega**k * np.sin(omega * t + k * math.pi / 2)
            out[..., k, 1] = 0.5 * amplitude * (2.0 * omega) ** k * np.sin(2.0 * omega * t + k * math.pi / 2)
        return out

    def describe(self) -> str:
        return f"figure eight {self.size} m wide, period {self.period} s"

    def __repr__(self) -> str:
        return f"FigureEight(size={self.size}, period={self.period})"


class ReferenceDraw(NamedTuple):
    """What a :class:`ReferenceMixture` drew for each of B teams: the option ``choice`` (B,)
    int64 and the ``angle`` (B,) [rad] its path is turned by about the vertical axis."""

    choice: np.ndarray
    angle: np.ndarray


class ReferenceMixture(LeaderReference):
    """One of several references per team and episode: a training distribution.

    At each reset a team draws option k with probability ``weights[k]`` (default: equal) and,
    with ``rotate=True``, an angle θ uniform in [0, 2π); its leader then tracks the option's
    path turned by θ, p_ref = R(θ) p_k(t). Every option is tracked with the tracking gains
    λ_track (``lam`` is the same for all teams), constant snap and hover included: their path
    from rest at the origin (:meth:`ConstantSnap.derivatives`) is then a reference like any
    other. In the nominal world the leader starts on that path and stays on it, as under the
    open-loop law; under wind the feedback holds it there.

    Options need a ``derivatives`` method (the trajectories and :class:`ConstantSnap`). The
    draw lives in the :class:`~quadform_env.sim.team.Team`, not here, so :meth:`xy_terms`
    takes it as an argument.
    """

    name = "random"

    def __init__(self, options, weights=None, rotate: bool = True) -> None:
        options = tuple(options)
        if not options:
            raise ValueError("ReferenceMixture.options must hold at least one reference")
        for option in options:
            if not isinstance(option, LeaderReference) or not hasattr(option, "derivatives"):
                raise TypeError(
                    "ReferenceMixture.options must be trajectory references or ConstantSnap "
                    f"(with a derivatives method), got {type(option).__name__}"
                )
        self.options = options
        weights = np.full(len(options), 1.0) if weights is None else real_array(weights, "ReferenceMixture.weights")
        if weights.shape != (len(options),) or not np.all(np.isfinite(weights)) or np.any(weights < 0):
            raise ValueError(f"ReferenceMixture.weights must be {len(options)} finite numbers >= 0, got {weights!r}")
        if not weights.sum() > 0:
            raise ValueError("ReferenceMixture.weights must not all be zero")
        self.weights = weights / weights.sum()
        if not isinstance(rotate, (bool, np.bool_)):
            raise TypeError(f"rotate must be True or False, got {rotate!r}")
        self.rotate = bool(rotate)

    def draw(self, rng: np.random.Generator, size: int) -> ReferenceDraw:
        """Options and angles for ``size`` teams."""
        choice = rng.choice(len(self.options), size=size, p=self.weights).astype(np.int64)
        angle = rng.uniform(0.0, 2.0 * math.pi, size) if self.rotate else np.zeros(size)
        return ReferenceDraw(choice, angle)

    def xy_terms(self, t, gains, draw: ReferenceDraw | None = None):
        """The terms of each team's drawn option at its time, ``t`` (B,); ``draw`` from :meth:`draw`."""
        if draw is None:
            raise TypeError("a ReferenceMixture draws one option per team at reset: pass draw= (a Team does)")
        t = np.asarray(t, dtype=np.float64)
        if t.shape != draw.choice.shape:
            raise ValueError(f"t must have the draw's shape {draw.choice.shape}, got {t.shape}")
        path = np.empty(t.shape + (5, 2))
        for k, option in enumerate(self.options):
            mask = draw.choice == k
            if mask.any():
                path[mask] = option.derivatives(t[mask])
        cos, sin = np.cos(draw.angle)[..., None], np.sin(draw.angle)[..., None]
        turned = np.empty_like(path)
        turned[..., 0] = cos * path[..., 0] - sin * path[..., 1]
        turned[..., 1] = sin * path[..., 0] + cos * path[..., 1]
        return turned[..., 4, :], turned[..., :4, :], np.asarray(gains.track)

    def describe(self) -> str:
        names = ", ".join(option.name for option in self.options)
        return f"one of {names} per episode" + (", turned at random" if self.rotate else "")

    def __repr__(self) -> str:
        options, weights = list(self.options), self.weights.tolist()
        return f"ReferenceMixture(options={options!r}, weights={weights}, rotate={self.rotate})"


def random_reference() -> ReferenceMixture:
    """The training distribution ``leader_reference="random"``: hover, the paper's constant
    snap, a 5 m circle in 60 s, the default waypoints and a 10 m figure eight in 60 s, equally
    likely, each turned by a random angle."""
    return ReferenceMixture(
        (ConstantSnap((0.0, 0.0)), ConstantSnap(), Circle(), leader_reference("waypoints"), FigureEight())
    )


#: max |σ^(k)| over [0, 1] for k = 0 … 4 (σ of :func:`_smoothstep9`).
_SMOOTHSTEP_PEAKS = np.abs(_smoothstep9(np.linspace(0.0, 1.0, 4001))).max(axis=0)


class Leader:
    """The leader's controller: law (21) for z and ψ plus a reference for x and y.

    Args:
        reference: x/y motion (default: the paper's constant snap).
        altitude: desired height h_d [m] (paper: 12; z points down).
        heading: desired heading ψ_d [rad] (paper: π/4).
        gains: λ_z, λ_ψ and the tracking gains.
    """

    def __init__(
        self,
        reference: LeaderReference | None = None,
        altitude: float = 12.0,
        heading: float = math.pi / 4,
        gains: LeaderGains | None = None,
    ) -> None:
        self.reference = ConstantSnap() if reference is None else reference
        if not isinstance(self.reference, LeaderReference):
            raise TypeError(f"reference must be a LeaderReference, got {type(self.reference).__name__}")
        self.altitude = float(altitude)
        self.heading = float(heading)
        if not (math.isfinite(self.altitude) and math.isfinite(self.heading)):
            raise ValueError("altitude and heading must be finite")
        self.gains = LeaderGains() if gains is None else gains

    def command(self, t, flat: np.ndarray) -> np.ndarray:
        """r_L of law (21).

        Args:
            t: time [s], shape broadcastable to the leading shape of ``flat``.
            flat: the leader's flat vector (..., 14) (see :func:`quadform_env.control.consensus.flat_vector`).

        Returns:
            (..., 4) virtual input: snap [m/s⁴] and yaw acceleration [rad/s²].
        """
        ff, ref, lam = self.reference.xy_terms(np.broadcast_to(t, flat.shape[:-1]), self.gains)
        return self.command_from_terms(flat, ff, ref, lam)

    def command_from_terms(self, flat: np.ndarray, ff: np.ndarray, ref: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """r_L of law (21) from the x/y reference's terms (``ff`` (..., 2), ``ref`` (..., 4, 2),
        ``lam`` (4,); see :meth:`LeaderReference.xy_terms`) and the flat vector ``flat`` (..., 14)."""
        S = flat[..., :12].reshape(flat.shape[:-1] + (4, 3))
        r = np.empty(flat.shape[:-1] + (4,))
        r[..., :2] = tracking_command(ff, ref, lam, S[..., :, :2])
        z = S[..., :, 2].copy()
        z[..., 0] -= self.altitude
        r[..., 2] = -z @ np.asarray(self.gains.altitude)
        r[..., 3] = -(self.gains.yaw[0] * (flat[..., 12] - self.heading) + self.gains.yaw[1] * flat[..., 13])
        return r

    def __repr__(self) -> str:
        return f"Leader(reference={self.reference!r}, altitude={self.altitude}, heading={self.heading:.6g})"


def leader_reference(name: str, **kwargs) -> LeaderReference:
    """Build a reference by name: ``constant_snap`` (paper), ``hover``, ``circle``, ``waypoints``,
    ``figure8`` or ``random`` (:func:`random_reference`: one of the five per episode)."""
    if name == "constant_snap":
        return ConstantSnap(**kwargs)
    if name == "hover":
        if kwargs:
            raise TypeError(f"the hover reference takes no options, got {sorted(kwargs)}")
        return ConstantSnap((0.0, 0.0))
    if name == "circle":
        return Circle(**kwargs)
    if name == "waypoints":
        kwargs.setdefault("points", [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
        return Waypoints(**kwargs)
    if name == "figure8":
        return FigureEight(**kwargs)
    if name == "random":
        if kwargs:
            raise TypeError(f"the random reference takes no options (build a ReferenceMixture), got {sorted(kwargs)}")
        return random_reference()
    raise ValueError(f"unknown leader reference {name!r}; choose one of {list(REFERENCE_NAMES)}")


#: The names :func:`leader_reference` knows.
REFERENCE_NAMES = ("constant_snap", "hover", "circle", "waypoints", "figure8", "random")


__all__ = [
    "REFERENCE_NAMES",
    "Circle",
    "ConstantSnap",
    "FigureEight",
    "Leader",
    "LeaderReference",
    "ReferenceDraw",
    "ReferenceMixture",
    "TrajectoryReference",
    "Waypoints",
    "leader_reference",
    "random_reference",
]
