"""Policies by name or path: the built-in laws, and trained SB3 models with their statistics.

SB3 model files are pickles: load them only from sources you trust.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from quadform_env.task.config import build_task

from .analytic import IntegralPolicy, load_tuned_gains, tuned_gains_path
from .consensus import ConsensusPolicy
from .simple import RandomPolicy, ZeroPolicy
from .suites import policy_options

#: Built-in policies by name: the three consensus laws, the law with integral action, the law with
#: the gains tuned on the ``standard`` (``tuned``) or ``robust`` suite (``tuned:robust``), and two
#: trivial ones.
BUILTIN_POLICIES = (
    "feedforward", "joint", "printed", "integral", "tuned", "tuned:robust", "tuned-integral:robust", "zero", "random",
)  # fmt: skip

#: The analytic baselines ``quadform eval`` compares every policy with (best of them per suite).
ANALYTIC_BASELINES = ("feedforward", "integral", "tuned", "tuned:robust", "tuned-integral:robust")

#: Other saved-policy formats: name → (detects(path) -> bool, load(path, action_mode) ->
#: (policy, env_options, team_policy)). Training back ends register theirs (layers above this
#: one), e.g. RLlib checkpoints via :func:`training.rllib.policy.register`.
POLICY_FORMATS: dict = {}


def register_policy_format(name: str, detects, load) -> None:
    """Let :func:`resolve_policy` load a saved-policy format it does not know itself."""
    POLICY_FORMATS[name] = (detects, load)


def is_rllib_checkpoint(path) -> bool:
    """Whether ``path`` is an RLlib checkpoint or a run folder holding one."""
    path = Path(path)
    return (path / "rllib_checkpoint.json").is_file() or (path / "checkpoint" / "rllib_checkpoint.json").is_file()


class SB3Policy:
    """An SB3 model, with the ``VecNormalize`` whose statistics it was trained with (or None).

    Observations go through SB3's own ``VecNormalize.normalize_obs`` (statistics frozen), then
    the model's deterministic ``predict``.
    """

    def __init__(self, model, normalizer=None) -> None:
        self.model = model
        self.normalizer = normalizer

    @classmethod
    def load(cls, path: str | Path, env_options: dict | None = None) -> SB3Policy:
        """Load ``model.zip`` (or a run folder holding one) and its ``vecnormalize.pkl``
        (``best_vecnormalize.pkl`` beside a ``best_*.zip``); ``env_options`` rebuild the env
        the statistics belong to."""
        path = Path(path)
        folder = path if path.is_dir() else path.parent
        model_path = folder / "model.zip" if path.is_dir() else path
        if not model_path.exists():
            raise FileNotFoundError(f"no SB3 model at {model_path}")
        model = _algorithm_of(folder).load(model_path, device="cpu")
        stats = folder / ("best_vecnormalize.pkl" if model_path.name.startswith("best_") else "vecnormalize.pkl")
        normalizer = None
        if stats.exists():
            from stable_baselines3.common.vec_env import VecNormalize

            normalizer = VecNormalize.load(str(stats), _stats_env(model, env_options or {}))
            normalizer.training = False
            normalizer.norm_reward = False
        return cls(model, normalizer)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float64)
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        return self.model.predict(np.asarray(obs, dtype=np.float32), state, episode_start, deterministic=deterministic)


def _stats_env(model, env_options: dict):
    """A VecEnv with the model's observation space, for ``VecNormalize.load``: the shared-policy
    VecEnv for a follower policy, the team env for a team policy."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from quadform_env.envs.gym_team import FormationTeamEnv
    from quadform_env.envs.sb3 import FormationVecEnv

    options = policy_options(env_options)
    if is_team_policy(model, options):
        return DummyVecEnv([lambda: FormationTeamEnv(**options)])
    return FormationVecEnv(num_teams=1, **options)


def is_team_policy(model, env_options: dict) -> bool:
    """True if ``model`` takes the whole team's observation rather than one follower's."""
    return model.observation_space.shape[0] != build_task(**policy_options(env_options)).layout.size


def _algorithm_of(folder: Path):
    from stable_baselines3 import PPO, SAC

    config = folder / "config.yaml"
    algo = "ppo"
    if config.exists():
        import yaml

        algo = str(yaml.safe_load(config.read_text()).get("algo", "ppo")).lower()
    return {"ppo": PPO, "sac": SAC}[algo]


def tuned_policy(task, suite: str = "standard") -> ConsensusPolicy:
    """The ``feedforward`` law with the gains tuned on ``suite`` (``baselines/tuned/<suite>.json``)."""
    gains = load_tuned_gains(tuned_gains_path(suite))
    policy = ConsensusPolicy.for_task(task, "feedforward")
    policy.gains = gains
    return policy


def resolve_policy(spec: str, action_mode: str = "snap") -> tuple[object, str, dict, bool]:
    """``(policy, name, env_options, team_policy)`` for a policy name (:data:`BUILTIN_POLICIES`)
    or the path of a trained model or run folder (which contributes the options it was
    trained with, from its ``config.yaml``)."""
    task = build_task(action_mode=action_mode)
    builtin: dict[str, Callable[[], object]] = {
        "zero": lambda: ZeroPolicy(task.action_size),
        "random": lambda: RandomPolicy(seed=0, action_size=task.action_size),
    }
    for variant in ("feedforward", "joint", "printed"):
        builtin[variant] = lambda v=variant: ConsensusPolicy.for_task(task, v)
    builtin["integral"] = lambda: IntegralPolicy.for_task(task)
    for name, tuned_on in (("tuned", "standard"), ("tuned:robust", "robust")):
        builtin[name] = lambda s=tuned_on: tuned_policy(task, s)
    builtin["tuned-integral:robust"] = lambda: IntegralPolicy.for_task(
        task, load_tuned_gains(tuned_gains_path("robust", "integral"))
    )
    if spec in builtin:
        return builtin[spec](), spec, {"action_mode": action_mode}, False
    path = Path(spec)
    if not path.exists():
        raise ValueError(f"unknown policy {spec!r}: not one of {sorted(builtin)} and no such file or folder")
    for detects, load in POLICY_FORMATS.values():
        if detects(path):
            policy, options, team = load(path, action_mode)
            return policy, str(path), options, team
    if is_rllib_checkpoint(path):
        raise ValueError(
            f"{path} is an RLlib checkpoint: register its loader first (training.rllib.policy.register(); "
            "needs the [rllib] extra)"
        )
    folder = path if path.is_dir() else path.parent
    options = {"action_mode": action_mode}
    config = folder / "config.yaml"
    if config.exists():
        import yaml

        options |= policy_options(yaml.safe_load(config.read_text()).get("env_kwargs", {}))
    policy = SB3Policy.load(path, options)
    return policy, str(path), options, is_team_policy(policy.model, options)
