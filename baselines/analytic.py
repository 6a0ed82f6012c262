r"""The stronger analytic baselines: the law with integral action, and the law with tuned gains.

Both read only the observation and speak SB3's ``predict`` protocol, like
:class:`~baselines.consensus.ConsensusPolicy`, and are scored by the same code.

- :class:`IntegralPolicy` (``--policy integral``): the decentralised proof-consistent law with a
  fifth, integral level on the position channel (:mod:`quadform_env.control.integral`):
  r̄_i = (−α⁰ Z_i − Σ_{k=1}^4 α^k C_i(S^k) + H_a^i r̄_L + Σ_j a_ij r̄_j) / K_i with
  Z_i[n] = Z_i[n−1] + dt C_i(S¹)[n]. It removes the steady offsets of a constant force or a mass
  error (:mod:`quadform_env.disturbances.theory`).
- ``--policy tuned`` / ``tuned:robust``: :class:`~baselines.consensus.ConsensusPolicy` with the
  gains that ``quadform tune --suite NAME`` found (:mod:`baselines.tuning`), shipped as
  ``baselines/tuned/<suite>.json``;
- ``--policy tuned-integral:robust``: :class:`IntegralPolicy` with the integral law's gains that
  ``quadform tune --suite robust --law integral`` found, ``baselines/tuned/robust_integral.json``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import numpy as np

from quadform_env.control.consensus import consensus_command, consensus_error
from quadform_env.control.gains import FollowerGains
from quadform_env.control.integral import IntegralGains, check_integral_gains

from .consensus import _layout_for, predict_agents

#: Folder of the shipped tuned gains (one JSON file per suite).
TUNED_DIR = Path(__file__).resolve().parent / "tuned"


class _LawGains(NamedTuple):
    """α_p (4) and α_ψ (2) as :func:`~quadform_env.control.consensus.consensus_command` reads
    them, without the 4th-order Hurwitz check (α¹ … α⁴ of a Hurwitz χ_I need not be Hurwitz)."""

    position: tuple[float, ...]
    yaw: tuple[float, ...]


class IntegralPolicy:
    """The integral law of :mod:`quadform_env.control.integral` acting from observations.

    Args:
        gains: :class:`~quadform_env.control.integral.IntegralGains` (default:
            (s + 0.25)(s + 0.5)³(s + 0.75)).
        dt: the env's control period [s] (the accumulator's step).
        command_limits: ℓ = (s_max, s_max, s_max, ψ̈_max) the env scales actions by.
        topology: when given, the gains are certified on it at ``dt`` (a ``NotHurwitzError``
            naming ``gains`` if unstable).

    The policy is stateful: it keeps one accumulator Z (3,) [m s] per observation row, zeroed
    where ``episode_start`` is true (and whenever the number of rows changes); call
    :meth:`reset` between episodes if you do not pass ``episode_start``. ``predict`` takes
    (D,), (K, D) or a PettingZoo dict and returns actions r/ℓ clipped to [−1, 1] (``snap`` mode).
    """

    def __init__(
        self,
        gains: IntegralGains | None = None,
        dt: float = 0.05,
        command_limits=(1.0, 1.0, 1.0, 1.0),
        topology=None,
    ) -> None:
        self.gains = IntegralGains() if gains is None else gains
        if not isinstance(self.gains, IntegralGains):
            raise TypeError(f"gains must be IntegralGains, got {type(self.gains).__name__}")
        self.dt = float(dt)
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
        self.command_limits = np.asarray(command_limits, dtype=np.float64)
        if self.command_limits.shape != (4,) or np.any(self.command_limits <= 0):
            raise ValueError(f"command_limits must be 4 positive numbers, got {command_limits!r}")
        self.certificate = None if topology is None else check_integral_gains(topology, self.gains, self.dt)
        self._degree = None if topology is None else topology.max_degree
        self._law = _LawGains(self.gains.feedback, self.gains.yaw)
        self._accumulator: np.ndarray | None = None

    @classmethod
    def for_task(cls, task, gains: IntegralGains | None = None) -> IntegralPolicy:
        """The policy matched to a :class:`~quadform_env.task.FormationTask` in ``snap`` mode."""
        if task.action_mode != "snap":
            raise ValueError(f"the integral baseline acts in snap mode, the task is in {task.action_mode!r} mode")
        return cls(gains, task.decision_period, task.command_limits, task.scenario.topology)

    def bind(self, task) -> None:
        """Adopt ``task``'s decision period (its control period times its ``action_period``: the
        time between two calls of :meth:`predict`, by which Z steps), limits and topology
        (certifying the gains at that period) and zero the accumulators; the scorer calls this
        before each scenario's rollout."""
        if task.action_mode != "snap":
            raise ValueError(f"the integral baseline acts in snap mode, the task is in {task.action_mode!r} mode")
        self.dt = float(task.decision_period)
        self.command_limits = np.asarray(task.command_limits, dtype=np.float64)
        self.certificate = check_integral_gains(task.scenario.topology, self.gains, self.dt)
        self._degree = task.scenario.topology.max_degree
        self.reset()

    def reset(self) -> None:
        """Zero every accumulator (a new episode)."""
        self._accumulator = None

    @property
    def accumulator(self) -> np.ndarray | None:
        """Z (K, 3) [m s] after the last ``predict`` of K rows (None before the first)."""
        return self._accumulator

    def commands(self, obs: np.ndarray, episode_start=None) -> np.ndarray:
        """Virtual inputs (K, 4) [m/s⁴, rad/s²] for observations (K, D); advances Z."""
        obs = np.asarray(obs, dtype=np.float64)
        view = _layout_for(obs.shape[-1], self._degree).unpack(obs)[0]
        rows = obs.shape[:-1]
        if self._accumulator is None or self._accumulator.shape != rows + (3,):
            self._accumulator = np.zeros(rows + (3,))
        elif episode_start is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(rows)
            self._accumulator[start] = 0.0
        k_norm = view.leader_weight + view.neighbour_weight.sum(axis=-1)
        linked = (k_norm > 0.0)[..., None]
        error = consensus_error(view)[..., :3]  # C_i(S¹) [m]
        self._accumulator += np.where(linked, self.dt * error, 0.0)
        r = consensus_command(view, self._law, "feedforward")
        r[..., :3] -= np.where(
            linked, self.gains.position[0] * self._accumulator / np.where(linked, k_norm[..., None], 1.0), 0.0
        )
        return r

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's protocol: ``(actions, state)`` (see the class docstring)."""
        if isinstance(observation, dict):
            return predict_agents(self.predict, observation, state, episode_start)
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        r = self.commands(obs[None] if single else obs, episode_start)
        actions = np.clip(r / self.command_limits, -1.0, 1.0)
        return (actions[0] if single else actions), state

    def __repr__(self) -> str:
        return f"IntegralPolicy(alpha_p={self.gains.position}, dt={self.dt})"


# ----------------------------------------------------------------------------- tuned gains
def tuned_gains_path(suite: str, law: str = "feedforward") -> Path:
    """The shipped JSON of the gains of ``law`` tuned on ``suite``: ``baselines/tuned/<suite>.json``
    (feedforward) or ``baselines/tuned/<suite>_integral.json``."""
    return TUNED_DIR / (f"{suite}.json" if law == "feedforward" else f"{suite}_{law}.json")


def load_tuned_gains(path: str | Path) -> FollowerGains | IntegralGains:
    """The gains of a ``quadform tune`` JSON file (keys ``alpha_p``, ``alpha_psi``):
    :class:`FollowerGains`, or :class:`IntegralGains` when ``alpha_p`` has five entries."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no tuned gains at {path}: run `quadform tune --suite NAME --out {path}`")
    data = json.loads(path.read_text())
    try:
        position, yaw = tuple(data["alpha_p"]), tuple(data["alpha_psi"])
    except KeyError as error:
        raise ValueError(f"{path} has no {error.args[0]!r}: not a `quadform tune` result") from error
    return IntegralGains(position, yaw) if len(position) == 5 else FollowerGains(position=position, yaw=yaw)


__all__ = ["TUNED_DIR", "IntegralPolicy", "load_tuned_gains", "tuned_gains_path"]
