r"""A policy that holds one action per episode, or a schedule of actions over the episode.

In the ``gains`` mode an action a ∈ [−1, 1]⁶ scales the law's gains (f_k = high_k^{a_k} or
low_k^{−a_k}, user guide, docs/guide/action-modes.md); the ``tuned`` law is one such constant,
common to all followers. :class:`HeldActionPolicy` is that kind of policy: every follower applies
the same action, decided once per episode, or, with a schedule of S segments starting at
t₀ = 0 < t₁ < … < t_{S−1} [s], the action of the segment the episode clock t is in:

.. math::

    a_i(t) = a_s, \qquad s = \max\{k : t_k ≤ t\},

t the time since the episode started (decisions × decision period). A follower needs nothing
but its own clock, so the policy is decentralised. :mod:`training.episodic` learns it.

A *population* of P policies, actions (P, S, A), acts on P teams of N followers at once (rows
team-major, row = team N + follower), so one batched rollout scores P candidates on the same
seeds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .consensus import predict_agents


class HeldActionPolicy:
    """Actions held per episode segment (module docstring).

    Args:
        actions: (A,) one action for the whole episode, (S, A) a schedule, or (P, S, A) a
            population of P schedules; entries in [−1, 1].
        segment_starts_s: (S,) start times [s] of the segments, the first 0, increasing.
        followers: N, the followers per team (needed for a population).
    """

    def __init__(self, actions, segment_starts_s=(0.0,), followers: int | None = None) -> None:
        actions = np.asarray(actions, dtype=np.float64)
        starts = np.asarray(segment_starts_s, dtype=np.float64)
        if starts.ndim != 1 or starts.size < 1 or starts[0] != 0.0 or np.any(np.diff(starts) <= 0):
            raise ValueError(f"segment_starts_s must start at 0 and increase, got {segment_starts_s!r}")
        if actions.ndim == 1:
            actions = actions[None]
        if actions.ndim not in (2, 3) or actions.shape[-2] != starts.size:
            raise ValueError(
                f"actions must have shape (A,), ({starts.size}, A) or (P, {starts.size}, A) for "
                f"{starts.size} segments, got {np.shape(actions)}"
            )
        if not np.all(np.isfinite(actions)) or np.any(np.abs(actions) > 1.0):
            raise ValueError("actions must be finite and in [-1, 1]")
        if actions.ndim == 3 and not (isinstance(followers, int) and followers >= 1):
            raise ValueError("a population of actions (P, S, A) needs followers (N per team)")
        self.actions = actions
        self.segment_starts_s = starts
        self.followers = followers
        self.decision_period_s: float | None = None
        self._decisions: np.ndarray | None = None

    @property
    def population(self) -> int | None:
        """P for a population, None for one policy."""
        return self.actions.shape[0] if self.actions.ndim == 3 else None

    @property
    def action_size(self) -> int:
        return self.actions.shape[-1]

    def bind(self, task) -> None:
        """Read the decision period (control period × ``action_period``) from ``task``."""
        self.decision_period_s = float(task.scenario.control_period * task.action_period)

    def segment(self, decisions: np.ndarray) -> np.ndarray:
        """The segment index of each row after ``decisions`` decisions of its episode."""
        if self.segment_starts_s.size == 1:
            return np.zeros(decisions.shape, dtype=np.int64)
        if self.decision_period_s is None:
            raise RuntimeError("a schedule needs bind(task) first (its clock is the task's decision period)")
        times = decisions * self.decision_period_s
        return np.searchsorted(self.segment_starts_s, times + 1e-9, side="right") - 1

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's protocol: actions (K, A) for observations (K, D), (A,) for (D,), or a PettingZoo
        dict; ``episode_start`` (K,) restarts the clock of the rows it marks."""
        if isinstance(observation, dict):
            return predict_agents(self.predict, observation, state, episode_start)
        obs = np.asarray(observation)
        single = obs.ndim == 1
        rows = 1 if single else obs.shape[0]
        if self._decisions is None or self._decisions.shape[0] != rows:
            self._decisions = np.zeros(rows, dtype=np.int64)
        if episode_start is not None:
            self._decisions[np.asarray(episode_start, dtype=bool).reshape(-1)[:rows]] = 0
        segment = self.segment(self._decisions)
        self._decisions += 1
        if self.actions.ndim == 2:
            actions = self.actions[segment]
        else:
            p, n = self.actions.shape[0], self.followers
            if rows != p * n:
                raise ValueError(f"a population of {p} policies acts on {p} teams of {n}: {p * n} rows, got {rows}")
            actions = self.actions[np.repeat(np.arange(p), n), segment]
        return (actions[0] if single else actions), state

    def __repr__(self) -> str:
        shape = "x".join(str(s) for s in self.actions.shape)
        return f"HeldActionPolicy(actions {shape}, segments at {self.segment_starts_s.tolist()} s)"


def deterministic_schedule(model, segments: int, action_size: int) -> np.ndarray:
    """An episodic SB3 model's deterministic action on its constant observation (1, 1) of zeros,
    as a (S, A) schedule clipped to [−1, 1]."""
    action, _ = model.predict(np.zeros((1, 1), np.float32), deterministic=True)
    return np.clip(np.asarray(action, dtype=np.float64).reshape(segments, action_size), -1.0, 1.0)


def is_episodic_run(path) -> bool:
    """Whether ``path`` is a run of :mod:`training.episodic` (its ``config.yaml`` says
    ``decision: episode``): the run folder or a model ``.zip`` in it."""
    from .loading import read_run_config

    path = Path(path)
    if not (path.is_dir() or path.suffix == ".zip"):
        return False
    return read_run_config(path if path.is_dir() else path.parent).get("decision") == "episode"


def load_episodic_run(path, action_mode: str = "gains") -> tuple[object, dict, bool]:
    """An episodic run's ``(policy, env_options, team_policy)``: the deterministic action of its
    SB3 model (``model.zip`` of the folder, or the ``.zip`` given) on the constant observation,
    deployed as its ``policy`` (:func:`episodic_policy`: held gains with the run's segments, or
    the linear snap law), and the options it was trained with (its action mode, whatever
    ``action_mode`` asks)."""
    from .loading import SB3_ALGORITHMS, algorithm_of_model, read_run_config

    path = Path(path)
    folder = path if path.is_dir() else path.parent
    config = read_run_config(folder)
    model_path = folder / "model.zip" if path.is_dir() else path
    if not model_path.is_file():
        raise FileNotFoundError(f"no model at {model_path}")
    algo = algorithm_of_model(model_path)
    if algo not in SB3_ALGORITHMS:
        raise ValueError(f"{model_path}: an episodic run holds a PPO or SAC model, got {algo!r}")
    import stable_baselines3

    model = getattr(stable_baselines3, algo.upper()).load(model_path, device="cpu")
    starts = tuple(float(t) for t in config.get("segment_starts_s") or (0.0,))
    size, remainder = divmod(model.action_space.shape[0], len(starts))
    if remainder or model.observation_space.shape != (1,):
        raise ValueError(
            f"{model_path} does not fit its config.yaml: actions {model.action_space.shape} for {len(starts)} "
            f"segments, observations {model.observation_space.shape} (an episodic model sees (1,))"
        )
    kind = config.get("policy", "gains")
    if kind not in EPISODIC_POLICIES:
        raise ValueError(f"{folder / 'config.yaml'}: policy must be one of {list(EPISODIC_POLICIES)}, got {kind!r}")
    schedule = deterministic_schedule(model, len(starts), size)
    options = dict(config.get("env_kwargs") or {"action_mode": "gains"})
    policy = episodic_policy(kind, schedule.reshape(-1), starts)
    safety = config.get("safety_filter")
    if safety is not None:  # trained through a safety filter: deployed through it (:mod:`baselines.safety`)
        from .safety import FILTERS

        if safety not in FILTERS:
            raise ValueError(f"{folder / 'config.yaml'}: safety_filter must be one of {sorted(FILTERS)}: {safety!r}")
        policy = FILTERS[safety](policy)
        options["obstacle_block"] = None  # the filter senses the obstacles
    return policy, options, False


#: What one decision per episode can set (:mod:`training.episodic`, ``--policy``): the ``gains``
#: action held by every follower (6 numbers per segment), or θ of the snap-mode
#: :class:`~baselines.linear.LinearSnapPolicy` (8 numbers, one segment), learned from θ = 0 or
#: from a random stable θ, or θ of its integral twin :class:`~baselines.linear.LinearIntegralPolicy`
#: (9 numbers per segment).
EPISODIC_POLICIES = {"gains": 6, "linear-snap": 8, "linear-integral": 9}
#: The episodic policies that are linear laws in the snap mode (one segment, θ = c ⊙ a).
LINEAR_POLICIES = ("linear-snap", "linear-integral")


def episodic_policy(kind: str, actions, segment_starts_s=(0.0,), followers: int | None = None):
    """The policy that decision ``actions`` (…, S × size) of ``kind`` (:data:`EPISODIC_POLICIES`)
    deploys: one (rows (S × size,)) or a population (P, S × size) acting on P teams of ``followers``."""
    if kind not in EPISODIC_POLICIES:
        raise ValueError(f"policy must be one of {list(EPISODIC_POLICIES)}, got {kind!r}")
    actions = np.asarray(actions, dtype=np.float64)
    segments = len(segment_starts_s)
    if kind == "linear-snap":
        from .linear import LinearSnapPolicy

        if segments != 1:
            raise ValueError("the linear-snap policy has one segment (no schedule)")
        return LinearSnapPolicy.from_actions(actions, followers if actions.ndim == 2 else None)
    if kind == "linear-integral":
        from .linear import LinearIntegralPolicy

        population = actions.ndim == 2
        table = actions.reshape(*actions.shape[:-1], segments, EPISODIC_POLICIES[kind])
        table = table if segments > 1 else table[..., 0, :]
        return LinearIntegralPolicy.from_actions(table, followers if population else None, segment_starts_s)
    schedule = actions.reshape(*actions.shape[:-1], segments, EPISODIC_POLICIES[kind])
    return HeldActionPolicy(schedule, segment_starts_s, followers if schedule.ndim == 3 else None)


def paper_action(kind: str) -> np.ndarray:
    """The decision of ``kind`` that flies the paper's ``feedforward`` law exactly: a = 0 in the
    gains mode, θ = :data:`~baselines.linear.PAPER_THETA` for ``linear-snap`` and
    :data:`~baselines.linear.PAPER_INTEGRAL_THETA` (θ₀ = 0) for ``linear-integral``."""
    if kind == "linear-snap":
        from .linear import PAPER_THETA, THETA_BOUNDS

        return PAPER_THETA / THETA_BOUNDS
    if kind == "linear-integral":
        from .linear import INTEGRAL_THETA_BOUNDS, PAPER_INTEGRAL_THETA

        return PAPER_INTEGRAL_THETA / INTEGRAL_THETA_BOUNDS
    return np.zeros(EPISODIC_POLICIES[kind])
