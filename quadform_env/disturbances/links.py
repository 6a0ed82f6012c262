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
from quadform_env.sim.effects import Effect, no_stage, register_effect, static_links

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
        data.steps[teams] = self._values.draw(rng, teams.size, 1)[:, 0].astype(np.int64)
        world.link_delay[teams] = data.steps[teams][:, None, None]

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
        shape = (batch_size, scenario.num_followers, scenario.topology.max_degree + 1)
        return LossData(np.zeros(batch_size, dtype=bool), np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool))

    def reset(self, data, rng, teams, world, arrays, scenario) -> None:
        data.bad[teams] = rng.random((teams.size,) + data.bad.shape[1:]) < self.probability
        data.lost[teams] = False

    def draw(self, data, rng, time) -> None:
        on = data.active
        u = rng.random((np.count_nonzero(on),) + data.bad.shape[1:])
        if self.mean_burst is None:
            data.lost[on] = u < self.probability
            return
        data.bad[on] = np.where(data.bad[on], u >= self.bad_to_good, u < self.good_to_bad)
        data.lost[on] = data.bad[on]

    def numpy_stage(self, data, world, arrays, settings) -> None:
        on = world.active & data.active
        world.link_received[on] &= ~data.lost[on]


class LossData(NamedTuple):
    active: np.ndarray  #: (B,)
    bad: np.ndarray  #: (B, N, S) the channel is in its bad state
    lost: np.ndarray  #: (B, N, S) the step's packet is lost


@njit
def packet_loss_stage(data, lo, hi, world, arrays, settings):
    """Lost packets of the stepping teams of ``lo`` … ``hi − 1`` (numpy twin:
    :meth:`PacketLoss.numpy_stage`)."""
    for b in range(lo, hi):
        if not (data.active[b] and world.active[b]):
            continue
        for i in range(data.lost.shape[1]):
            for s in range(data.lost.shape[2]):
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
        edges = max(len(ids), 1)
        return SwitchingData(
            active=np.zeros(batch_size, dtype=bool),
            up=np.ones((batch_size, edges), dtype=bool),
            live=np.ones((batch_size, edges), dtype=bool),
            edge_of=edge_of,
            outages=outages,
        )

    def reset(self, data, rng, teams, world, arrays, scenario) -> None:
        data.up[teams] = True
        data.live[teams] = True
        self._apply_schedule(data, np.zeros(data.up.shape[0]), teams)

    def draw(self, data, rng, time) -> None:
        on = data.active
        u = rng.random((np.count_nonzero(on), data.up.shape[1]))
        data.up[on] = np.where(data.up[on], u >= self.drop_probability, u < self.return_probability)
        data.live[on] = data.up[on]
        self._apply_schedule(data, time, on)

    @staticmethod
    def _apply_schedule(data, time, teams) -> None:
        for start, stop, edge in data.outages:
            down = (time >= start) & (time < stop)
            data.live[teams, int(edge)] &= ~down[teams]

    def numpy_stage(self, data, world, arrays, settings) -> None:
        on = world.active & data.active
        linked = data.edge_of >= 0
        live = np.where(linked[None], data.live[:, np.maximum(data.edge_of, 0)], False)
        world.link_up[on] = live[on]


def _link_key(follower: int, other, topology) -> tuple:
    """One key per link: ("leader", i), or the pair of followers (unordered if undirected)."""
    if other == "leader":
        return ("leader", follower)
    pair = (follower, other)
    return pair if topology.directed else tuple(sorted(pair))


class SwitchingData(NamedTuple):
    active: np.ndarray  #: (B,)
    up: np.ndarray  #: (B, E) the Markov state of each link
    live: np.ndarray  #: (B, E) up and not in a scheduled outage
    edge_of: np.ndarray  #: (N, S) the link of each slot (−1: none)
    outages: np.ndarray  #: (K, 3) start [s], stop [s], link


@njit
def switching_stage(data, lo, hi, world, arrays, settings):
    """The live links of the stepping teams of ``lo`` … ``hi − 1`` (numpy twin:
    :meth:`SwitchingTopology.numpy_stage`)."""
    for b in range(lo, hi):
        if not (data.active[b] and world.active[b]):
            continue
        for i in range(data.edge_of.shape[0]):
            for s in range(data.edge_of.shape[1]):
                edge = data.edge_of[i, s]
                world.link_up[b, i, s] = edge >= 0 and data.live[b, edge]


register_effect(SwitchingTopology, SwitchingData, switching_stage, teams=True)

__all__ = ["LinkDelay", "LinkOutage", "PacketLoss", "SwitchingTopology"]
