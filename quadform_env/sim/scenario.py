r"""Scenarios: who flies, how they start, how long, and the safety limits that end an episode.

A team is stored as one array ``(..., N + 1, 14)``: followers ``0 … N−1`` first, the leader
last (index ``N``, :data:`LEADER`).

The paper's scenario (section V) leaves the topology, the initial state and the horizon
open; :func:`paper_scenario` fixes them as follows:

- ring 1−2−3−4−5−6−1, leader heard by followers 1 and 4 (H_a = [1, 0, 0, 1, 0, 0]);
- everyone hovering at t = 0 (v = 0, ζ = M g, ξ = 0, angles and rates 0), the leader at the
  origin with ψ = 0, the followers at [2, 3, −0.5], [3.5, −1, −1.5], [1, −3, −2],
  [−2.5, −1.5, −1], [−1.5, 2, 0], [0.5, 0.5, −2] with ψ = 0 (initial formation error 3.08 m);
- horizon 100 s, control period 0.01 s, one RK4 substep.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from quadform_env._numba import AVAILABLE as COMPILED
from quadform_env._numba import njit
from quadform_env._validation import check_count, check_nonnegative, check_positive, check_real
from quadform_env.control.formation import Formation
from quadform_env.control.gains import FollowerGains
from quadform_env.control.graph import Topology
from quadform_env.control.leader import Leader
from quadform_env.physics import QuadrotorParams, hover_state
from quadform_env.physics import layout as L

from .effects import Effect, EpisodeMixture
from .obstacles import ObstacleLayout, ObstacleSensing

#: Index of the leader in a team array (..., N + 1, 14): the last row.
LEADER = -1

#: Most RK4 substeps per control period (more would only spend time below round-off).
MAX_SUBSTEPS = 10_000

#: Teams of up to this many agents are handled pairwise (collision checks inside the step,
#: the separation of a random start); larger teams use a k-d tree.
PAIRWISE_MAX_AGENTS = 64

PAPER_FOLLOWER_POSITIONS = (
    (2.0, 3.0, -0.5),
    (3.5, -1.0, -1.5),
    (1.0, -3.0, -2.0),
    (-2.5, -1.5, -1.0),
    (-1.5, 2.0, 0.0),
    (0.5, 0.5, -2.0),
)


class InitialState(ABC):
    """How a team starts: returns team states of shape ``(*batch, N + 1, 14)``."""

    @abstractmethod
    def sample(
        self,
        rng: np.random.Generator,
        formation: Formation,
        params: QuadrotorParams,
        batch: tuple[int, ...] = (),
    ) -> np.ndarray: ...

    def check(self, formation: Formation) -> None:  # noqa: B027 (optional hook, no-op by default)
        """Raise ``ValueError`` if this start cannot place ``formation``'s followers (called
        when a :class:`Scenario` is built, so that a mismatch is reported before any reset)."""


def _finite_array(value, name: str, shape=None) -> np.ndarray:
    """``value`` as a finite float64 array (of ``shape`` when given), or a ``ValueError`` naming it."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real numbers, got {value!r}") from None
    if shape is not None and array.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {array.tolist()}")
    return array


@dataclass(frozen=True)
class FixedStart(InitialState):
    """Everyone hovering at given positions [m] and yaws [rad] (deterministic).

    Attributes:
        follower_positions: (N, 3).
        follower_yaws: (N,) or a scalar.
        leader_position: (3,).
        leader_yaw: scalar.
    """

    follower_positions: tuple = PAPER_FOLLOWER_POSITIONS
    follower_yaws: tuple | float = 0.0
    leader_position: tuple = (0.0, 0.0, 0.0)
    leader_yaw: float = 0.0

    def __post_init__(self) -> None:
        positions = _finite_array(self.follower_positions, "FixedStart.follower_positions")
        if positions.ndim != 2 or positions.shape[1] != 3:
            raise ValueError(f"FixedStart.follower_positions must have shape (N, 3), got {positions.shape}")
        yaws = _finite_array(self.follower_yaws, "FixedStart.follower_yaws")
        if yaws.ndim > 1 or (yaws.ndim == 1 and yaws.shape != (positions.shape[0],)):
            raise ValueError(
                f"FixedStart.follower_yaws must be a scalar or have shape ({positions.shape[0]},), got {yaws.shape}"
            )
        _finite_array(self.leader_position, "FixedStart.leader_position", (3,))
        check_real(self.leader_yaw, "FixedStart.leader_yaw")

    def check(self, formation: Formation) -> None:
        count = np.shape(self.follower_positions)[0]
        if count != formation.num_followers:
            raise ValueError(
                f"FixedStart.follower_positions holds {count} followers but the formation has {formation.num_followers}"
            )

    def sample(self, rng, formation, params, batch=()):
        positions = np.asarray(self.follower_positions, dtype=np.float64)
        n = formation.num_followers
        if positions.shape != (n, 3):
            raise ValueError(f"FixedStart.follower_positions must have shape ({n}, 3), got {positions.shape}")
        yaws = np.broadcast_to(np.asarray(self.follower_yaws, dtype=np.float64), (n,))
        team = np.empty((n + 1, 14))
        team[:n] = hover_state(positions, yaws, params)
        team[n] = hover_state(np.asarray(self.leader_position, dtype=np.float64), self.leader_yaw, params)
        return np.broadcast_to(team, batch + team.shape).copy()


def _norms(vectors: np.ndarray, keepdims: bool = False) -> np.ndarray:
    """Euclidean norms along the last axis, as ``np.linalg.norm(vectors, axis=-1)`` computes
    them (the square root of the reduced squares: the same numbers), without its checks."""
    return np.sqrt(np.add.reduce(vectors * vectors, axis=-1, keepdims=keepdims))


@functools.cache
def _off_diagonal(agents: int) -> np.ndarray:
    """(A, A) bool: True off the diagonal (read-only; the pairs a scatter checks)."""
    mask = ~np.eye(agents, dtype=bool)
    mask.flags.writeable = False
    return mask


@njit(cache=True, error_model="numpy")
def _scatter_teams(points, todo, slots, direction, radius, min_separation):
    """One try of the random scatter for the teams ``todo`` (T,) int64 of ``points`` (B, n + 1, 3)
    [m] (the leader, last, in place): follower i of the t-th team at slot_i + r_ti d_ti/‖d_ti‖
    (``slots`` (n, 3) [m], ``direction`` (T, n, 3) standard normals, ``radius`` (T, n, 1) [m]);
    returns (T,) bool, whether every pair of the team is at least ``min_separation`` [m] apart
    (a NaN gap is not). Norms as numpy's reduction sums the squares, (x² + y²) + z², so the
    points are :meth:`RandomScatter._scatter_numpy`'s to the bit."""
    count, n = todo.shape[0], slots.shape[0]
    ok = np.empty(count, dtype=np.bool_)
    for t in range(count):
        b = todo[t]
        for i in range(n):
            d0, d1, d2 = direction[t, i, 0], direction[t, i, 1], direction[t, i, 2]
            norm = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            r = radius[t, i, 0]
            points[b, i, 0] = slots[i, 0] + r * (d0 / norm)
            points[b, i, 1] = slots[i, 1] + r * (d1 / norm)
            points[b, i, 2] = slots[i, 2] + r * (d2 / norm)
        separated = True
        for i in range(n + 1):
            for j in range(i + 1, n + 1):
                x = points[b, i, 0] - points[b, j, 0]
                y = points[b, i, 1] - points[b, j, 1]
                z = points[b, i, 2] - points[b, j, 2]
                if not np.sqrt(x * x + y * y + z * z) >= min_separation:
                    separated = False
        ok[t] = separated
    return ok


@njit(cache=True)
def _hover_teams(points, yaw_offsets, leader_yaw, hover_thrust):
    """(T, n + 1, 14) teams hovering at ``points`` (T, n + 1, 3) [m]: thrust ζ = ``hover_thrust``
    [N], yaw ψ = ``leader_yaw`` [rad] (+ ``yaw_offsets`` (T, n) for the followers), the rest 0
    (:func:`~quadform_env.physics.hover_state` without its checks: the points and yaws are
    finite by construction)."""
    count, agents = points.shape[0], points.shape[1]
    state = np.zeros((count, agents, L.STATE_DIM))
    for t in range(count):
        for a in range(agents):
            for k in range(3):
                state[t, a, L.POSITION_X + k] = points[t, a, k]
            state[t, a, L.THRUST] = hover_thrust
            state[t, a, L.YAW] = leader_yaw + yaw_offsets[t, a] if a < agents - 1 else leader_yaw
    return state


def _hover_teams_numpy(points, yaw_offsets, leader_yaw, hover_thrust) -> np.ndarray:
    """numpy twin of :func:`_hover_teams`."""
    count, agents = points.shape[0], points.shape[1]
    yaws = np.full((count, agents), leader_yaw)
    yaws[:, :-1] += yaw_offsets
    state = np.zeros((count, agents, L.STATE_DIM))
    state[..., L.POSITION] = points
    state[..., L.THRUST] = hover_thrust
    state[..., L.YAW] = yaws
    return state


@dataclass(frozen=True)
class RandomScatter(InitialState):
    """Followers scattered around their slots, everyone hovering; for training.

    Each follower starts at ``leader_position + d_iL + δ`` with δ uniform in a ball of radius
    ``spread`` [m], redrawn until every pair (leader included) is at least
    ``min_separation`` [m] apart; yaws are uniform in ±``yaw_spread`` [rad] around
    ``leader_yaw``.
    """

    spread: float = 1.5
    yaw_spread: float = 0.5
    min_separation: float = 0.5
    leader_position: tuple = (0.0, 0.0, 0.0)
    leader_yaw: float = 0.0
    max_tries: int = 100

    def __post_init__(self) -> None:
        check_nonnegative(self.spread, "RandomScatter.spread")
        check_nonnegative(self.yaw_spread, "RandomScatter.yaw_spread")
        check_nonnegative(self.min_separation, "RandomScatter.min_separation")
        _finite_array(self.leader_position, "RandomScatter.leader_position", (3,))
        check_real(self.leader_yaw, "RandomScatter.leader_yaw")
        check_count(self.max_tries, "RandomScatter.max_tries")

    def sample(self, rng, formation, params, batch=()):
        n = formation.num_followers
        leader = np.asarray(self.leader_position, dtype=np.float64)
        slots = leader + formation.offsets
        count = math.prod(batch)
        points = np.empty((count, n + 1, 3))
        points[:, n] = leader
        if n + 1 <= PAIRWISE_MAX_AGENTS:
            self._place_teams(rng, slots, points)
        else:
            for team in range(count):  # large teams: redraw only the followers that are too close
                self._place_large_team(rng, slots, points[team])
        yaw_offsets = rng.uniform(-self.yaw_spread, self.yaw_spread, (count, n))
        if COMPILED:
            state = _hover_teams(points, yaw_offsets, float(self.leader_yaw), float(params.hover_thrust))
        else:
            state = _hover_teams_numpy(points, yaw_offsets, float(self.leader_yaw), float(params.hover_thrust))
        return state.reshape(batch + (n + 1, L.STATE_DIM))

    def _offsets(self, rng, shape):
        direction = rng.normal(size=shape + (3,))
        direction /= _norms(direction, keepdims=True)
        return self.spread * rng.random(shape + (1,)) ** (1.0 / 3.0) * direction

    def _place_teams(self, rng, slots, points) -> None:
        """Small teams, all at once: a team is redrawn whole until it is well separated. Each
        try draws the directions (T, n, 3) and then the radii' uniforms (T, n, 1) of the T
        teams left; the compiled placement (:func:`_scatter_teams`) places and checks them in
        one call, with the arithmetic of the numpy one (the same bits)."""
        n = slots.shape[0]
        todo = np.arange(points.shape[0])
        for _ in range(self.max_tries):
            if todo.size == 0:
                return
            if COMPILED:
                direction = rng.normal(size=(todo.size, n, 3))
                radius = self.spread * rng.random((todo.size, n, 1)) ** (1.0 / 3.0)  # numpy's power: its bits
                ok = _scatter_teams(points, todo, slots, direction, radius, float(self.min_separation))
            else:
                ok = self._scatter_numpy(rng, slots, points, todo)
            todo = todo[~ok]
        if todo.size:
            self._give_up()

    def _scatter_numpy(self, rng, slots, points, todo) -> np.ndarray:
        """One try of :meth:`_place_teams` in numpy: place the teams ``todo`` and say which are
        well separated."""
        n = slots.shape[0]
        points[todo, :n] = slots + self._offsets(rng, (todo.size, n))
        candidate = points[todo]
        gaps = _norms(candidate[:, :, None, :] - candidate[:, None, :, :])
        return ((gaps >= self.min_separation) | ~_off_diagonal(n + 1)).all(axis=(1, 2))

    def _place_large_team(self, rng, slots, points) -> None:
        """One large team: followers closer than min_separation to an agent are redrawn."""
        from scipy.spatial import cKDTree

        n = slots.shape[0]
        points[:n] = slots + self._offsets(rng, (n,))
        for _ in range(self.max_tries):
            pairs = cKDTree(points).query_pairs(self.min_separation, output_type="ndarray")
            if pairs.size == 0:
                return
            movable = np.unique(np.where(pairs[:, 0] < n, pairs[:, 0], pairs[:, 1]))  # never the leader
            points[movable] = slots[movable] + self._offsets(rng, (movable.size,))
        self._give_up()

    def _give_up(self):
        raise ValueError(
            f"RandomScatter could not place the followers {self.min_separation} m apart in {self.max_tries} "
            f"tries; lower min_separation or raise the formation spacing"
        )


@dataclass(frozen=True)
class SafetyLimits:
    """Bounds that end an episode (every agent, leader included, is checked).

    Attributes:
        max_tilt: largest tilt arccos(cos φ cos θ) [rad] (default 60°), in (0, π]: the check
            compares cos φ cos θ with cos(max_tilt), which is monotone only there (2π would
            end every episode at once). Past π/2 the thrust axis may point up; π disables
            the limit.
        thrust_range: allowed thrust ζ as fractions of M g (default 0.1 … 3), two finite
            numbers with 0 < low < 1 < high.
        max_rate: largest |Euler rate| [rad/s] (default 10).
        max_formation_error: divergence bound on ‖p_i − p_L − d_iL‖ [m] (default 100).
        collision_distance: two agents closer than this collide [m] (0 disables; default 0).
    """

    max_tilt: float = math.radians(60.0)
    thrust_range: tuple[float, float] = (0.1, 3.0)
    max_rate: float = 10.0
    max_formation_error: float = 100.0
    collision_distance: float = 0.0

    def __post_init__(self) -> None:
        tilt = check_positive(self.max_tilt, "SafetyLimits.max_tilt")
        if not tilt <= math.pi:
            raise ValueError(f"SafetyLimits.max_tilt must lie in (0, pi] rad, got {self.max_tilt!r}")
        object.__setattr__(self, "max_tilt", tilt)
        if isinstance(self.thrust_range, (str, bytes)) or np.shape(self.thrust_range) != (2,):
            raise ValueError(f"SafetyLimits.thrust_range must be two numbers (low, high), got {self.thrust_range!r}")
        low, high = (check_real(v, "SafetyLimits.thrust_range") for v in self.thrust_range)
        if not (0.0 < low < 1.0 < high and math.isfinite(high)):
            raise ValueError(f"SafetyLimits.thrust_range must satisfy 0 < low < 1 < high, got {self.thrust_range}")
        object.__setattr__(self, "thrust_range", (low, high))
        check_positive(self.max_rate, "SafetyLimits.max_rate")
        check_positive(self.max_formation_error, "SafetyLimits.max_formation_error")
        check_nonnegative(self.collision_distance, "SafetyLimits.collision_distance")


@dataclass(frozen=True)
class Scenario:
    """Everything that defines a formation task, all overridable.

    Attributes:
        topology: follower graph and leader access.
        formation: slots d_iL.
        leader: law (21) with its reference, altitude h_d and heading ψ_d.
        gains: follower gains α_p, α_ψ.
        params: quadrotor parameters (the same for every agent).
        initial_state: a :class:`FixedStart` or :class:`RandomScatter`.
        control_period: time between commands [s] (r is held over it).
        substeps: RK4 substeps per control period.
        horizon: episode length [s].
        limits: :class:`SafetyLimits`.
        disturbances: effects of the robust world (:mod:`quadform_env.sim.effects`), applied in
            every step; empty in the nominal world.
        obstacles: an :class:`~quadform_env.sim.obstacles.ObstacleLayout` drawn at every reset, or
            None (free space; :mod:`quadform_env.sim.obstacles`).
        obstacle_sensing: the observation's obstacle block (slots K, sensing range), used when
            ``obstacles`` is set.
        name: label.
    """

    topology: Topology = field(default_factory=Topology.paper)
    formation: Formation = field(default_factory=Formation.paper)
    leader: Leader = field(default_factory=Leader)
    gains: FollowerGains = field(default_factory=FollowerGains)
    params: QuadrotorParams = field(default_factory=QuadrotorParams)
    initial_state: InitialState = field(default_factory=FixedStart)
    control_period: float = 0.01
    substeps: int = 1
    horizon: float = 100.0
    limits: SafetyLimits = field(default_factory=SafetyLimits)
    disturbances: tuple = ()
    obstacles: ObstacleLayout | None = None
    obstacle_sensing: ObstacleSensing = field(default_factory=ObstacleSensing)
    name: str = "custom"

    def __post_init__(self) -> None:
        if self.topology.num_followers != self.formation.num_followers:
            raise ValueError(
                f"the topology has {self.topology.num_followers} followers but the formation has "
                f"{self.formation.num_followers}"
            )
        check_positive(self.control_period, "control_period")
        if check_count(self.substeps, "substeps") > MAX_SUBSTEPS:
            raise ValueError(f"substeps must be at most {MAX_SUBSTEPS} per control period, got {self.substeps}")
        check_positive(self.horizon, "horizon")
        if not math.isfinite(self.horizon / self.control_period):
            raise ValueError(
                f"horizon / control_period = {self.horizon:g} / {self.control_period:g} is not a finite number of steps"
            )
        for name, kind in (
            ("topology", Topology),
            ("formation", Formation),
            ("leader", Leader),
            ("gains", FollowerGains),
            ("params", QuadrotorParams),
            ("initial_state", InitialState),
            ("limits", SafetyLimits),
            ("obstacle_sensing", ObstacleSensing),
        ):
            if not isinstance(getattr(self, name), kind):
                raise TypeError(f"Scenario.{name} must be a {kind.__name__}, got {type(getattr(self, name)).__name__}")
        self.initial_state.check(self.formation)
        if not isinstance(self.disturbances, (tuple, list)):
            raise TypeError(f"Scenario.disturbances must be a tuple of effects, got {type(self.disturbances).__name__}")
        object.__setattr__(self, "disturbances", tuple(self.disturbances))
        for effect in self.disturbances:
            if not isinstance(effect, (Effect, EpisodeMixture)):
                raise TypeError(
                    f"Scenario.disturbances must hold Effect or EpisodeMixture objects, got {type(effect).__name__}"
                )
        if self.obstacles is not None and not isinstance(self.obstacles, ObstacleLayout):
            raise TypeError(
                f"Scenario.obstacles must be an ObstacleLayout or None, not {type(self.obstacles).__name__}"
            )
        if self.limits.collision_distance and self.formation.min_separation() <= self.limits.collision_distance:
            raise ValueError(
                f"formation slots are {self.formation.min_separation():.3g} m apart, within the collision distance "
                f"{self.limits.collision_distance} m: the team would collide in formation"
            )

    @property
    def num_followers(self) -> int:
        return self.topology.num_followers

    @property
    def num_steps(self) -> int:
        """Control steps in the horizon."""
        return max(1, round(self.horizon / self.control_period))

    def replace(self, **changes) -> Scenario:
        """A copy with fields changed; unknown names raise ``TypeError`` listing the valid ones."""
        valid = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - valid)
        if unknown:
            raise TypeError(f"unknown scenario option(s) {unknown}; valid: {sorted(valid)}")
        return dataclasses.replace(self, **changes)


def paper_scenario(**overrides) -> Scenario:
    """The paper's section V with the defaults of the module docstring; any field can be overridden."""
    return Scenario(name="paper").replace(**overrides)
