r"""Forces on the translational dynamics: a constant force, and wind (mean, Dryden gusts and
random impulses) acting through rotor drag.

Both enter the plant as v̇ = g e₃ − (T/M_p) a + F/M_p (:func:`~quadform_env.physics.dynamics.plant_model`),
held over each control step, and are invisible to the observations and the laws except through
the motion they cause (the flat outputs are the nominal model's).

**Steady offset.** The consensus laws have no integral action. A constant force F_i on follower
i, with the leader hovering, leaves the steady slot error (derived in
:mod:`quadform_env.disturbances.theory`)

.. math::

    e_i = \frac{α_p^3}{α_p^1}\,\frac{F_i}{M} \quad\text{(23.3 s² × F_i / M with the paper's gains)}.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np
import scipy.linalg

from quadform_env._numba import njit
from quadform_env.physics import layout as L
from quadform_env.sim.effects import Effect, any_active, register_effect, team_rows
from quadform_env.sim.streams import draws_numpy, team_draws

from ._values import Values, affected_agents, check_probability

#: Feet per metre conversions of MIL-F-8785C's low-altitude model.
FOOT = 0.3048


def _count_and_values(values: Values, scenario, leader: bool) -> int:
    count = affected_agents(scenario.num_followers, leader)
    values.check_count(count, "follower and the leader" if leader else "follower")
    return count


# ------------------------------------------------------------------------ constant force
@dataclass(frozen=True)
class ConstantForce(Effect):
    """A constant force F [N] (world frame, z down) on the followers, and on the leader if named.

    Attributes:
        force: one 3-vector for every affected agent, one per agent ((N, 3), or (N + 1, 3) with
            the leader last), or a range ``(low, high)`` of 3-vectors drawn per agent and
            episode. Default (0.1, 0, 0) N.
        leader: whether the leader feels it too (default: followers only).
    """

    force: object = (0.1, 0.0, 0.0)
    leader: bool = False
    slot: ClassVar[str] = "force"
    _values: Values = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_values", Values(self.force, "ConstantForce.force", vector=True))

    def bind(self, scenario, batch_size: int):
        _count_and_values(self._values, scenario, self.leader)
        return ForceData(np.zeros(batch_size, dtype=bool), np.zeros((batch_size, scenario.num_followers + 1, 3)))

    def reset(self, data, rng, teams, world, arrays, scenario) -> None:
        count, rows = affected_agents(scenario.num_followers, self.leader), team_rows(teams)
        data.force[rows] = 0.0
        data.force[rows, :count] = self._values.draw(rng, teams.size, count)

    def numpy_stage(self, data, world, arrays, settings) -> None:
        world.force[data.active] += data.force[data.active]


class ForceData(NamedTuple):
    active: np.ndarray  #: (B,)
    force: np.ndarray  #: (B, A, 3) [N], zero on unaffected agents


@njit
def constant_force_stage(data, lo, hi, world, arrays, settings):
    """Adds the constant forces of teams ``lo`` … ``hi − 1`` (numpy twin:
    :meth:`ConstantForce.numpy_stage`)."""
    for b in range(lo, hi):
        if data.active[b]:
            for a in range(world.force.shape[1]):
                for k in range(3):
                    world.force[b, a, k] += data.force[b, a, k]


register_effect(ConstantForce, ForceData, constant_force_stage, teams=True)


# --------------------------------------------------------------------------------- wind
def dryden_scales(altitude: float, wind_at_20ft: float) -> tuple[np.ndarray, np.ndarray]:
    r"""MIL-F-8785C low-altitude Dryden turbulence: the length scales L (3,) [m] and intensities
    σ (3,) [m/s] of the (along-wind u, cross-wind v, vertical w) gust components.

    With h the altitude in feet (clipped to 10 … 1000 ft) and W₂₀ the wind speed at 20 ft:

    .. math::

        L_w = h,\quad L_u = L_v = \frac{h}{(0.177 + 0.000823 h)^{1.2}},\qquad
        σ_w = 0.1 W_{20},\quad σ_u = σ_v = \frac{σ_w}{(0.177 + 0.000823 h)^{0.4}}.

    (W₂₀ of 15, 30 and 45 knots are the specification's light, moderate and severe.)
    """
    h = min(1000.0, max(10.0, altitude / FOOT))
    factor = 0.177 + 0.000823 * h
    lengths = np.array([h / factor**1.2, h / factor**1.2, h]) * FOOT
    sigma_w = 0.1 * wind_at_20ft
    return lengths, np.array([sigma_w / factor**0.4, sigma_w / factor**0.4, sigma_w])


def dryden_filters(lengths: np.ndarray, airspeed: float, dt: float):
    r"""Exact discretisations over ``dt`` of the Dryden shaping filters, scaled to unit
    stationary variance (multiply by σ).

    Along-wind u: H_u(s) ∝ 1/(1 + T_u s), sampled exactly as the Gauss–Markov recursion
    u⁺ = e^{−dt/T_u} u + √(1 − e^{−2 dt/T_u}) n. Cross-wind and vertical (v, w):
    H(s) ∝ (1 + √3 T s)/(1 + T s)², in controllable form x' = A x + B n with A = [[0, 1],
    [−1/T², −2/T]], B = (0, 1), y = C x, C = (1/T², √3/T), sampled with van Loan's method:
    x⁺ = A_d x + chol(Q_d) n, Q_d = ∫₀^{dt} e^{As} B Bᵀ e^{Aᵀs} ds. Here T = L/V with V the
    airspeed (frozen turbulence). Returns ``(a_u, b_u)`` and, for v and w, ``(A_d, chol(Q_d),
    C, chol(P))`` with P the stationary covariance (C P Cᵀ = 1 after scaling).
    """
    times = lengths / airspeed
    a_u = math.exp(-dt / times[0])
    first = (a_u, math.sqrt(1.0 - a_u * a_u))
    second = []
    for t in times[1:]:
        a = np.array([[0.0, 1.0], [-1.0 / t**2, -2.0 / t]])
        b = np.array([[0.0], [1.0]])
        block = np.zeros((4, 4))
        block[:2, :2], block[:2, 2:], block[2:, 2:] = -a, b @ b.T, a.T
        van_loan = scipy.linalg.expm(block * dt)
        a_d = van_loan[2:, 2:].T
        q_d = a_d @ van_loan[:2, 2:]
        q_d = 0.5 * (q_d + q_d.T)
        p = scipy.linalg.solve_discrete_lyapunov(a_d, q_d)
        c = np.array([1.0 / t**2, math.sqrt(3.0) / t])
        c = c / math.sqrt(c @ p @ c)
        second.append((a_d, np.linalg.cholesky(q_d), c, np.linalg.cholesky(p)))
    return first, second


@dataclass(frozen=True)
class Wind(Effect):
    r"""Wind: a mean wind plus Dryden turbulence plus random impulses, as a force through rotor drag.

    The air moves at w = w̄ + g(t) (world frame, z down) [m/s]; a quadrotor moving at v feels
    the rotor drag F = c_d (w − v), linear in the airspeed as for small multirotors (c_d ≈ 0.1 …
    0.5 N s/m for a 1.5 kg vehicle). The gust g(t) is one Dryden field per team (the team spans
    a few metres, the length scales tens of metres): along-wind u, cross-wind v (horizontal, perpendicular
    to the mean wind; x and y without one) and vertical w components with the
    MIL-F-8785C low-altitude scales and intensities of :func:`dryden_scales` at ``altitude``,
    sampled exactly per control step (:func:`dryden_filters`) with the airspeed V of the frozen
    turbulence (default max(|w̄|, 1 m/s)). Impulses: each affected agent, independently, with
    ``impulse_probability`` per control step, receives a force of ``impulse_force`` [N] in a
    uniformly random direction for that one step.

    Attributes:
        mean: w̄ [m/s], a 3-vector or a range of 3-vectors drawn per episode (default (0.5, 0, 0)).
        wind_at_20ft: W₂₀ [m/s] setting σ (0: no turbulence; default 2).
        altitude: h [m] for the scales (default 10).
        airspeed: V [m/s] (default: max(|w̄|, 1)).
        drag: c_d [N s/m] (default 0.2), a number or a range drawn per episode.
        impulse_probability: per agent and control step (default 0).
        impulse_force: [N] (default 0).
        leader: whether the leader feels it too (default: followers only).
    """

    mean: object = (0.5, 0.0, 0.0)
    wind_at_20ft: float = 2.0
    altitude: float = 10.0
    airspeed: float | None = None
    drag: object = 0.2
    impulse_probability: float = 0.0
    impulse_force: float = 0.0
    leader: bool = False
    slot: ClassVar[str] = "force"
    _mean: Values = field(init=False, repr=False, compare=False)
    _drag: Values = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        mean = Values(self.mean, "Wind.mean", vector=True)
        if mean.fixed is not None and mean.fixed.ndim != 1:
            raise ValueError("Wind.mean is one 3-vector for the team (or a range), not one per agent")
        object.__setattr__(self, "_mean", mean)
        drag = Values(self.drag, "Wind.drag", minimum=0.0)
        if drag.fixed is not None and drag.fixed.ndim != 0:
            raise ValueError("Wind.drag is one number (or a range), not one per agent")
        object.__setattr__(self, "_drag", drag)
        Values(self.wind_at_20ft, "Wind.wind_at_20ft", minimum=0.0)
        Values(self.altitude, "Wind.altitude", minimum=0.0, strict=True)
        if self.airspeed is not None:
            Values(self.airspeed, "Wind.airspeed", minimum=0.0, strict=True)
        check_probability(self.impulse_probability, "Wind.impulse_probability")
        Values(self.impulse_force, "Wind.impulse_force", minimum=0.0)

    def bind(self, scenario, batch_size: int):
        b, agents = batch_size, scenario.num_followers + 1
        return WindData(
            active=np.zeros(b, dtype=bool),
            purpose=np.zeros(1, dtype=np.uint64),
            mean=np.zeros((b, 3)),
            drag=np.zeros(b),
            axes=np.zeros((b, 3, 3)),
            sigma=np.zeros((b, 3)),
            along=np.zeros((b, 2)),
            filters=np.zeros((b, 2, 3, 2, 2)),
            outputs=np.zeros((b, 2, 2)),
            gust_state=np.zeros((b, 5)),
            gust=np.zeros((b, 3)),
            affected=np.zeros((b, agents)),
            impulse=np.zeros((b, 2)),
        )

    def _filters(self, control_period: float):
        """σ (3,), the u recursion (2,), the v and w filters (2, 3, 2, 2) and outputs (2, 2)
        of this wind at ``control_period`` (computed once per control period)."""
        return self._derived(("filters", control_period), lambda: self._make_filters(control_period))

    def _make_filters(self, control_period: float):
        lengths, sigma = dryden_scales(float(self.altitude), float(self.wind_at_20ft))
        speed = np.linalg.norm(self._mean.high if self._mean.fixed is None else self._mean.fixed)
        airspeed = float(self.airspeed) if self.airspeed is not None else max(float(speed), 1.0)
        (a_u, b_u), second = dryden_filters(lengths, airspeed, control_period)
        filters = np.zeros((2, 3, 2, 2))  # (v, w) × (A_d, chol Q_d, chol P)
        outputs = np.zeros((2, 2))
        for k, (a_d, q_chol, c, p_chol) in enumerate(second):
            filters[k] = (a_d, q_chol, p_chol)
            outputs[k] = c
        return np.asarray(sigma, dtype=np.float64), np.array([a_u, b_u]), filters, outputs

    def _affected(self, followers: int, agents: int) -> np.ndarray:
        """(A,) 1 on the agents this wind acts on, 0 elsewhere (made once)."""

        def make() -> np.ndarray:
            row = np.zeros(agents)
            row[: affected_agents(followers, self.leader)] = 1.0
            return row

        return self._derived(("affected", followers, agents), make)

    def reset(self, data, rng, teams, world, arrays, scenario) -> None:
        sigma, along, filters, outputs = self._filters(scenario.control_period)
        rows = team_rows(teams)
        data.sigma[rows], data.along[rows], data.filters[rows], data.outputs[rows] = sigma, along, filters, outputs
        data.affected[rows] = self._affected(scenario.num_followers, data.affected.shape[1])
        data.impulse[rows] = (self.impulse_probability, self.impulse_force)
        mean = self._mean.draw(rng, teams.size, 1)[:, 0]
        data.mean[rows] = mean
        data.drag[rows] = self._drag.draw(rng, teams.size, 1)[:, 0]
        data.axes[rows] = wind_axes(mean)
        start = rng.standard_normal((teams.size, 5))  # the stationary distribution
        data.gust_state[rows, 0] = start[:, 0]
        for k in range(2):
            data.gust_state[rows, 1 + 2 * k : 3 + 2 * k] = start[:, 1 + 2 * k : 3 + 2 * k] @ filters[k, 2].T

    def numpy_stage(self, data, world, arrays, settings) -> None:
        on = data.active
        b, agents = on.size, data.affected.shape[1]
        normals = np.zeros((b, 5))
        draws_numpy(world, arrays.steps, data.purpose[0], on, normals, True)
        x = data.gust_state
        x[on, 0] = data.along[on, 0] * x[on, 0] + data.along[on, 1] * normals[on, 0]
        for k in range(2):
            state = x[on, 1 + 2 * k : 3 + 2 * k]
            noise = normals[on, 1 + 2 * k : 3 + 2 * k]
            x[on, 1 + 2 * k : 3 + 2 * k] = np.einsum("bij,bj->bi", data.filters[on, k, 0], state) + np.einsum(
                "bij,bj->bi", data.filters[on, k, 1], noise
            )
        components = np.stack(
            [
                x[:, 0],
                np.einsum("bj,bj->b", x[:, 1:3], data.outputs[:, 0]),
                np.einsum("bj,bj->b", x[:, 3:5], data.outputs[:, 1]),
            ],
            axis=-1,
        )
        gust = np.einsum("bij,bj->bi", data.axes, data.sigma * components)
        data.gust[on] = gust[on]
        air = data.mean + data.gust  # (B, 3)
        drag = data.drag[:, None, None] * (air[:, None, :] - arrays.state[..., L.VELOCITY])
        impulses = np.zeros((b, agents, 3))
        kicked = on & (data.impulse[:, 0] > 0.0) & (data.impulse[:, 1] > 0.0)
        if kicked.any():
            u, direction = np.zeros((b, agents)), np.ones((b, agents, 3))
            draws_numpy(world, arrays.steps, data.purpose[0] + np.uint64(1), kicked, u, False)
            draws_numpy(world, arrays.steps, data.purpose[0] + np.uint64(2), kicked, direction, True)
            direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
            hit = (u < data.impulse[:, :1]) & kicked[:, None]
            impulses = np.where(hit[..., None], data.impulse[:, 1, None, None] * direction, 0.0)
        force = (drag + impulses) * data.affected[:, :, None]
        world.force[on] += force[on]


def wind_axes(mean: np.ndarray) -> np.ndarray:
    """(T, 3, 3) columns: the along-wind, cross-wind and vertical unit vectors for mean winds (T, 3)."""
    axes = np.zeros((mean.shape[0], 3, 3))
    for t, (x, y) in enumerate(mean[:, :2].tolist()):  # a team reset draws one: floats, not arrays
        speed = math.sqrt(x * x + y * y)  # the arithmetic of np.linalg.norm
        along_x, along_y = (x / speed, y / speed) if speed > 1e-9 else (1.0, 0.0)
        axes[t] = ((along_x, -along_y, 0.0), (along_y, along_x, 0.0), (0.0, 0.0, 1.0))
    return axes


class WindData(NamedTuple):
    active: np.ndarray  #: (B,)
    purpose: np.ndarray  #: (1,) uint64 the purpose word of its draws (normals; + 1 impulse hits, + 2 directions)
    mean: np.ndarray  #: (B, 3) w̄ [m/s]
    drag: np.ndarray  #: (B,) c_d [N s/m]
    axes: np.ndarray  #: (B, 3, 3) along-wind, cross-wind, vertical unit vectors (columns)
    sigma: np.ndarray  #: (B, 3) σ_u, σ_v, σ_w [m/s]
    along: np.ndarray  #: (B, 2) the u recursion's (a, b)
    filters: np.ndarray  #: (B, 2, 3, 2, 2) v and w: A_d, chol(Q_d), chol(P)
    outputs: np.ndarray  #: (B, 2, 2) v and w: C (unit stationary variance)
    gust_state: np.ndarray  #: (B, 5) u, then the v and w filter states
    gust: np.ndarray  #: (B, 3) the gust velocity of the step [m/s]
    affected: np.ndarray  #: (B, A) 1 where the agent feels the wind
    impulse: np.ndarray  #: (B, 2) impulse probability per agent and step, impulse force [N]


@njit
def wind_stage(data, lo, hi, world, arrays, settings):
    """Gusts and wind forces of teams ``lo`` … ``hi − 1``, with the step's draws from each
    team's stream (numpy twin: :meth:`Wind.numpy_stage`)."""
    if not any_active(data.active, lo, hi):
        return
    force = world.force  # a local name: see broadcast_teams
    agents = force.shape[1]
    components, normals = np.empty(3), np.empty(5)
    hits, directions = np.empty(agents), np.empty(3 * agents)
    block = np.empty(12)  # the draws that hold one agent's direction (entries 3a … 3a + 2)
    x, f = data.gust_state, data.filters  # f[b, k, 0]: A_d, f[b, k, 1]: chol(Q_d)
    for b in range(lo, hi):
        if not data.active[b]:
            continue
        seed, episode, step = world.stream_seed[b], world.stream_episode[b], arrays.steps[b]
        team_draws(seed, episode, step, data.purpose[0], normals, True)
        kicked = data.impulse[b, 0] > 0.0 and data.impulse[b, 1] > 0.0
        if kicked:
            team_draws(seed, episode, step, data.purpose[0] + np.uint64(1), hits, False)
            for a in range(agents):  # directions only where a kick lands (the same numbers)
                if hits[a] < data.impulse[b, 0]:
                    first = (3 * a) // 4 * 4  # the first draw of the block that holds entry 3a
                    word = data.purpose[0] + np.uint64(2)
                    team_draws(seed, episode, step, word, block[: 3 * a + 3 - first], True, first // 4)
                    for k in range(3):
                        directions[3 * a + k] = block[3 * a + k - first]
        x[b, 0] = data.along[b, 0] * x[b, 0] + data.along[b, 1] * normals[0]
        components[0] = x[b, 0]
        for k in range(2):
            s0, s1 = x[b, 1 + 2 * k], x[b, 2 + 2 * k]
            n0, n1 = normals[1 + 2 * k], normals[2 + 2 * k]
            x[b, 1 + 2 * k] = (
                f[b, k, 0, 0, 0] * s0 + f[b, k, 0, 0, 1] * s1 + (f[b, k, 1, 0, 0] * n0 + f[b, k, 1, 0, 1] * n1)
            )
            x[b, 2 + 2 * k] = (
                f[b, k, 0, 1, 0] * s0 + f[b, k, 0, 1, 1] * s1 + (f[b, k, 1, 1, 0] * n0 + f[b, k, 1, 1, 1] * n1)
            )
            components[1 + k] = x[b, 1 + 2 * k] * data.outputs[b, k, 0] + x[b, 2 + 2 * k] * data.outputs[b, k, 1]
        for i in range(3):
            value = 0.0
            for j in range(3):
                value += data.axes[b, i, j] * (data.sigma[b, j] * components[j])
            data.gust[b, i] = value
        for a in range(agents):
            scale = 0.0
            if kicked and hits[a] < data.impulse[b, 0]:
                d0, d1, d2 = directions[3 * a], directions[3 * a + 1], directions[3 * a + 2]
                scale = data.impulse[b, 1] / np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            for k in range(3):
                air = data.mean[b, k] + data.gust[b, k]
                drag = data.drag[b] * (air - arrays.state[b, a, L.VELOCITY_X + k])
                kick = scale * directions[3 * a + k] if scale > 0.0 else 0.0
                force[b, a, k] += (drag + kick) * data.affected[b, a]


register_effect(Wind, WindData, wind_stage, teams=True)

__all__ = ["ConstantForce", "Wind", "dryden_filters", "dryden_scales", "wind_axes"]
