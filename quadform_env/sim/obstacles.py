r"""Obstacles: static spheres and vertical cylinders, and spheres moving at constant velocity.

An obstacle is a centre c(t) = c₀ + v t [m] (t the team's time since its reset), a radius R [m]
and a shape. The surface distance of a point p is

.. math::

    d(p) = ‖P (p − c(t))‖ − R,\qquad P = \operatorname{diag}(1, 1, 1)\ \text{(sphere)},\quad
    P = \operatorname{diag}(1, 1, 0)\ \text{(vertical cylinder, infinite in z)}.

An agent (leader included) whose centre comes within an obstacle (d < 0) ends its team's
episode with ``Termination.OBSTACLE``: R is the obstacle's radius inflated by the vehicle's
own. The *clearance* of a follower is min over obstacles of d [m]; the infos and the scorer
report it.

**Layouts.** A layout draws a team's obstacles at each reset, from the team's per-episode
stream (:mod:`~quadform_env.sim.streams`, after the initial state, the leader reference and
the effects, so that a world without obstacles draws what it drew before). It sees the
leader's reference path (positions at the times 0, 0.25 s, … up to the horizon, at the
leader's altitude) and the team's initial positions, and keeps every obstacle at least
``leader_clearance`` [m] from the reference path (the leader flies beside or through them,
never into them: its own law tracks the reference) and ``start_clearance`` [m] from every
initial position.

- :class:`Forest`: vertical cylinders beside the path, ``count`` of them, apart from each other;
- :class:`Gate`: a wall across the path, a row of vertical cylinders with one opening narrower
  than the formation, so that the team must squeeze through and re-form;
- :class:`Crossing`: a sphere at constant velocity that comes towards the team and crosses the
  path behind the leader, through the formation;
- :class:`FixedObstacles`: given :class:`Sphere` and :class:`Cylinder` objects;
- :class:`LayoutMixture` (``mixed``): one of the three named layouts per episode.

A named layout (``obstacles="gate"``) brings its leader path when no ``leader_reference`` is
given: :data:`OBSTACLE_PATH`, a rest-to-rest flight of 24 m along x in 40 s, and then the
horizon :data:`OBSTACLE_HORIZON` (45 s).

**What followers sense** (the observation's obstacle block, :class:`ObstacleSensing`): the K
nearest obstacles (by surface distance) within ``sensing_range`` [m], nearest first, each as
mask, centre minus own position (z = 0 for a cylinder: the nearest point of its axis), the
obstacle's velocity, its radius and a cylinder flag; empty slots are zeros. Positions are the
true ones (no sensor noise on obstacles).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from quadform_env._numba import AVAILABLE as COMPILED
from quadform_env._numba import njit
from quadform_env._validation import check_count, check_nonnegative, check_positive
from quadform_env.control.leader import Waypoints

#: Entries of one obstacle slot of the observation.
OBSTACLE_FIELDS = ("mask", "rel.x", "rel.y", "rel.z", "vel.x", "vel.y", "vel.z", "radius", "cylinder")
OBSTACLE_SLOT_SIZE = len(OBSTACLE_FIELDS)
SLOT_MASK, SLOT_RELATIVE, SLOT_VELOCITY, SLOT_RADIUS, SLOT_CYLINDER = 0, slice(1, 4), slice(4, 7), 7, 8

#: The leader path a named layout brings: rest to rest over 24 m along x in 40 s (peak speed
#: 1.5 m/s: a follower at that speed brakes to rest in about 3.6 s and 2.7 m under |r| ≤ 1 m/s⁴).
OBSTACLE_PATH = Waypoints([[0.0, 0.0], [24.0, 0.0]], segment_time=40.0)
#: The horizon of a scenario with a named layout [s]: the path's 40 s and 5 s to re-form.
OBSTACLE_HORIZON = 45.0
#: Sampling interval of the leader's reference path that layouts see [s].
PATH_INTERVAL = 0.25


def _vector(value, name: str, size: int) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {size} real numbers, got {value!r}") from None
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be {size} finite numbers, got {value!r}")
    return array


def _interval(value, name: str, positive: bool = False) -> tuple[float, float]:
    """(low, high) with 0 <= low <= high (0 < low with ``positive``), finite."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (value, value)
    array = _vector(value, name, 2)
    if not (0.0 < array[0] if positive else 0.0 <= array[0]) or not array[0] <= array[1]:
        bound = "0 < low" if positive else "0 <= low"
        raise ValueError(f"{name} must be (low, high) with {bound} <= high, got {value!r}")
    return float(array[0]), float(array[1])


@dataclass(frozen=True)
class Sphere:
    """A sphere of ``radius`` [m] at ``center`` [m], moving at ``velocity`` [m/s] (default at rest)."""

    center: tuple
    radius: float
    velocity: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", tuple(_vector(self.center, "Sphere.center", 3).tolist()))
        object.__setattr__(self, "velocity", tuple(_vector(self.velocity, "Sphere.velocity", 3).tolist()))
        object.__setattr__(self, "radius", check_positive(self.radius, "Sphere.radius"))


@dataclass(frozen=True)
class Cylinder:
    """A vertical cylinder (infinite in z) of ``radius`` [m] about the axis through ``center`` (x, y) [m]."""

    center: tuple
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", tuple(_vector(self.center, "Cylinder.center", 2).tolist()))
        object.__setattr__(self, "radius", check_positive(self.radius, "Cylinder.radius"))


@dataclass
class ObstacleDraw:
    """One team's obstacles as arrays (M obstacles): ``center`` (M, 3) at t = 0 [m],
    ``velocity`` (M, 3) [m/s], ``radius`` (M,) [m], ``cylinder`` (M,) bool."""

    center: np.ndarray
    velocity: np.ndarray
    radius: np.ndarray
    cylinder: np.ndarray

    @classmethod
    def of(cls, obstacles) -> ObstacleDraw:
        m = len(obstacles)
        center, velocity = np.zeros((m, 3)), np.zeros((m, 3))
        radius, cylinder = np.zeros(m), np.zeros(m, dtype=bool)
        for k, item in enumerate(obstacles):
            if isinstance(item, Sphere):
                center[k], velocity[k] = item.center, item.velocity
            elif isinstance(item, Cylinder):
                center[k, :2], cylinder[k] = item.center, True
            else:
                raise TypeError(f"obstacles must be Sphere or Cylinder objects, got {type(item).__name__}")
            radius[k] = item.radius
        return cls(center, velocity, radius, cylinder)

    def __len__(self) -> int:
        return self.radius.shape[0]


def surface_distance(points: np.ndarray, center: np.ndarray, radius: np.ndarray, cylinder: np.ndarray) -> np.ndarray:
    """d = ‖P (p − c)‖ − R [m] of points (..., A, 3) to obstacles (..., M, 3) (centres at the
    current time), radii (..., M) and cylinder flags (..., M): shape (..., A, M)."""
    diff = points[..., :, None, :] - center[..., None, :, :]
    planar = np.einsum("...i,...i->...", diff[..., :2], diff[..., :2])
    squared = planar + np.where(cylinder[..., None, :], 0.0, diff[..., 2] ** 2)
    return np.sqrt(squared) - radius[..., None, :]


class ObstacleLayout(ABC):
    """How a team's obstacles are placed at a reset (see the module docstring).

    Attributes:
        name: the layout's name.
        max_count: most obstacles a draw holds (the arrays of a batch have this many slots).
        leader_clearance: least distance [m] from any obstacle's surface to the leader's
            reference path (over the horizon, for moving obstacles at the same times).
        start_clearance: least surface distance [m] to every initial position.
        max_speed: largest obstacle speed [m/s] (bounds the observation space).
        max_radius: largest radius [m].
    """

    name = "layout"
    max_count = 0
    leader_clearance = 0.8
    start_clearance = 1.0
    max_speed = 0.0
    max_radius = 0.0
    max_tries = 200

    @abstractmethod
    def sample(self, rng: np.random.Generator, path: np.ndarray, start: np.ndarray) -> ObstacleDraw:
        """One team's obstacles, for the leader's reference path (T, 3) at the times
        ``PATH_INTERVAL · k`` and the team's initial positions (N + 1, 3)."""

    def _check_clearances(self) -> None:
        """``leader_clearance`` and ``start_clearance`` must be numbers >= 0 (named with the class)."""
        for name in ("leader_clearance", "start_clearance"):
            check_nonnegative(getattr(self, name), f"{type(self).__name__}.{name}")

    def _clear(self, draw: ObstacleDraw, path: np.ndarray, start: np.ndarray) -> bool:
        """Whether ``draw`` keeps its clearances from the path (at the path's times) and the start."""
        if not len(draw):
            return True
        times = PATH_INTERVAL * np.arange(path.shape[0])
        centers = draw.center[None] + times[:, None, None] * draw.velocity[None]  # (T, M, 3)
        to_path = surface_distance(path[:, None, :], centers, draw.radius[None], draw.cylinder[None])
        to_start = surface_distance(start, draw.center, draw.radius, draw.cylinder)
        return bool(to_path.min() >= self.leader_clearance and to_start.min() >= self.start_clearance)

    def _give_up(self, what: str):
        raise ValueError(
            f"obstacle layout {self.name!r} could not place {what} in {self.max_tries} tries with leader_clearance="
            f"{self.leader_clearance} m and start_clearance={self.start_clearance} m; check the leader reference "
            "(its path must be long enough) or the layout's parameters"
        )


def _arc_length(path: np.ndarray) -> np.ndarray:
    """Cumulative horizontal length [m] of a path (T, 3) at its points."""
    steps = np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _point_at(path: np.ndarray, length: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Point, unit horizontal tangent and index of the path at arc length ``s``."""
    k = int(np.clip(np.searchsorted(length, s), 1, path.shape[0] - 1))
    tangent = path[k, :2] - path[k - 1, :2]
    norm = np.linalg.norm(tangent)
    tangent = tangent / norm if norm > 0 else np.array([1.0, 0.0])
    w = 0.0 if length[k] == length[k - 1] else (s - length[k - 1]) / (length[k] - length[k - 1])
    return path[k - 1] + w * (path[k] - path[k - 1]), tangent, k


def _needs_length(layout: ObstacleLayout, length: np.ndarray, needed: float) -> None:
    if length[-1] < needed:
        raise ValueError(
            f"obstacle layout {layout.name!r} needs a leader path of at least {needed:g} m over the horizon, the "
            f"leader's reference moves {length[-1]:.3g} m; use a moving reference (the layout's own, with no "
            "leader_reference option) or a longer horizon"
        )


@dataclass(frozen=True)
class FixedObstacles(ObstacleLayout):
    """Given obstacles, the same in every episode (a tuple of :class:`Sphere` and :class:`Cylinder`).
    They are checked against the start (``start_clearance``) at every reset."""

    obstacles: tuple = ()
    start_clearance: float = 0.0
    name: str = "fixed"

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        draw = ObstacleDraw.of(self.obstacles)
        check_nonnegative(self.start_clearance, "FixedObstacles.start_clearance")
        object.__setattr__(self, "max_count", len(draw))
        object.__setattr__(self, "max_radius", float(draw.radius.max(initial=0.0)))
        object.__setattr__(self, "max_speed", float(np.linalg.norm(draw.velocity, axis=1).max(initial=0.0)))
        object.__setattr__(self, "leader_clearance", 0.0)

    def sample(self, rng, path, start):
        draw = ObstacleDraw.of(self.obstacles)
        to_start = surface_distance(start, draw.center, draw.radius, draw.cylinder) if len(draw) else np.zeros(1)
        if to_start.min() < self.start_clearance:
            raise ValueError(
                f"an initial position lies {to_start.min():.3g} m from an obstacle's surface, less than "
                f"start_clearance={self.start_clearance} m (inside it when negative): move the obstacles or the start"
            )
        return draw


@dataclass(frozen=True)
class Forest(ObstacleLayout):
    """``count`` vertical cylinders of radius uniform in ``radius`` [m], at arc lengths uniform in
    ``extent`` [m] along the leader's path and lateral offsets uniform in ±``lateral`` [m], redrawn
    one by one until each keeps the clearances and ``gap`` [m] between surfaces."""

    count: int = 8
    radius: tuple = (0.3, 0.6)
    extent: tuple = (4.0, 22.0)
    lateral: float = 3.5
    gap: float = 1.5
    leader_clearance: float = 0.6
    start_clearance: float = 1.0
    name: str = "forest"

    def __post_init__(self) -> None:
        object.__setattr__(self, "count", check_count(self.count, "Forest.count"))
        object.__setattr__(self, "radius", _interval(self.radius, "Forest.radius", positive=True))
        object.__setattr__(self, "extent", _interval(self.extent, "Forest.extent"))
        check_positive(self.lateral, "Forest.lateral")
        check_nonnegative(self.gap, "Forest.gap")
        self._check_clearances()
        object.__setattr__(self, "max_count", self.count)
        object.__setattr__(self, "max_radius", self.radius[1])

    def sample(self, rng, path, start):
        length = _arc_length(path)
        _needs_length(self, length, self.extent[1])
        trees: list[Cylinder] = []
        for _ in range(self.count):
            for _ in range(self.max_tries):
                point, tangent, _ = _point_at(path, length, rng.uniform(*self.extent))
                normal = np.array([-tangent[1], tangent[0]])
                centre = point[:2] + rng.uniform(-self.lateral, self.lateral) * normal
                tree = Cylinder(tuple(centre), rng.uniform(*self.radius))
                apart = all(
                    math.dist(tree.center, other.center) - tree.radius - other.radius >= self.gap for other in trees
                )
                if apart and self._clear(ObstacleDraw.of([tree]), path, start):
                    trees.append(tree)
                    break
            else:
                self._give_up(f"{self.count} trees")
        return ObstacleDraw.of(trees)


@dataclass(frozen=True)
class Gate(ObstacleLayout):
    """A wall across the leader's path at an arc length uniform in ``position`` [m]: two pillars of
    ``pillar_radius`` [m] whose surfaces leave an ``opening`` [m] (uniform in the interval) centred
    on the path, and beyond them posts of the same radius, touching, out to ``half_width`` [m] on
    each side. The default opening, 1.0 … 1.4 m, is narrower than the paper formation's 2 m
    width, so the followers off the path must squeeze through and re-form."""

    position: tuple = (8.0, 12.0)
    opening: tuple = (1.0, 1.4)
    pillar_radius: float = 1.0
    half_width: float = 9.0
    leader_clearance: float = 0.3
    start_clearance: float = 1.0
    name: str = "gate"

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _interval(self.position, "Gate.position"))
        object.__setattr__(self, "opening", _interval(self.opening, "Gate.opening", positive=True))
        radius = check_positive(self.pillar_radius, "Gate.pillar_radius")
        check_positive(self.half_width, "Gate.half_width")
        self._check_clearances()
        per_side = 1 + max(0, math.ceil((self.half_width - self.opening[0] / 2 - 2 * radius) / (2 * radius)))
        object.__setattr__(self, "max_count", 2 * per_side)
        object.__setattr__(self, "max_radius", radius)

    def sample(self, rng, path, start):
        length = _arc_length(path)
        _needs_length(self, length, self.position[1] + self.pillar_radius + 1.0)
        radius = self.pillar_radius
        for _ in range(self.max_tries):
            point, tangent, _ = _point_at(path, length, rng.uniform(*self.position))
            opening = rng.uniform(*self.opening)
            normal = np.array([-tangent[1], tangent[0]])
            posts = []
            for side in (-1.0, 1.0):
                offset = opening / 2 + radius
                while offset - radius < self.half_width and len(posts) < self.max_count:
                    posts.append(Cylinder(tuple(point[:2] + side * offset * normal), radius))
                    offset += 2 * radius
            draw = ObstacleDraw.of(posts)
            if self._clear(draw, path, start):
                return draw
        self._give_up("the gate")


@dataclass(frozen=True)
class Crossing(ObstacleLayout):
    """A sphere of radius uniform in ``radius`` [m] that comes towards the team at a speed uniform
    in ``speed`` [m/s] and crosses the leader's path behind the leader, through the formation.

    When the reference passes the arc length s (uniform in ``position`` [m]) the sphere is beside
    it, at a lateral offset uniform in ``lateral`` [m] on a side drawn at random, and at an
    altitude within ±``altitude_spread`` [m] of the path's; it moves against the path's direction
    turned by an angle uniform in ``angle`` [rad] towards the path, so that its track crosses
    the path behind the leader. Draws that pass nearer than ``leader_clearance`` to the reference
    are redrawn."""

    radius: tuple = (0.4, 0.6)
    speed: tuple = (0.6, 1.0)
    position: tuple = (8.0, 14.0)
    lateral: tuple = (1.0, 1.4)
    angle: tuple = (0.2, 0.5)
    altitude_spread: float = 0.5
    leader_clearance: float = 0.3
    start_clearance: float = 1.0
    name: str = "crossing"

    def __post_init__(self) -> None:
        for name in ("radius", "speed", "position", "lateral", "angle"):
            positive = name in ("radius", "speed")
            object.__setattr__(self, name, _interval(getattr(self, name), f"Crossing.{name}", positive))
        if not self.angle[1] < math.pi / 2:
            raise ValueError(f"Crossing.angle must lie in [0, pi/2) rad, got {self.angle}")
        check_nonnegative(self.altitude_spread, "Crossing.altitude_spread")
        self._check_clearances()
        object.__setattr__(self, "max_count", 1)
        object.__setattr__(self, "max_radius", self.radius[1])
        object.__setattr__(self, "max_speed", self.speed[1])

    def sample(self, rng, path, start):
        length = _arc_length(path)
        _needs_length(self, length, self.position[1])
        for _ in range(self.max_tries):
            point, tangent, k = _point_at(path, length, rng.uniform(*self.position))
            side = rng.choice([-1.0, 1.0])
            normal = side * np.array([-tangent[1], tangent[0]])
            lateral, angle, speed = rng.uniform(*self.lateral), rng.uniform(*self.angle), rng.uniform(*self.speed)
            direction = -math.cos(angle) * tangent - math.sin(angle) * normal  # against the path, towards it
            velocity = np.array([*(speed * direction), 0.0])
            beside = np.array([*(point[:2] + lateral * normal), point[2]])
            beside[2] += rng.uniform(-self.altitude_spread, self.altitude_spread)
            sphere = Sphere(tuple(beside - velocity * PATH_INTERVAL * k), rng.uniform(*self.radius), tuple(velocity))
            draw = ObstacleDraw.of([sphere])
            if self._clear(draw, path, start):
                return draw
        self._give_up("the crossing sphere")


class LayoutMixture(ObstacleLayout):
    """One of several layouts per episode, drawn with equal probability (the training
    distribution of ``quadform/FormationObstacles-v0``: ``obstacles="mixed"``)."""

    name = "mixed"

    def __init__(self, layouts=None) -> None:
        self.layouts = tuple(layouts) if layouts is not None else (Forest(), Gate(), Crossing())
        if not self.layouts or not all(isinstance(x, ObstacleLayout) for x in self.layouts):
            raise ValueError("LayoutMixture.layouts must be one or more ObstacleLayout objects")
        self.max_count = max(x.max_count for x in self.layouts)
        self.max_radius = max(x.max_radius for x in self.layouts)
        self.max_speed = max(x.max_speed for x in self.layouts)

    def sample(self, rng, path, start):
        return self.layouts[int(rng.integers(len(self.layouts)))].sample(rng, path, start)

    def __repr__(self) -> str:
        return f"LayoutMixture({list(self.layouts)!r})"


LAYOUTS = {"forest": Forest, "gate": Gate, "crossing": Crossing, "mixed": LayoutMixture}


def obstacle_layout(value) -> ObstacleLayout:
    """The ``obstacles`` option as a layout: a name of :data:`LAYOUTS`, an :class:`ObstacleLayout`,
    or a list of :class:`Sphere` and :class:`Cylinder` objects (:class:`FixedObstacles`)."""
    if isinstance(value, ObstacleLayout):
        return value
    if isinstance(value, str):
        if value not in LAYOUTS:
            raise ValueError(f"unknown obstacle layout {value!r}; choose one of {sorted(LAYOUTS)}, or pass obstacles")
        return LAYOUTS[value]()
    if isinstance(value, (list, tuple)):
        return FixedObstacles(tuple(value))
    raise TypeError(
        f"obstacles must be a layout name {sorted(LAYOUTS)}, an ObstacleLayout or a list of Sphere and Cylinder "
        f"objects, got {type(value).__name__}"
    )


@dataclass(frozen=True)
class ObstacleSensing:
    """The obstacle block of the observation: the ``slots`` K nearest obstacles within
    ``sensing_range`` [m] of surface distance (module docstring)."""

    slots: int = 4
    sensing_range: float = 6.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "slots", check_count(self.slots, "ObstacleSensing.slots"))
        check_positive(self.sensing_range, "ObstacleSensing.sensing_range")

    @property
    def size(self) -> int:
        return self.slots * OBSTACLE_SLOT_SIZE

    def names(self) -> list[str]:
        return [f"obstacle{k}.{field}" for k in range(self.slots) for field in OBSTACLE_FIELDS]


class TeamObstacles:
    """The obstacles of B teams, ``layout.max_count`` slots each (``active`` marks the drawn ones).

    Arrays: ``center`` (B, M, 3) at t = 0, ``velocity`` (B, M, 3), ``radius`` (B, M),
    ``cylinder`` (B, M) bool, ``active`` (B, M) bool; after :meth:`update`, ``distance``
    (B, A, M) surface distances of every agent (leader last; inactive slots +inf) and
    ``clearance`` (B, A) their minimum [m].
    """

    def __init__(self, layout: ObstacleLayout, sensing: ObstacleSensing, batch_size: int, agents: int) -> None:
        self.layout, self.sensing = layout, sensing
        m = max(1, layout.max_count)
        self.center = np.zeros((batch_size, m, 3))
        self.velocity = np.zeros((batch_size, m, 3))
        self.radius = np.ones((batch_size, m))
        self.cylinder = np.zeros((batch_size, m), dtype=bool)
        self.active = np.zeros((batch_size, m), dtype=bool)
        self.distance = np.full((batch_size, agents, m), np.inf)
        self.clearance = np.full((batch_size, agents), np.inf)

    def reset(self, b: int, rng: np.random.Generator, path: np.ndarray, start: np.ndarray) -> None:
        draw = self.layout.sample(rng, path, start)
        count = len(draw)
        if count > self.center.shape[1]:
            raise ValueError(f"obstacle layout {self.layout.name!r} drew {count} obstacles, above its max_count")
        self.active[b] = False
        self.active[b, :count] = True
        self.center[b, :count], self.velocity[b, :count] = draw.center, draw.velocity
        self.radius[b, :count], self.cylinder[b, :count] = draw.radius, draw.cylinder

    def centers(self, time: np.ndarray) -> np.ndarray:
        """(B, M, 3) centres at the teams' times (B,) [s]."""
        return self.center + time[:, None, None] * self.velocity

    def update(self, positions: np.ndarray, time: np.ndarray) -> np.ndarray:
        """Distances and clearances of agents at ``positions`` (B, A, 3) at ``time`` (B,);
        returns (B, A) whether each agent is inside an obstacle (compiled when numba is
        installed; :meth:`update_numpy` is the reference)."""
        if not COMPILED:
            return self.update_numpy(positions, time)
        _distances(np.ascontiguousarray(positions), time, self.center, self.velocity, self.radius, self.cylinder,
                   self.active, self.distance, self.clearance)  # fmt: skip
        return self.clearance < 0.0

    def update_numpy(self, positions: np.ndarray, time: np.ndarray) -> np.ndarray:
        """Numpy twin of :meth:`update`."""
        distance = surface_distance(positions, self.centers(time), self.radius, self.cylinder)
        distance[~np.broadcast_to(self.active[:, None, :], distance.shape)] = np.inf
        self.distance[...] = distance
        self.clearance[...] = distance.min(axis=2)
        return self.clearance < 0.0

    def block(self, positions: np.ndarray, time: np.ndarray, dtype=np.float64) -> np.ndarray:
        """The observation block (B, N, K · 9) of followers at ``positions`` (B, N, 3)
        (call after :meth:`update`; its distances of the followers are used; compiled when
        numba is installed, :meth:`block_numpy` is the reference)."""
        if not COMPILED:
            return self.block_numpy(positions, time, dtype)
        b, n = positions.shape[:2]
        out = np.zeros((b, n, self.sensing.slots, OBSTACLE_SLOT_SIZE))
        _block(np.ascontiguousarray(positions), time, self.center, self.velocity, self.radius, self.cylinder,
               self.distance, float(self.sensing.sensing_range), out)  # fmt: skip
        return out.reshape(b, n, -1).astype(dtype, copy=False)

    def block_numpy(self, positions: np.ndarray, time: np.ndarray, dtype=np.float64) -> np.ndarray:
        """Numpy twin of :meth:`block`."""
        b, n = positions.shape[:2]
        k = self.sensing.slots
        distance = self.distance[:, :n]
        order = np.argsort(distance, axis=2, kind="stable")[:, :, :k]  # (B, N, k')
        near = np.take_along_axis(distance, order, axis=2)
        seen = near <= self.sensing.sensing_range
        centers = self.centers(time)
        team = np.arange(b)[:, None, None]
        rel = centers[team, order] - positions[:, :, None, :]
        cylinder = self.cylinder[team, order]
        rel[..., 2] = np.where(cylinder, 0.0, rel[..., 2])
        out = np.zeros((b, n, k, OBSTACLE_SLOT_SIZE), dtype=dtype)
        kk = order.shape[2]
        out[:, :, :kk, SLOT_MASK] = seen
        out[:, :, :kk, SLOT_RELATIVE] = np.where(seen[..., None], rel, 0.0)
        out[:, :, :kk, SLOT_VELOCITY] = np.where(seen[..., None], self.velocity[team, order], 0.0)
        out[:, :, :kk, SLOT_RADIUS] = np.where(seen, self.radius[team, order], 0.0)
        out[:, :, :kk, SLOT_CYLINDER] = seen & cylinder
        return out.reshape(b, n, k * OBSTACLE_SLOT_SIZE)


@njit(cache=True)
def _distances(positions, time, center, velocity, radius, cylinder, active, distance, clearance):
    """Surface distances (B, A, M) and clearances (B, A) of agents to obstacles (inactive: +inf)."""
    teams, agents, count = distance.shape
    for b in range(teams):
        for a in range(agents):
            least = np.inf
            for m in range(count):
                d = np.inf
                if active[b, m]:
                    dx = positions[b, a, 0] - center[b, m, 0] - time[b] * velocity[b, m, 0]
                    dy = positions[b, a, 1] - center[b, m, 1] - time[b] * velocity[b, m, 1]
                    squared = dx * dx + dy * dy
                    if not cylinder[b, m]:
                        dz = positions[b, a, 2] - center[b, m, 2] - time[b] * velocity[b, m, 2]
                        squared += dz * dz
                    d = np.sqrt(squared) - radius[b, m]
                distance[b, a, m] = d
                least = min(least, d)
            clearance[b, a] = least


@njit(cache=True)
def _block(positions, time, center, velocity, radius, cylinder, distance, sensing_range, out):
    """The K nearest sensed obstacles of each follower into ``out`` (B, N, K, 9), nearest first
    (ties: the lower index first, as a stable sort)."""
    teams, followers, slots = out.shape[0], out.shape[1], out.shape[2]
    count = distance.shape[2]
    taken = np.zeros(count, dtype=np.bool_)
    for b in range(teams):
        for i in range(followers):
            taken[:] = False
            for k in range(slots):
                best, pick = np.inf, -1
                for m in range(count):
                    if not taken[m] and distance[b, i, m] < best:
                        best, pick = distance[b, i, m], m
                if pick < 0 or not best <= sensing_range:
                    break
                taken[pick] = True
                out[b, i, k, SLOT_MASK] = 1.0
                for axis in range(3):
                    c = center[b, pick, axis] + time[b] * velocity[b, pick, axis]
                    out[b, i, k, 1 + axis] = c - positions[b, i, axis]
                    out[b, i, k, 4 + axis] = velocity[b, pick, axis]
                if cylinder[b, pick]:
                    out[b, i, k, 3] = 0.0
                    out[b, i, k, SLOT_CYLINDER] = 1.0
                out[b, i, k, SLOT_RADIUS] = radius[b, pick]


__all__ = [
    "LAYOUTS",
    "OBSTACLE_FIELDS",
    "OBSTACLE_HORIZON",
    "OBSTACLE_PATH",
    "OBSTACLE_SLOT_SIZE",
    "Crossing",
    "Cylinder",
    "FixedObstacles",
    "Forest",
    "Gate",
    "LayoutMixture",
    "ObstacleDraw",
    "ObstacleLayout",
    "ObstacleSensing",
    "Sphere",
    "TeamObstacles",
    "obstacle_layout",
    "surface_distance",
]
