r"""Layout of a follower's observation: what its communication links carry, flattened.

An observation is a float64 vector made of the follower's own block followed by ``M + 1``
link blocks: slot 0 is the leader, slots 1 … M the neighbours (M = the topology's largest
degree; unused slots are zero with mask 0). A block is empty (all zeros) when there is no
link, so nothing a follower cannot hear ever reaches its observation.

============  =====  ===========================================================  ===========
field         size   content                                                      unit
============  =====  ===========================================================  ===========
own.flat      14     own flat vector [p, p', p'', p''', ψ, ψ']                    m, m/s, m/s², m/s³, rad, rad/s
own.command   4      own last applied command (r̄, r⁴)                             m/s⁴, rad/s²
link.mask     1      1 if the slot holds a link, else 0                           —
link.weight   1      H_a^i (leader slot) or a_ij (neighbour slot)                 —
link.rel      14     other's flat vector minus own, formation offsets removed     as own.flat
                     on positions: (p_j − d_jL) − (p_i − d_iL), resp.
                     p_L − (p_i − d_iL); yaw difference not wrapped
link.command  4      leader: its current command; neighbour: its last command     m/s⁴, rad/s²
link.age      1      only with link effects (delay, loss, switching): how old     s
                     the data of the block is (0 for fresh data)
============  =====  ===========================================================  ===========

Sizes: ``18 + 20 (M + 1)``, or ``18 + 21 (M + 1)`` with link ages; the paper's ring (M = 2)
gives 78 (or 81).

With obstacles (:mod:`quadform_env.sim.obstacles`) K obstacle slots follow the link blocks,
9 entries each: mask, the obstacle's centre minus own position (m; z = 0 for a vertical
cylinder), its velocity (m/s), its radius (m) and a cylinder flag; the nearest first, empty
slots zero. Size ``18 + 20 (M + 1) + 9 K`` (the ring with K = 4: 114).

In the robust world (:mod:`quadform_env.sim.effects`) the blocks hold what arrives: the
agents' *measured* flat vectors (sensor noise), as old as the links make them (delays,
losses with hold-last-value), and empty for a link that is down.
"""

from __future__ import annotations

import numpy as np

from quadform_env.control.consensus import Neighbourhood
from quadform_env.physics.layout import FLAT_SIZE, INPUT_DIM

from .obstacles import OBSTACLE_FIELDS, OBSTACLE_SLOT_SIZE

# Integer offsets (compiled code) and slices (numpy code) of the observation's blocks.
OWN_FLAT_START = 0
OWN_COMMAND_START = FLAT_SIZE
OWN_SIZE = FLAT_SIZE + INPUT_DIM
OWN_FLAT = slice(OWN_FLAT_START, OWN_FLAT_START + FLAT_SIZE)
OWN_COMMAND = slice(OWN_COMMAND_START, OWN_COMMAND_START + INPUT_DIM)

LINK_MASK = 0
LINK_WEIGHT = 1
LINK_RELATIVE_START = 2
LINK_COMMAND_START = LINK_RELATIVE_START + FLAT_SIZE
LINK_SIZE = LINK_COMMAND_START + INPUT_DIM
#: Index of the age field in a link block of a layout with link ages (its last entry).
LINK_AGE = LINK_SIZE
LINK_RELATIVE = slice(LINK_RELATIVE_START, LINK_RELATIVE_START + FLAT_SIZE)
LINK_COMMAND = slice(LINK_COMMAND_START, LINK_SIZE)
#: Link slot of the leader; neighbour slots follow.
LEADER_SLOT = 0

FLAT_NAMES = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "jx", "jy", "jz", "yaw", "yaw_rate")
COMMAND_NAMES = ("snap_x", "snap_y", "snap_z", "yaw_accel")


class ObservationLayout:
    """Named slices of the observation for ``max_degree`` neighbour slots, with or without the
    age of each link block's data (``link_age``), and ``obstacle_slots`` K obstacle slots (0
    in free space)."""

    def __init__(self, max_degree: int, link_age: bool = False, obstacle_slots: int = 0) -> None:
        self.max_degree = int(max_degree)
        self.num_links = self.max_degree + 1
        self.link_age = bool(link_age)
        self.link_size = LINK_SIZE + (1 if self.link_age else 0)
        self.obstacle_slots = int(obstacle_slots)
        self.obstacle_start = OWN_SIZE + self.link_size * self.num_links
        self.size = self.obstacle_start + OBSTACLE_SLOT_SIZE * self.obstacle_slots

    def links(self, obs: np.ndarray) -> np.ndarray:
        """The link blocks as a view of shape (..., M + 1, 20 or 21); slot 0 is the leader."""
        return obs[..., OWN_SIZE : self.obstacle_start].reshape(obs.shape[:-1] + (self.num_links, self.link_size))

    def obstacles(self, obs: np.ndarray) -> np.ndarray:
        """The obstacle slots as a view of shape (..., K, 9) (see the module docstring)."""
        return obs[..., self.obstacle_start :].reshape(obs.shape[:-1] + (self.obstacle_slots, OBSTACLE_SLOT_SIZE))

    def ages(self, obs: np.ndarray) -> np.ndarray:
        """(..., M + 1) age [s] of each link block's data (layouts with link ages only)."""
        if not self.link_age:
            raise ValueError("this observation layout has no link ages (no link effects)")
        return self.links(obs)[..., LINK_AGE]

    def pack(
        self, view: Neighbourhood, own_command: np.ndarray, out: np.ndarray | None = None, ages=None
    ) -> np.ndarray:
        """Flatten neighbourhoods (batch shape (...)) and own commands (..., 4) to (..., size);
        ``ages`` (..., M + 1) [s] fill the age fields of a layout with link ages."""
        batch = view.own.shape[:-1]
        if view.neighbour_weight.shape[-1] != self.max_degree:
            raise ValueError(
                f"the layout has {self.max_degree} neighbour slots, the view has {view.neighbour_weight.shape[-1]}"
            )
        obs = np.empty(batch + (self.size,)) if out is None else out
        obs[..., OWN_FLAT] = view.own
        obs[..., OWN_COMMAND] = own_command
        links = self.links(obs)
        links[..., 0, LINK_MASK] = view.leader_weight > 0.0
        links[..., 0, LINK_WEIGHT] = view.leader_weight
        links[..., 0, LINK_RELATIVE] = view.leader_relative
        links[..., 0, LINK_COMMAND] = view.leader_command
        present = view.neighbour_weight > 0.0
        links[..., 1:, LINK_MASK] = present
        links[..., 1:, LINK_WEIGHT] = view.neighbour_weight
        links[..., 1:, LINK_RELATIVE] = np.where(present[..., None], view.neighbour_relative, 0.0)
        links[..., 1:, LINK_COMMAND] = np.where(present[..., None], view.neighbour_command, 0.0)
        if self.link_age:
            if ages is None:
                raise ValueError("a layout with link ages needs the ages")
            links[..., LINK_AGE] = ages
        return obs

    def unpack(self, obs: np.ndarray) -> tuple[Neighbourhood, np.ndarray]:
        """Inverse of :meth:`pack`: (Neighbourhood with batch shape (...), own command (..., 4))."""
        obs = np.asarray(obs, dtype=np.float64)
        if obs.shape[-1] != self.size:
            raise ValueError(f"observations must have shape (..., {self.size}), got {obs.shape}")
        links = self.links(obs)
        view = Neighbourhood(
            own=obs[..., OWN_FLAT],
            neighbour_weight=links[..., 1:, LINK_WEIGHT],
            neighbour_relative=links[..., 1:, LINK_RELATIVE],
            neighbour_command=links[..., 1:, LINK_COMMAND],
            leader_weight=links[..., 0, LINK_WEIGHT],
            leader_relative=links[..., 0, LINK_RELATIVE],
            leader_command=links[..., 0, LINK_COMMAND],
        )
        return view, obs[..., OWN_COMMAND]

    def names(self) -> list[str]:
        """One name per observation entry, e.g. ``own.x`` or ``link1.rel.vy`` (link0 = leader)."""
        names = [f"own.{n}" for n in FLAT_NAMES] + [f"own.{n}" for n in COMMAND_NAMES]
        for k in range(self.num_links):
            prefix = "leader" if k == 0 else f"neighbour{k}"
            names += [f"{prefix}.mask", f"{prefix}.weight"]
            names += [f"{prefix}.rel.{n}" for n in FLAT_NAMES] + [f"{prefix}.{n}" for n in COMMAND_NAMES]
            if self.link_age:
                names.append(f"{prefix}.age")
        names += [f"obstacle{k}.{field}" for k in range(self.obstacle_slots) for field in OBSTACLE_FIELDS]
        return names

    def __repr__(self) -> str:
        age = ", link_age=True" if self.link_age else ""
        obstacles = f", obstacle_slots={self.obstacle_slots}" if self.obstacle_slots else ""
        return f"ObservationLayout(max_degree={self.max_degree}{age}{obstacles}, size={self.size})"
