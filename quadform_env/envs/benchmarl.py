"""BenchMARL tasks over the native TorchRL env, so BenchMARL's algorithms (MAPPO, IPPO, MADDPG,
ISAC, …) train on the formation task in a few lines::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    from quadform_env.envs.benchmarl import QuadformTask

    experiment = Experiment(
        task=QuadformTask.FORMATION.get_task(),  # or get_task({"num_followers": 4, "max_cycles": 200})
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=ExperimentConfig.get_from_yaml(),
    )
    experiment.run()

Tasks: ``FORMATION`` (the default training task, snap actions), ``FORMATION_RESIDUAL`` (residual
actions on top of the consensus law) and ``PAPER`` (the paper's scenario, 10 000 cycles). A
task's config holds keyword options of :class:`~quadform_env.envs.torchrl.FormationTorchRLEnv`
(``num_followers``, ``max_cycles``, ``action_mode``, ``infos``, ``state``, …), applied over the
task's preset; unknown ones raise when the env is built. BenchMARL's ``num_envs`` is the number
of teams B, one ``EnvBase`` of batch size B, so BenchMARL counts a *frame* as one team-step (N
follower transitions). The package ships no YAML in BenchMARL's ``conf`` folder, so the hydra
command line (``benchmarl/run.py task=…``) does not list these tasks; use the Python API.
Needs the ``[benchmarl]`` extra; without it the import raises
:class:`~quadform_env.extras.MissingExtra` (an ``ImportError``) that names it.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path

import yaml

from quadform_env.extras import raise_missing

try:
    from benchmarl.environments.common import Task, TaskClass
    from torchrl.data import Composite
    from torchrl.envs import EnvBase
except ModuleNotFoundError as error:  # name the extra, not the first package that is missing
    raise_missing(
        error,
        ("benchmarl", "torch", "tensordict", "torchrl"),
        "quadform_env.envs.benchmarl",
        "pip install 'quadform-env[benchmarl]'",
    )

from .torchrl import GROUP, FormationTorchRLEnv

#: Options each task starts from (a task's config overrides them).
PRESETS = {
    "FORMATION": {},
    "FORMATION_RESIDUAL": {"action_mode": "residual"},
    "PAPER": {"scenario": "paper"},
}


class QuadformTaskClass(TaskClass):
    """How BenchMARL builds and reads a formation task (continuous actions only)."""

    def options(self) -> dict:
        """The env options: the task's preset overridden by its config."""
        return PRESETS[self.name] | copy.deepcopy(dict(self.config))

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None, device) -> Callable[[], EnvBase]:
        if not continuous_actions:
            raise ValueError("the formation task has continuous actions only (snap and yaw acceleration)")
        options = self.options()
        return lambda: FormationTorchRLEnv(num_teams=num_envs, seed=seed, device=device, **options)

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        # environment steps per episode: each holds its actions for action_period control steps
        return -(-int(env.max_cycles) // env.task.action_period)

    def has_render(self, env: EnvBase) -> bool:
        return False

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def observation_spec(self, env: EnvBase) -> Composite:
        spec = env.full_observation_spec_unbatched
        return Composite({GROUP: Composite({"observation": spec[GROUP, "observation"]}, shape=spec[GROUP].shape)})

    def info_spec(self, env: EnvBase) -> Composite | None:
        spec = env.full_observation_spec_unbatched
        if "info" not in spec[GROUP].keys():
            return None
        return Composite({GROUP: Composite({"info": spec[GROUP, "info"]}, shape=spec[GROUP].shape)})

    def state_spec(self, env: EnvBase) -> Composite | None:
        spec = env.full_observation_spec_unbatched
        return Composite({"state": spec["state"]}) if "state" in spec.keys() else None

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    @staticmethod
    def env_name() -> str:
        return "quadform"


class QuadformTask(Task):
    """The formation tasks (see the module docstring)."""

    FORMATION = None
    FORMATION_RESIDUAL = None
    PAPER = None

    @staticmethod
    def associated_class():
        return QuadformTaskClass

    def get_from_yaml(self, path: str | None = None) -> TaskClass:
        """The task with its default config (none: the preset alone), or with the options read
        from the YAML file at ``path`` (a mapping of env options)."""
        if path is None:
            return self.get_task(config={})
        config = yaml.safe_load(Path(path).read_text()) or {}
        if not isinstance(config, dict):
            raise ValueError(f"{path} must hold a mapping of env options, got {type(config).__name__}")
        return self.get_task(config=config)


__all__ = ["PRESETS", "QuadformTask", "QuadformTaskClass"]
