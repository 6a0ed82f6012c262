r"""Collision avoidance around any policy: a control-barrier-function (CBF) safety filter, and an
artificial potential field (APF), the classic reference.

Both read only the observation (own flat outputs, the link blocks, the obstacle block of
:mod:`quadform_env.sim.observation`) and speak SB3's ``predict``. Each wraps a *nominal* policy
(the paper's consensus law by default, ``--policy cbf`` and ``--policy apf``; any policy with
``quadform eval --filter cbf``), turns its action into the snap command it stands for, changes
the command and returns it as a ``snap``-mode action.

**The CBF filter** (:class:`CBFFilter`). After the inner loop each follower is the chain
p'''' = r, so the distance barrier h = ‖P e‖² − R² has relative degree 4 in the snap. Each
follower solves, at every control step,

.. math::

    r^* = \arg\min_r ‖r − r_{nom}‖²\quad\text{s.t.}\quad
    h'''' + c_3 h''' + c_2 h'' + c_1 h' + c_0 h ≥ 0\ \text{for every constraint},\quad |r_k| ≤ s_{max},

(:mod:`quadform_env.control.cbf`: exponential CBF with poles −λ, s⁴ + c₃s³ + … = (s + λ)⁴), one
row per

- sensed obstacle (the K nearest within the sensing range): e = p − c, ė = v − v_o, ë = a,
  e''' = j (obstacles move at constant velocity), R = obstacle radius + ``margin``;
- neighbour j of the graph (link data): e = p_i − p_j, derivatives from the link's relative
  flat vector, R = ``separation``; the pair's constraint is split half and half (Wang, Ames
  & Egerstedt 2017), each follower enforces its half;
- the leader, for a follower that hears it: as a neighbour, but the follower takes the whole
  constraint with the leader's current command r_L (the leader does not yield).

The true relative position of a neighbour is the link's (p_j − d_jL) − (p_i − d_iL) plus
d_jL − d_iL: the filter knows the formation (every follower knows its own slot and its
neighbours'), and needs each team's rows in follower order (as the scorer and the adapters
pass them).

**What is guaranteed, exactly.** In continuous time, with r held by the chain exactly (the
nominal world: the inner loop inverts the model the plant is), every obstacle constraint keeps
h ≥ 0 from a start with ψ_0 … ψ_3 ≥ 0 (hovering outside a static inflated obstacle; a moving
one also far enough for ψ_1 … ψ_3 to start ≥ 0, as the layouts' crossing sphere is at a
reset) as long as the QP is feasible at every instant; a neighbour pair keeps its separation
while both enforce their halves. Not guaranteed: feasibility under the snap bounds (a fast obstacle, or constraints that
point against each other, make the QP infeasible; the filter then applies the fallback of
:func:`~quadform_env.control.cbf.solve_qp`, counts the step in :attr:`CBFFilter.events` and the
scorer reports it per episode); the sampled implementation (r held over dt = 0.05 s satisfies
the condition at the sampling instants only, which the ``margin`` absorbs); pairs of followers
that are not neighbours in the graph (they do not exchange data; the episode still checks
them); progress (a follower pressed against an obstacle by its nominal command may stop there:
deadlock, seen as a large formation error, not as a collision).

**The APF** (:class:`PotentialField`). The nominal command plus a repulsive displacement of the
follower's slot, fed through the law's position gain as the ``setpoint`` mode does
(r = sat(r_nom + α_p¹ δp)):

.. math::

    δp = η \sum_{o:\,d_o < ρ_0} \Big(\frac{1}{d_o} − \frac{1}{ρ_0}\Big)\frac{1}{d_o²}\, n_o,
    \qquad ‖δp‖ ≤ δ_{max},

with d_o the surface distance (obstacles; linked agents at d = ‖e‖ − ``separation``, with their
own, shorter ρ₀), n_o the unit vector away from it (Khatib 1986). No guarantee of any kind.
"""

from __future__ import annotations

import numpy as np

from quadform_env._numba import AVAILABLE as COMPILED
from quadform_env._numba import njit
from quadform_env.control.cbf import CYLINDER, INFEASIBLE, SPHERE, barrier_coefficients, barrier_row, filter_snap
from quadform_env.control.consensus import consensus_command
from quadform_env.control.gains import FollowerGains
from quadform_env.sim.observation import (
    LEADER_SLOT,
    LINK_COMMAND,
    LINK_MASK,
    LINK_RELATIVE,
    OWN_FLAT,
    ObservationLayout,
)
from quadform_env.sim.obstacles import SLOT_CYLINDER, SLOT_MASK, SLOT_RADIUS, SLOT_RELATIVE, SLOT_VELOCITY

from .consensus import ConsensusPolicy, predict_agents

#: Default poles λ [1/s] of the exponential CBF (selected on the validation seeds of the
#: ``obstacles`` suite; see the guide).
DEFAULT_RATES = (2.0, 2.0, 2.0, 2.0)
#: Default inflation of every obstacle radius [m] (absorbs the sampling of r at dt).
DEFAULT_MARGIN = 0.1
#: The APF's defaults (gain η = 2 m³, influence ρ₀ = 1.5 m) and the CBF's poles were the best of
#: small grids on the ``obstacles-validation`` seeds: λ ∈ {1.5, 2, 2.5, 3} (fewest unsafe episodes,
#: then lowest cost), η ∈ {2, 10} × ρ₀ ∈ {1.5, 2.5} m.
#: Default least separation of two followers that the filter keeps [m].
DEFAULT_SEPARATION = 0.4


def _dot(x, y):
    return np.einsum("...i,...i->...", x, y)


class _Wrapper:
    """What the filter and the field share: the nominal policy, the task's layout, limits,
    formation and graph, and the conversion of the nominal action to its command."""

    def __init__(self, policy=None, nominal_mode: str | None = None, nominal_sees_obstacles: bool = False, task=None):
        self._default_policy = policy is None
        self.policy = policy
        self.nominal_mode = getattr(policy, "action_mode", "snap") if nominal_mode is None else nominal_mode
        if self.nominal_mode not in ("snap", "residual"):
            raise ValueError(
                f"a safety filter wraps policies in snap or residual mode, got {self.nominal_mode!r}: the filtered "
                "command must be the policy's own command, and in gains or setpoint mode the filter cannot know it"
            )
        self.nominal_sees_obstacles = bool(nominal_sees_obstacles)
        self.action_mode = "snap"
        self.layout: ObservationLayout | None = None
        if task is not None:
            self.bind(task)

    def bind(self, task) -> None:
        """Adopt ``task``'s layout, limits, formation and graph, and bind the nominal policy (the
        scorer calls this before each scenario's rollout)."""
        if task.scenario.obstacles is None:
            raise ValueError("a safety filter needs a world with obstacles (the obstacles option)")
        if task.action_mode != "snap":
            raise ValueError(f"a safety filter returns snap actions, the task is in {task.action_mode!r} mode")
        self.layout = task.layout
        self.free_layout = ObservationLayout(self.layout.max_degree, self.layout.link_age)
        self.command_limits = np.asarray(task.command_limits, dtype=np.float64)
        self.residual_scale = float(task.residual_scale)
        self.gains: FollowerGains = task.scenario.gains
        self.num_followers = task.num_followers
        offsets = task.scenario.formation.offsets
        topology = task.scenario.topology
        #: (N, M, 3) d_jL − d_iL per neighbour slot (0 where there is no neighbour)
        self.slot_offsets = offsets[topology.neighbour_index] - offsets[:, None, :]
        self.offsets = np.asarray(offsets)
        seen = task if self.nominal_sees_obstacles else _FreeTask(task, self.free_layout)
        if self._default_policy:
            self.policy = ConsensusPolicy.for_task(task)
        else:
            bind = getattr(self.policy, "bind", None)
            if callable(bind):
                bind(seen)

    def nominal_commands(self, obs: np.ndarray, state, episode_start):
        """(K, 4) the nominal policy's command for observations (K, D), and its state."""
        inner_obs = obs if self.nominal_sees_obstacles else obs[:, : self.free_layout.size]
        actions, state = self.policy.predict(inner_obs, state, episode_start, deterministic=True)
        actions = np.clip(np.asarray(actions, dtype=np.float64).reshape(obs.shape[0], 4), -1.0, 1.0)
        if self.nominal_mode == "snap":
            return actions * self.command_limits, state
        base = consensus_command(self.layout.unpack(obs)[0], self.gains, "feedforward")
        return np.clip(base + self.residual_scale * self.command_limits * actions, -self.command_limits,
                       self.command_limits), state  # fmt: skip

    def _rows(self, obs: np.ndarray) -> np.ndarray:
        if self.layout is None:
            raise RuntimeError(f"bind {type(self).__name__} to a task with obstacles first (bind(task), or task=)")
        if obs.ndim != 2 or obs.shape[-1] != self.layout.size:
            raise ValueError(f"observations must have shape (K, {self.layout.size}), got {obs.shape}")
        if obs.shape[0] % self.num_followers:
            raise ValueError(
                f"a safety filter needs whole teams of {self.num_followers} followers stacked in follower order, "
                f"got {obs.shape[0]} rows"
            )
        return np.arange(obs.shape[0]) % self.num_followers

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's protocol: ``(actions, state)``, snap-mode actions for observations (K, D) of
        whole teams in follower order, or a PettingZoo dict."""
        if isinstance(observation, dict):
            return predict_agents(self.predict, observation, state, episode_start)
        obs = np.asarray(observation, dtype=np.float64)
        follower = self._rows(obs)
        nominal, state = self.nominal_commands(obs, state, episode_start)
        r = self.commands(obs, follower, nominal)
        return np.clip(r / self.command_limits, -1.0, 1.0), state

    def _geometry(self, obs: np.ndarray, follower: np.ndarray):
        """Own flat derivatives (K, 4, 3), obstacle slots (K, K_o, 9), and for the links (leader
        slot first) the mask (K, M + 1), relative derivatives e^(k) = own − other (K, M + 1, 4, 3)
        and the other's snap command (K, M + 1, 3)."""
        own = obs[:, OWN_FLAT][:, :12].reshape(-1, 4, 3)
        slots = self.layout.obstacles(obs)
        links = self.layout.links(obs)
        mask = links[..., LINK_MASK] > 0.5
        relative = -links[..., LINK_RELATIVE][..., :12].reshape(obs.shape[0], -1, 4, 3)  # own − other
        relative[:, 1:, 0] -= self.slot_offsets[follower]
        relative[:, LEADER_SLOT, 0] += self.offsets[follower]
        command = links[..., LINK_COMMAND][..., :3]
        return own, slots, mask, relative, command


class _FreeTask:
    """A task seen without its obstacle block (for binding a nominal policy built for free space)."""

    def __init__(self, task, layout: ObservationLayout) -> None:
        self._task, self.layout = task, layout

    def __getattr__(self, name):
        return getattr(self._task, name)


class CBFFilter(_Wrapper):
    """The CBF-QP safety filter around a nominal policy (module docstring).

    Args:
        policy: the nominal policy (default: the paper's consensus law of the task bound).
        rates: the poles λ1 … λ4 [1/s] of the exponential CBF.
        margin: inflation of every obstacle radius [m].
        separation: least distance between two linked followers (and the leader) [m].
        nominal_mode: the nominal policy's action mode (default: its ``action_mode``, else snap).
        nominal_sees_obstacles: pass the obstacle block to the nominal policy (one trained with it).
        task: the :class:`~quadform_env.task.FormationTask` to bind now (a world with obstacles, in
            snap mode); otherwise :meth:`bind` it before :meth:`predict` (the scorer does).

    Attributes:
        events: counts since the last :meth:`reset_events`: ``steps`` (follower-steps filtered),
            ``active`` (the QP changed the command) and ``infeasible`` (the fallback was used).
        last_status: (K,) the QP status of each row of the last call (0 free, 1 filtered, 2 infeasible).
    """

    def __init__(
        self,
        policy=None,
        rates=DEFAULT_RATES,
        margin: float = DEFAULT_MARGIN,
        separation: float = DEFAULT_SEPARATION,
        nominal_mode: str | None = None,
        nominal_sees_obstacles: bool = False,
        task=None,
    ) -> None:
        self.rates = tuple(float(x) for x in rates)
        self.coefficients = barrier_coefficients(self.rates)
        self.margin = float(margin)
        self.separation = float(separation)
        if not (np.isfinite(self.margin) and self.margin >= 0):
            raise ValueError(f"margin must be a finite number >= 0 [m], got {margin!r}")
        if not (np.isfinite(self.separation) and self.separation > 0):
            raise ValueError(f"separation must be a finite number > 0 [m], got {separation!r}")
        self.last_status = np.zeros(0, dtype=np.int64)
        self.reset_events()
        super().__init__(policy, nominal_mode, nominal_sees_obstacles, task)

    def reset_events(self) -> None:
        self.events = {"steps": 0, "active": 0, "infeasible": 0}

    def constraints(self, obs: np.ndarray, follower: np.ndarray):
        """The rows g·r ≥ b of every follower: G (K, m, 3), b (K, m), mask (K, m), m = K_o + M + 1
        (compiled when numba is installed; :meth:`constraints_numpy`, built on
        :func:`~quadform_env.control.cbf.barrier_row`, is the reference)."""
        if not COMPILED:
            return self.constraints_numpy(obs, follower)
        own, slots, link_mask, relative, command = self._geometry(obs, follower)
        k, obstacles, links = obs.shape[0], slots.shape[1], link_mask.shape[1]
        G, b = np.zeros((k, obstacles + links, 3)), np.zeros((k, obstacles + links))
        mask = np.zeros((k, obstacles + links), dtype=bool)
        arrays = (np.ascontiguousarray(x) for x in (own, slots, link_mask, relative, command))
        _constraint_rows(*arrays, np.array(self.coefficients), self.margin, self.separation, G, b, mask)
        return G, b, mask

    def constraints_numpy(self, obs: np.ndarray, follower: np.ndarray):
        """Numpy twin of :meth:`constraints`."""
        own, slots, link_mask, relative, command = self._geometry(obs, follower)
        sensed = slots[..., SLOT_MASK] > 0.5
        # obstacles: e = p − c = −rel, ė = v − v_o, ë = a, e''' = j, each projected by P beforehand
        # (P is a 0/1 diagonal, so the projected vectors with P = I give the same barrier)
        axes = np.where(slots[..., SLOT_CYLINDER, None] > 0.5, CYLINDER, SPHERE)
        e = -slots[..., SLOT_RELATIVE]
        de = own[:, None, 1] - slots[..., SLOT_VELOCITY]
        d2e, d3e = (np.broadcast_to(own[:, None, k], e.shape) for k in (2, 3))
        radius = np.where(sensed, slots[..., SLOT_RADIUS] + self.margin, 1.0)
        g_o, b_o = barrier_row(axes * e, axes * de, axes * d2e, axes * d3e, radius, self.rates)
        # links: a neighbour takes its half; the leader slot the whole constraint, with r_L
        g_l, b_l = barrier_row(*(relative[..., k, :] for k in range(4)), self.separation, self.rates, share=0.5)
        b_l[:, LEADER_SLOT] = 2.0 * b_l[:, LEADER_SLOT] + _dot(g_l[:, LEADER_SLOT], command[:, LEADER_SLOT])
        G = np.concatenate([g_o, g_l], axis=1)
        b = np.concatenate([b_o, b_l], axis=1)
        mask = np.concatenate([sensed, link_mask], axis=1)
        return np.ascontiguousarray(G), np.ascontiguousarray(b), np.ascontiguousarray(mask)

    def commands(self, obs: np.ndarray, follower: np.ndarray, nominal: np.ndarray) -> np.ndarray:
        """(K, 4) filtered commands for observations (K, D) and nominal commands (K, 4)."""
        G, b, mask = self.constraints(obs, follower)
        out = nominal.copy()
        snap = np.ascontiguousarray(nominal[:, :3])
        filtered = np.empty_like(snap)
        status = np.empty(obs.shape[0], dtype=np.int64)
        filter_snap(snap, G, b, mask, np.ascontiguousarray(self.command_limits[:3]), filtered, status)
        out[:, :3] = filtered
        self.last_status = status
        self.events["steps"] += int(status.size)
        self.events["active"] += int(np.count_nonzero(status))
        self.events["infeasible"] += int(np.count_nonzero(status == INFEASIBLE))
        return out

    def __repr__(self) -> str:
        return f"CBFFilter(policy={self.policy!r}, rates={self.rates}, margin={self.margin})"


@njit(cache=True)
def _barrier_into(pe, pde, pd2e, pd3e, radius, c, share, G, b, k, row):
    """Row ``row`` of follower ``k``: g = 2 Pe and b = −share X of the exponential barrier of the
    (projected) relative derivatives (:func:`~quadform_env.control.cbf.barrier_row`)."""
    ee = de_e = de_de = e_d2e = de_d2e = e_d3e = d2e_d2e = de_d3e = 0.0
    for i in range(3):
        ee += pe[i] * pe[i]
        de_e += pe[i] * pde[i]
        de_de += pde[i] * pde[i]
        e_d2e += pe[i] * pd2e[i]
        de_d2e += pde[i] * pd2e[i]
        e_d3e += pe[i] * pd3e[i]
        d2e_d2e += pd2e[i] * pd2e[i]
        de_d3e += pde[i] * pd3e[i]
    h = ee - radius * radius
    dh = 2.0 * de_e
    d2h = 2.0 * (de_de + e_d2e)
    d3h = 2.0 * (3.0 * de_d2e + e_d3e)
    q = 2.0 * (3.0 * d2e_d2e + 4.0 * de_d3e)
    for i in range(3):
        G[k, row, i] = 2.0 * pe[i]
    b[k, row] = -share * (q + c[3] * d3h + c[2] * d2h + c[1] * dh + c[0] * h)


@njit(cache=True)
def _constraint_rows(own, slots, link_mask, relative, command, c, margin, separation, G, b, mask):
    """:meth:`CBFFilter.constraints` for the arrays of :meth:`_Wrapper._geometry`."""
    rows, obstacles, links = own.shape[0], slots.shape[1], link_mask.shape[1]
    pe, pde, pd2e, pd3e = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for k in range(rows):
        for o in range(obstacles):
            if slots[k, o, SLOT_MASK] <= 0.5:
                continue
            mask[k, o] = True
            planar = slots[k, o, SLOT_CYLINDER] > 0.5
            for i in range(3):
                keep = 0.0 if planar and i == 2 else 1.0
                pe[i] = -keep * slots[k, o, 1 + i]
                pde[i] = keep * (own[k, 1, i] - slots[k, o, 4 + i])
                pd2e[i] = keep * own[k, 2, i]
                pd3e[i] = keep * own[k, 3, i]
            _barrier_into(pe, pde, pd2e, pd3e, slots[k, o, SLOT_RADIUS] + margin, c, 1.0, G, b, k, o)
        for link in range(links):
            if not link_mask[k, link]:
                continue
            row = obstacles + link
            mask[k, row] = True
            leader = link == LEADER_SLOT
            _barrier_into(relative[k, link, 0], relative[k, link, 1], relative[k, link, 2], relative[k, link, 3],
                          separation, c, 1.0 if leader else 0.5, G, b, k, row)  # fmt: skip
            if leader:  # the leader does not yield: its command r_L is on the other side
                for i in range(3):
                    b[k, row] += G[k, row, i] * command[k, link, i]


class PotentialField(_Wrapper):
    """The APF around a nominal policy (module docstring).

    Args:
        policy: the nominal policy (default: the paper's consensus law of the task bound).
        gain: η [m³].
        influence: ρ₀ [m], the surface distance beyond which nothing repels.
        max_offset: δ_max [m].
        separation: the least distance to a linked agent [m] (its surface, for the repulsion).
        agent_influence: ρ₀ of the linked agents [m] (beyond ``separation``): small, so that the
            team in formation (neighbours 1.4 m apart) is not pushed apart.
        nominal_mode, nominal_sees_obstacles, task: as for :class:`CBFFilter`.
    """

    def __init__(
        self,
        policy=None,
        gain: float = 2.0,
        influence: float = 1.5,
        max_offset: float = 3.0,
        separation: float = DEFAULT_SEPARATION,
        agent_influence: float = 0.5,
        nominal_mode: str | None = None,
        nominal_sees_obstacles: bool = False,
        task=None,
    ) -> None:
        for name, value in (("gain", gain), ("influence", influence), ("max_offset", max_offset),
                            ("separation", separation), ("agent_influence", agent_influence)):  # fmt: skip
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        self.gain, self.influence, self.max_offset, self.separation, self.agent_influence = map(
            float, (gain, influence, max_offset, separation, agent_influence)
        )
        super().__init__(policy, nominal_mode, nominal_sees_obstacles, task)

    def _push(self, away: np.ndarray, distance: np.ndarray, present: np.ndarray, influence: float) -> np.ndarray:
        """Σ η (1/d − 1/ρ₀)/d² n over the slots (..., S) of vectors ``away`` (..., S, 3), ρ₀ = ``influence``."""
        norm = np.linalg.norm(away, axis=-1)
        unit = away / np.where(norm > 0, norm, 1.0)[..., None]
        d = np.maximum(distance, 1e-3)
        weight = np.where(present & (d < influence), self.gain * (1.0 / d - 1.0 / influence) / d**2, 0.0)
        return np.einsum("...s,...si->...i", weight, unit)

    def commands(self, obs: np.ndarray, follower: np.ndarray, nominal: np.ndarray) -> np.ndarray:
        _, slots, link_mask, relative, _ = self._geometry(obs, follower)
        away = -slots[..., SLOT_RELATIVE]  # p − c (z = 0 for cylinders)
        distance = np.linalg.norm(away, axis=-1) - slots[..., SLOT_RADIUS]
        offset = self._push(away, distance, slots[..., SLOT_MASK] > 0.5, self.influence)
        e = relative[..., 0, :]
        offset += self._push(e, np.linalg.norm(e, axis=-1) - self.separation, link_mask, self.agent_influence)
        size = np.linalg.norm(offset, axis=-1, keepdims=True)
        offset *= np.minimum(1.0, self.max_offset / np.maximum(size, 1e-12))
        out = nominal.copy()
        out[:, :3] = np.clip(nominal[:, :3] + self.gains.position[0] * offset, -self.command_limits[:3],
                             self.command_limits[:3])  # fmt: skip
        return out

    def __repr__(self) -> str:
        return f"PotentialField(policy={self.policy!r}, gain={self.gain}, influence={self.influence})"


#: Filters by name (``quadform eval --filter NAME``).
FILTERS = {"cbf": CBFFilter, "apf": PotentialField}


__all__ = ["DEFAULT_MARGIN", "DEFAULT_RATES", "DEFAULT_SEPARATION", "FILTERS", "CBFFilter", "PotentialField"]
