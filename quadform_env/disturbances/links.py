r"""What the links carry: delays, lost packets (Bernoulli or Gilbert–Elliott bursts) with
hold-last-value, and links that drop and return.

Every link, the leader's included, delivers through :mod:`quadform_env.sim.stages.links`: a
link that receives holds the message its source broadcast ``delay`` steps ago; a link whose
packet is lost keeps its last message and the age of its data grows; a link that is down
delivers nothing (its observation block is empty and the law leaves it out of K_i). The age of
each block's data is part of the observation.

**Delay and stability.** With data k steps old, the decentralised law's error modes change; the
certificate gives them exactly (:func:`~quadform_env.control.certificate.stability_certificate`
with ``delay_steps=k``) and finds the critical delay beyond which the formation diverges.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from quadform_env._numba import njit
from quadform_env.sim.effects import Effect, any_active, no_stage, register_effect, static_links, team_rows
from quadform_env.sim.streams import draws_numpy, team_draws

from ._values import Values, check_probability


# ---------------------------------------------------------------------------------- delay
@dataclass(frozen=True)
class LinkDelay(Effect):
    """Everything a link carries is ``steps`` control steps old (leader links included).

    Attributes:
        steps: k ≥ 0, a whole number or a range ``(low, high)`` of whole numbers drawn per
            episode (default 5).
    """

    steps: object = 5
    slot: ClassVar[str] = "link"
    _values: Values = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        values = Values(self.steps, "LinkDelay.steps", minimum=0.0, integer=True)
        if values.fixed is not None and values.fixed.ndim:
            raise ValueError(f"LinkDelay.steps is one number (or a range) for the team, got {self.steps!r}")
        object.__setattr__(self, "_values", values)

    def history_depth(self, scenario) -> int:
        return int(self._values.largest) + 1

    def bind(self, scenario, batch_size: int):
        return DelayData(np.zeros(batch_size, dtype=bool), np.zeros(batch_size, dtype=np.int64))

    def reset(self, data, rng, teams, world, arrays, scenario) -> None:
        rows = team_rows(teams)
        data.steps[rows] = self._values.draw(rng, teams.size, 1)[:, 0].astype(np.int64)
        world.link_delay[rows] = data.steps[rows][:, None, None]

    def numpy_stage(self, data, world, arrays, settings) -> None:
        """Nothing per step: the delay is set at each reset."""


class DelayData(NamedTuple):
    active: np.ndarray  #: (B,)
    steps: np.ndarray  #: (B,) k


register_effect(LinkDelay, DelayData, no_stage)


# ---------------------------------------------------------------------------- packet loss
@dataclass(frozen=True)
class PacketLoss(Effect):
    r"""Lost packets on every link, each link independently, with hold-last-value.

    ``mean_burst=None``: independent (Bernoulli) losses with ``probability`` per link and step
    (their bursts last 1/(1 − p) steps on average).
    ``mean_burst = b̄``: a Gilbert–Elliott channel per link, two states, every packet lost in the
    bad state and none in the good one, with transition probabilities per step

    .. math::

        P(\text{bad} → \text{good}) = 1/\bar b,\qquad
        P(\text{good} → \text{bad}) = \frac{p}{1 − p}\,\frac{1}{\bar b},

    so that the stationary loss rate is p and losses come in bursts of mean length b̄ steps.
    Each link starts in its stationary distribution.

    Attributes:
        probability: p ∈ [0, 1) (default 0.2).
        mean_burst: b̄ ≥ 1 [steps], or None for independent losses (default).
    """

    probability: float = 0.2
    mean_burst: float | None = None
    slot: ClassVar[str] = "link"

    def __post_init__(self) -> None:
        p = check_probability(self.probability, "PacketLoss.probability")
        if p >= 1.0:
            raise ValueError("PacketLoss.probability must be < 1 (every packet lost leaves no link)")
        if self.mean_burst is None:
            return
        Values(self.mean_burst, "PacketLoss.mean_burst", minimum=1.0)
        if self.good_to_bad > 1.0:
            raise ValueError(
                f"PacketLoss: probability {p} with mean_burst {self.mean_burst} needs P(good → bad) = "
                f"{self.good_to_bad:.3g} > 1; lengthen the bursts"
            )

    @property
    def bad_to_good(self) -> float:
        """P(bad → good) per step of the Gilbert–Elliott channel."""
        return 1.0 / float(self.mean_burst)

    @property
    def good_to_bad(self) -> float:
        """P(good → bad) per step of the Gilbert–Elliott channel."""
        return float(self.probability) / (1.0 - float(self.probability)) * self.bad_to_good

    def bind(self, scenario, batch_size: int):
        b = batch_size
        shape = (b, scenario.num_followers, scenario.topology.max_degree + 1)
        return LossData(
            active=np.zeros(b, dtype=bool),
            purpose=np.zeros(1, dtype=np.uint64),
            channel=np.zeros((b, 3)),
            bursts=np.zeros(b, dtype=bool),
            bad=np.zeros(shape, dtype=bool),
            lost=np.zeros(shape, dtype=bool),
        )

    def reset(self, data, rng, teams, world, arrays, scenario) -> None:
        bursts, rows = self.mean_burst is not None, team_rows(teams)
        data.channel[rows] = (
            self.probability,
            self.bad_to_good if bursts else 0.0,
            self.good_to_bad if bursts else 0.0,
        )
        data.bursts[rows] = bursts
        data.bad[rows] = rng.random((teams.size,) + data.bad.shape[1:]) < self.probability
        data.lost[rows] = False

    def numpy_stage(self, data, world, arrays, settings) -> None:
        on = world.active & data.active
        stepping = on & ~world.fresh
        u = np.zeros(data.bad.shape)
        draws_numpy(world, arrays.steps, data.purpose[0], stepping, u, False)
        p, to_good, to_bad = (data.channel[:, k, None, None] for k in range(3))
        bad = np.where(data.bad, u >= to_good, u < to_bad)
        burst = stepping & data.bursts
        data.bad[burst] = bad[burst]
        lost = np.where(data.bursts[:, None, None], data.bad, u < p)
        data.lost[stepping] = lost[stepping]
        world.link_received[on] &= ~data.lost[on]


class LossData(NamedTuple):
    active: np.ndarray  #: (B,)
    purpose: np.ndarray  #: (1,) uint64 the purpose word of its draws
    channel: np.ndarray  #: (B, 3) p, P(bad → good), P(good → bad) (the last two 0 for independent losses)
    bursts: np.ndarray  #: (B,) bool the Gilbert–Elliott channel (else independent losses)
    bad: np.ndarray  #: (B, N, S) the channel is in its bad state
    lost: np.ndarray  #: (B, N, S) the step's packet is lost


@njit
def packet_loss_stage(data, lo, hi, world, arrays, settings):
    """Lost packets of the teams of ``lo`` … ``hi − 1`` that step (the channels advance, with
    draws from each team's stream) or start an episode (nothing lost) (numpy twin:
    :meth:`PacketLoss.numpy_stage`)."""
    if not any_active(data.active, lo, hi):
        return
    n, slots = data.lost.shape[1], data.lost.shape[2]
    u = np.empty(n * slots)
    for b in range(lo, hi):
        if not (data.active[b] and world.active[b]):
            continue
        if not world.fresh[b]:
            team_draws(world.stream_seed[b], world.stream_episode[b], arrays.steps[b], data.purpose[0], u, False)
            p, to_good, to_bad = data.channel[b, 0], data.channel[b, 1], data.channel[b, 2]
            for i in range(n):
                for s in range(slots):
                    draw = u[i * slots + s]
                    if data.bursts[b]:
                        data.bad[b, i, s] = draw >= to_good if data.bad[b, i, s] else draw < to_bad
                        data.lost[b, i, s] = data.bad[b, i, s]
                    else:
                        data.lost[b, i, s] = draw < p
        for i in range(n):
            for s in range(slots):
                if data.lost[b, i, s]:
                    world.link_received[b, i, s] = False


register_effect(PacketLoss, LossData, packet_loss_stage, teams=True)


# ---------------------------------------------------------------------- switching links
@dataclass(frozen=True)
class LinkOutage:
    """Link ``follower`` – ``other`` is down from ``start`` to ``stop`` [s] of each episode;
    ``other`` is a follower index or ``"leader"``."""

    start: float
    stop: float
    follower: int
    other: int | str

    def __post_init__(self) -> None:
        Values(self.start, "LinkOutage.start", minimum=0.0)
        Values(self.stop, "LinkOutage.stop", minimum=0.0)
        if not self.stop > self.start:
            raise ValueError(f"LinkOutage.stop must be > start, got {self.start} … {self.stop}")


@dataclass(frozen=True)
class SwitchingTopology(Effect):
    """Links drop and return: at random (each link a two-state Markov chain, an undirected link
    as one) and on a schedule of :class:`LinkOutage`. The team reports each step whether
    Lemma 1 (completed) still holds on the live links: every follower receives the leader's
    information through some chain of them (``infos[...]["leader_reachable"]``).

    Attributes:
        drop_probability: P(up → down) per link and control step (default 0.002).
        return_probability: P(down → up) per link and step (default 0.05; mean outage 20 steps).
        schedule: outages (default none).
    """

    drop_probability: float = 0.002
    return_probability: float = 0.05
    schedule: tuple = ()
    slot: ClassVar[str] = "link"
    checks_leader_reachable: ClassVar[bool] = True

    def __post_init__(self) -> None:
        check_probability(self.drop_probability, "SwitchingTopology.drop_probability")
        check_probability(self.return_probability, "SwitchingTopology.return_probability")
        if self.drop_probability > 0.0 and self.return_probability == 0.0:
            raise ValueError("SwitchingTopology: links that drop must be able to return (return_probability > 0)")
        object.__setattr__(self, "schedule", tuple(self.schedule))
        for outage in self.schedule:
            if not isinstance(outage, LinkOutage):
                raise TypeError(f"SwitchingTopology.schedule must hold LinkOutage objects, got {type(outage).__name__}")

    def bind(self, scenario, batch_size: int):
        edge_of, edges, _ = self._links(scenario)
        return SwitchingData(
            active=np.zeros(batch_size, dtype=bool),
            purpose=np.zeros(1, dtype=np.uint64),
            chain=np.zeros((batch_size, 2)),
            up=np.ones((batch_size, edges), dtype=bool),
            live=np.ones((batch_size, edges), dtype=bool),
            edge_of=edge_of,
            outages=np.zeros((batch_size, len(self.schedule), 3)),
        )

    def _links(self, scenario):
        """The link of each slot (N, S) (−1: none), the number of links E, and the schedule as
        rows (K, 3) of start [s], stop [s], link; raises ``ValueError`` for an outage the
        topology does not have."""
        topology = scenario.topology
        n, index, present = topology.num_followers, topology.neighbour_index, static_links(scenario)
        edge_of = np.full(present.shape, -1, dtype=np.int64)
        ids: dict = {}
        for i in range(n):
            for s in range(present.shape[1]):
                if not present[i, s]:
                    continue
                key = (
                    ("leader", i)
                    if s == 0
                    else (
                        tuple(sorted((i, int(index[i, s - 1])))) if not topology.directed else (i, int(index[i, s - 1]))
                    )
                )
                edge_of[i, s] = ids.setdefault(key, len(ids))
        outages = np.zeros((len(self.schedule), 3))
        for k, outage in enumerate(self.schedule):
            if not 0 <= outage.follower < n:
                raise ValueError(f"LinkOutage.follower {outage.follower} is not a follower (0 … {n - 1})")
            leader = outage.other == "leader"
            if not leader and not (isinstance(outage.other, (int, np.integer)) and 0 <= outage.other < n):
                raise ValueError(f"LinkOutage.other must be a follower index or 'leader', got {outage.other!r}")
            key = _link_key(outage.follower, "leader" if leader else int(outage.other), topology)
            if key not in ids:
                raise ValueError(f"LinkOutage: the topology has no link {outage.follower} – {outage.other}")
            outages[k] = (outage.start, outage.stop, ids[key])
        return edge_of, max(len(ids), 1), outages

    def _outage_rows(self, scenario) -> np.ndarray:
        """The schedule as rows (K, 3) of :meth:`_links` for ``scenario``'s topology, computed once
        per topology (a team reset asks for them; building them took 75 µs of a 440 µs reset)."""
        topology = scenario.topology
        # the topology held beside its rows: its id is not reused while the entry lives
        return self._derived(("outages", id(topology)), lambda: (topology, self._links(scenario)[2]))[1]

    def reset(self, data, rng, teams, world, arrays, scenario) -> None:
        rows = team_rows(teams)
        data.chain[rows] = (self.drop_probability, self.return_probability)
        data.outages[rows] = 0.0  # rows past this schedule (another option's longer one): never down
        data.outages[rows, : len(self.schedule)] = self._outage_rows(scenario)
        data.up[rows] = True
        data.live[rows] = True

    def numpy_stage(self, data, world, arrays, settings) -> None:
        on = world.active & data.active
        stepping = on & ~world.fresh
        u = np.zeros(data.up.shape)
        draws_numpy(world, arrays.steps, data.purpose[0], stepping, u, False)
        up = np.where(data.up, u >= data.chain[:, :1], u < data.chain[:, 1:])
        data.up[stepping] = up[stepping]
        live = data.up.copy()
        time = arrays.time[:, None]
        for k in range(data.outages.shape[1]):
            start, stop, edge = data.outages[:, k, 0:1], data.outages[:, k, 1:2], data.outages[:, k, 2].astype(np.int64)
            down = ((time >= start) & (time < stop))[:, 0]
            live[np.arange(on.size), edge] &= ~down
        data.live[on] = live[on]
        linked = data.edge_of >= 0
        links = np.where(linked[None], data.live[:, np.maximum(data.edge_of, 0)], False)
        world.link_up[on] = links[on]


def _link_key(follower: int, other, topology) -> tuple:
    """One key per link: ("leader", i), or the pair of followers (unordered if undirected)."""
    if other == "leader":
        return ("leader", follower)
    pair = (follower, other)
    return pair if topology.directed else tuple(sorted(pair))


class SwitchingData(NamedTuple):
    active: np.ndarray  #: (B,)
    purpose: np.ndarray  #: (1,) uint64 the purpose word of its draws
    chain: np.ndarray  #: (B, 2) P(up → down), P(down → up) per link and step
    up: np.ndarray  #: (B, E) the Markov state of each link
    live: np.ndarray  #: (B, E) up and not in a scheduled outage
    edge_of: np.ndarray  #: (N, S) the link of each slot (−1: none)
    outages: np.ndarray  #: (B, K, 3) start [s], stop [s], link (rows with start = stop: none)


@njit
def switching_stage(data, lo, hi, world, arrays, settings):
    """The live links of the teams of ``lo`` … ``hi − 1`` that step (each link's chain
    advances, with draws from the team's stream) or start an episode, with the scheduled
    outages at the teams' times (numpy twin: :meth:`SwitchingTopology.numpy_stage`)."""
    if not any_active(data.active, lo, hi):
        return
    edges = data.up.shape[1]
    u = np.empty(edges)
    for b in range(lo, hi):
        if not (data.active[b] and world.active[b]):
            continue
        if not world.fresh[b]:
            team_draws(world.stream_seed[b], world.stream_episode[b], arrays.steps[b], data.purpose[0], u, False)
            for e in range(edges):
                data.up[b, e] = u[e] >= data.chain[b, 0] if data.up[b, e] else u[e] < data.chain[b, 1]
        for e in range(edges):
            data.live[b, e] = data.up[b, e]
        time = arrays.time[b]
        for k in range(data.outages.shape[1]):
            if data.outages[b, k, 0] <= time < data.outages[b, k, 1]:
                data.live[b, int(data.outages[b, k, 2])] = False
        for i in range(data.edge_of.shape[0]):
            for s in range(data.edge_of.shape[1]):
                edge = data.edge_of[i, s]
                world.link_up[b, i, s] = edge >= 0 and data.live[b, edge]


register_effect(SwitchingTopology, SwitchingData, switching_stage, teams=True)

__all__ = ["LinkDelay", "LinkOutage", "PacketLoss", "SwitchingTopology"]
