"""The paper's consensus laws as a policy that reads only observations and speaks SB3's
``predict`` protocol, so the analytic law and a learned model go through the same scorer."""

from __future__ import annotations

import numpy as np

from quadform_env.control.consensus import VARIANTS, JointSolver, check_variant, consensus_command
from quadform_env.control.gains import FollowerGains
from quadform_env.control.graph import Topology
from quadform_env.sim.observation import LINK_SIZE, OWN_SIZE, ObservationLayout
from quadform_env.sim.obstacles import OBSTACLE_SLOT_SIZE


class ConsensusPolicy:
    """Consensus law ``variant`` acting from per-follower observations.

    Args:
        variant: ``feedforward`` (the reference), ``joint`` or ``printed``
            (see :mod:`quadform_env.control.consensus`).
        yaw_variant: yaw law (default: ``variant``).
        gains: α_p and α_ψ (the paper's by default).
        command_limits: (s_max, s_max, s_max, ψ̈_max) that the env scales actions by.
        action_mode: the env's ``snap`` or ``residual`` mode; in ``residual`` mode the
            policy outputs the difference to the env's own feed-forward baseline.
        residual_scale: the env's ``residual_scale``.
        baseline_variant: the law behind the env's residual actions.
        topology: required by ``joint``, which needs each team's observations stacked in
            follower order (a centralised oracle).

    ``predict(obs)`` takes an observation (D,), a batch (K, D) or a PettingZoo dict
    ``{agent: obs}`` and returns the normalised actions in the same form (float64, clipped
    to [−1, 1]) and ``None`` as the recurrent state.
    """

    def __init__(
        self,
        variant: str = "feedforward",
        yaw_variant: str | None = None,
        gains: FollowerGains | None = None,
        command_limits=(1.0, 1.0, 1.0, 1.0),
        action_mode: str = "snap",
        topology: Topology | None = None,
        residual_scale: float = 0.25,
        baseline_variant: str = "feedforward",
    ) -> None:
        self.variant = check_variant(variant)
        self.yaw_variant = variant if yaw_variant is None else check_variant(yaw_variant, "yaw_variant")
        self.gains = FollowerGains() if gains is None else gains
        #: the gains of the env's own law behind residual actions (those of ``gains`` unless set)
        self.baseline_gains = self.gains
        self.command_limits = np.asarray(command_limits, dtype=np.float64)
        if self.command_limits.shape != (4,) or np.any(self.command_limits <= 0):
            raise ValueError(f"command_limits must be 4 positive numbers, got {command_limits!r}")
        if action_mode not in ("snap", "residual", "gains", "setpoint"):
            raise ValueError(f"unknown action_mode {action_mode!r}")
        self.action_mode = action_mode
        self.residual_scale = float(residual_scale)
        self.baseline_variant = check_variant(baseline_variant, "baseline_variant")
        self.topology = topology
        self._degree = None if topology is None else topology.max_degree
        self._solver = None
        if "joint" in (self.variant, self.yaw_variant):
            if topology is None:
                raise ValueError("the joint variant is a centralised oracle: pass the team's topology")
            self._solver = JointSolver(topology)

    @classmethod
    def from_env(cls, env, variant: str = "feedforward", yaw_variant: str | None = None) -> ConsensusPolicy:
        """The policy matched to an environment's limits, mode, gains and topology (a
        PettingZoo, Gymnasium or SB3 environment of this package)."""
        return cls.for_task(_task_of(env), variant, yaw_variant)

    @classmethod
    def for_task(cls, task, variant: str = "feedforward", yaw_variant: str | None = None) -> ConsensusPolicy:
        """The policy matched to a :class:`~quadform_env.task.FormationTask`."""
        return cls(
            variant,
            yaw_variant,
            gains=task.scenario.gains,
            command_limits=task.command_limits,
            action_mode=task.action_mode,
            topology=task.scenario.topology,
            residual_scale=task.residual_scale,
            baseline_variant=task.baseline_variant,
        )

    def commands(self, obs: np.ndarray) -> np.ndarray:
        """Virtual inputs (..., 4) [m/s⁴, rad/s²] of the law for observations (..., D)."""
        obs = np.asarray(obs, dtype=np.float64)
        layout = _layout_for(obs.shape[-1], self._degree)
        if self._solver is None:
            return consensus_command(layout.unpack(obs)[0], self.gains, self.variant, self.yaw_variant)
        n = self._solver.num_followers
        if obs.ndim < 2 or obs.shape[-2] % n:
            raise ValueError(
                f"the joint variant needs whole teams of {n} followers stacked in order, got shape {obs.shape}"
            )
        teams = obs.reshape(obs.shape[:-2] + (-1, n, obs.shape[-1]))
        r = consensus_command(layout.unpack(teams)[0], self.gains, self.variant, self.yaw_variant, self._solver)
        return r.reshape(obs.shape[:-1] + (4,))

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's protocol: ``(actions, state)``; see the class docstring for the forms."""
        if isinstance(observation, dict):
            return predict_agents(self.predict, observation, state, episode_start)
        obs = np.asarray(observation, dtype=np.float64)
        own_law = self.variant == self.yaw_variant == self.baseline_variant and self.gains == self.baseline_gains
        if self.action_mode in ("gains", "setpoint"):
            if not own_law:
                raise ValueError(
                    f"in {self.action_mode!r} mode the consensus policy can only be the env's own law (zero actions); "
                    "use snap mode for other laws or gains"
                )
            return np.zeros(obs.shape[:-1] + ({"gains": 6, "setpoint": 10}[self.action_mode],)), state
        if self.action_mode == "residual" and own_law:
            return np.zeros(obs.shape[:-1] + (4,)), state  # the env's own baseline: nothing to add
        r = self.commands(obs)
        if self.action_mode == "residual":
            base = consensus_command(
                _layout_for(obs.shape[-1], self._degree).unpack(obs)[0], self.baseline_gains, self.baseline_variant
            )
            return np.clip((r - base) / (self.residual_scale * self.command_limits), -1.0, 1.0), state
        return np.clip(r / self.command_limits, -1.0, 1.0), state

    def __repr__(self) -> str:
        return f"ConsensusPolicy(variant={self.variant!r}, yaw_variant={self.yaw_variant!r})"


def predict_agents(predict, observation: dict, state=None, episode_start=None):
    """``predict`` (SB3's protocol on rows (K, D)) applied to a PettingZoo dict ``{agent: obs}``:
    one batch in the dict's agent order, returned as ``({agent: action}, state)``."""
    agents = list(observation)
    actions, _ = predict(np.stack([observation[a] for a in agents]), state, episode_start)
    return dict(zip(agents, actions, strict=True)), state


def _layout_for(size: int, degree: int | None = None) -> ObservationLayout:
    """The observation layout of observations of ``size`` entries: 18 + 20 (M + 1), or
    18 + 21 (M + 1) with link ages (robust world); ``degree`` M resolves the rare sizes that
    fit both, and with it a remainder of 9 K entries is read as K obstacle slots."""
    candidates = []
    for link_age in (False, True):
        width = LINK_SIZE + (1 if link_age else 0)
        if degree is None:
            slots, rest = divmod(size - OWN_SIZE, width)
            if not rest and slots >= 1:
                candidates.append(ObservationLayout(slots - 1, link_age=link_age))
            continue
        obstacles, rest = divmod(size - OWN_SIZE - width * (degree + 1), OBSTACLE_SLOT_SIZE)
        if not rest and obstacles >= 0:
            candidates.append(ObservationLayout(degree, link_age=link_age, obstacle_slots=obstacles))
    if len(candidates) != 1:
        what = "is not" if not candidates else "is ambiguous as"
        raise ValueError(
            f"{size} {what} a formation observation size (18 + 20 (M + 1), or 18 + 21 (M + 1) with link ages, "
            "+ 9 K with K obstacle slots)"
        )
    return candidates[0]


def _task_of(env):
    """The FormationTask behind a PettingZoo, Gymnasium or SB3 environment."""
    for candidate in (env, getattr(env, "unwrapped", None)):
        task = getattr(candidate, "task", None)
        if task is not None:
            return task
    get_attr = getattr(env, "get_attr", None)
    if get_attr is not None:
        return get_attr("task", [0])[0]
    raise TypeError(f"cannot find a formation task behind {type(env).__name__}")


__all__ = ["VARIANTS", "ConsensusPolicy"]
