r"""Formation shapes: each follower's slot d_iL relative to the leader.

Offsets are in the world frame of the paper (z down), in metres: follower ``i`` is in
formation when ``p_i = p_L + d_iL``. Between followers, ``d_ij = d_iL − d_jL``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from quadform_env._validation import check_count, check_positive, real_array

_AXES = {"x": 0, "y": 1, "z": 2}


class Formation:
    """Slots of N followers relative to the leader.

    Args:
        offsets: (N, 3) offsets d_iL [m].
        name: label used in reports.
        min_separation: slots closer than this to each other or to the leader raise [m].

    Raises:
        ValueError: wrong shape, non-finite entries, or two slots (or a slot and the leader)
            closer than ``min_separation``.
    """

    def __init__(self, offsets, name: str = "custom", min_separation: float = 1e-6) -> None:
        offsets = real_array(offsets, "formation offsets")  # a fresh array: made read-only below
        if offsets.ndim != 2 or offsets.shape[1] != 3 or offsets.shape[0] < 1:
            raise ValueError(f"formation offsets must have shape (N, 3) with N >= 1, got {offsets.shape}")
        if not np.all(np.isfinite(offsets)):
            raise ValueError("formation offsets must be finite")
        near_leader = np.flatnonzero(np.linalg.norm(offsets, axis=1) < min_separation)
        if near_leader.size:
            raise ValueError(f"slots {near_leader.tolist()} sit on the leader (closer than {min_separation} m)")
        if offsets.shape[0] > 1:
            distance, _ = cKDTree(offsets).query(offsets, k=2)
            clash = np.flatnonzero(distance[:, 1] < min_separation)
            if clash.size:
                raise ValueError(
                    f"slots {clash.tolist()} are closer than {min_separation} m to another slot; slots must be distinct"
                )
        offsets.flags.writeable = False
        self.offsets = offsets
        self.name = str(name)

    @property
    def num_followers(self) -> int:
        return self.offsets.shape[0]

    def min_separation(self) -> float:
        """Smallest distance between two slots or a slot and the leader [m]."""
        points = np.vstack([np.zeros(3), self.offsets])
        distance, _ = cKDTree(points).query(points, k=2)
        return float(distance[:, 1].min())

    def relative(self, i: int, j: int) -> np.ndarray:
        """d_ij = d_iL − d_jL [m]."""
        return self.offsets[i] - self.offsets[j]

    # ------------------------------------------------------------------ named shapes
    @classmethod
    def paper(cls, spacing: float = 1.0) -> Formation:
        """The paper's six slots (section V): ±d on y, ±d on x, ±d on z, in the order
        d1 = [0, d, 0], d2 = [d, 0, 0], d3 = [0, −d, 0], d4 = [−d, 0, 0], d5 = [0, 0, d], d6 = [0, 0, −d]."""
        d = check_positive(spacing, "spacing")
        offsets = [[0, d, 0], [d, 0, 0], [0, -d, 0], [-d, 0, 0], [0, 0, d], [0, 0, -d]]
        return cls(offsets, name="paper")

    @classmethod
    def line(cls, num_followers: int, spacing: float = 1.0, axis: str = "y") -> Formation:
        """Followers abreast of the leader along ``axis``, alternating sides: ±s, ±2s, …"""
        n = check_count(num_followers)
        s = check_positive(spacing, "spacing")
        if axis not in _AXES:
            raise ValueError(f"axis must be one of {sorted(_AXES)}, got {axis!r}")
        rank = np.arange(n) // 2 + 1
        sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
        offsets = np.zeros((n, 3))
        offsets[:, _AXES[axis]] = sign * rank * s
        return cls(offsets, name="line")

    @classmethod
    def wedge(cls, num_followers: int, spacing: float = 1.0, half_angle: float = math.radians(35.0)) -> Formation:
        """A V behind the leader (−x), arms at ±``half_angle`` [rad] from −x, ``spacing`` apart."""
        n = check_count(num_followers)
        s = check_positive(spacing, "spacing")
        if not 0.0 < half_angle < math.pi / 2:
            raise ValueError(f"half_angle must lie in (0, π/2) rad, got {half_angle}")
        rank = np.arange(n) // 2 + 1
        side = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
        offsets = np.zeros((n, 3))
        offsets[:, 0] = -rank * s * math.cos(half_angle)
        offsets[:, 1] = side * rank * s * math.sin(half_angle)
        return cls(offsets, name="wedge")

    @classmethod
    def circle(cls, num_followers: int, radius: float = 1.0, plane: str = "xy") -> Formation:
        """Evenly spaced on a circle of ``radius`` [m] around the leader in ``plane``."""
        n = check_count(num_followers)
        r = check_positive(radius, "radius")
        if len(plane) != 2 or not set(plane) <= set(_AXES) or plane[0] == plane[1]:
            raise ValueError(f"plane must name two distinct axes such as 'xy', got {plane!r}")
        angle = 2.0 * math.pi * np.arange(n) / n
        offsets = np.zeros((n, 3))
        offsets[:, _AXES[plane[0]]] = r * np.cos(angle)
        offsets[:, _AXES[plane[1]]] = r * np.sin(angle)
        return cls(offsets, name="circle")

    @classmethod
    def grid(cls, num_followers: int, spacing: float = 1.0, columns: int | None = None) -> Formation:
        """Rows behind the leader in the horizontal plane, centred on its track, ``spacing``
        apart; ``columns`` defaults to ⌈√N⌉."""
        n = check_count(num_followers)
        s = check_positive(spacing, "spacing")
        columns = math.ceil(math.sqrt(n)) if columns is None else int(columns)
        if columns < 1:
            raise ValueError(f"columns must be >= 1, got {columns}")
        k = np.arange(n)
        offsets = np.zeros((n, 3))
        offsets[:, 0] = -(k // columns + 1) * s
        offsets[:, 1] = (k % columns - (columns - 1) / 2.0) * s
        return cls(offsets, name="grid")

    @classmethod
    def named(cls, name: str, num_followers: int, spacing: float = 1.0) -> Formation:
        """Build by name: ``paper`` (N = 6), ``line``, ``wedge``, ``circle`` or ``grid``."""
        builders = {
            "paper": lambda: cls.paper(spacing),
            "line": lambda: cls.line(num_followers, spacing),
            "wedge": lambda: cls.wedge(num_followers, spacing),
            "circle": lambda: cls.circle(num_followers, spacing),
            "grid": lambda: cls.grid(num_followers, spacing),
        }
        if name not in builders:
            raise ValueError(f"unknown formation {name!r}; choose one of {sorted(builders)}")
        formation = builders[name]()
        if formation.num_followers != num_followers:
            raise ValueError(f"the {name} formation has {formation.num_followers} followers, not {num_followers}")
        return formation

    def __repr__(self) -> str:
        return f"Formation(name={self.name!r}, N={self.num_followers}, min_separation={self.min_separation():.3g} m)"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Formation):
            return NotImplemented
        return np.array_equal(self.offsets, other.offsets)

    __hash__ = None  # type: ignore[assignment]
