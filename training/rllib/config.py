"""The RLlib PPO configuration of a run: new API stack, one RLModule shared by every follower.

:func:`build_config` turns a hyperparameter entry (``training/hyperparams/rllib_ppo.yml``,
keyed by env id, like the SB3 files) and the run's options into a ``PPOConfig``:

- ``multi_agent(policies={"shared"}, policy_mapping_fn=every follower → "shared")``: one
  :class:`~training.rllib.module.FormationPPOModule` trained on all followers' transitions;
- steps counted as agent steps (follower transitions), as ``timesteps`` in the SB3 path;
- sampling by :class:`~training.rllib.env_runner.FormationEnvRunner` (``sampler="batched"``,
  B = ``envs_per_runner`` teams per runner in one array) or RLlib's stock
  ``MultiAgentEnvRunner`` on ``ParallelPettingZooEnv`` (``sampler="pettingzoo"``, B sub-envs);
- observations normalised by :class:`~training.rllib.normalizer.SharedObservationNormalizer`
  if ``normalize``.

Hyperparameter keys: run keys (:data:`RUN_KEYS`), PPO keys (:data:`PPO_KEYS`, passed to
``PPOConfig.training``; ``lambda`` is GAE's λ, ``train_batch_size`` the agent steps per
iteration over all learners) and ``model`` (the RLModule's ``model_config``). Unknown keys raise.
"""

from __future__ import annotations

import math

RUN_KEYS = ("n_timesteps", "num_env_runners", "envs_per_runner", "num_learners", "normalize", "sampler", "model")
PPO_KEYS = (
    "train_batch_size",
    "minibatch_size",
    "num_epochs",
    "lr",
    "gamma",
    "lambda",
    "clip_param",
    "vf_clip_param",
    "vf_loss_coeff",
    "entropy_coeff",
    "grad_clip",
    "use_kl_loss",
    "kl_coeff",
    "kl_target",
    "use_gae",
)
SAMPLERS = ("batched", "pettingzoo")


def check_hyperparams(hyperparams: dict) -> None:
    unknown = sorted(set(hyperparams) - set(RUN_KEYS) - set(PPO_KEYS))
    if unknown:
        raise ValueError(f"unknown RLlib hyperparameter(s) {unknown}; valid keys: {sorted(RUN_KEYS + PPO_KEYS)}")
    sampler = hyperparams.get("sampler", "batched")
    if sampler not in SAMPLERS:
        raise ValueError(f"sampler must be one of {list(SAMPLERS)}, got {sampler!r}")


def build_config(
    env_options: dict,
    hyperparams: dict,
    *,
    num_env_runners: int,
    envs_per_runner: int,
    num_learners: int,
    seed: int | None,
    num_cpus_per_env_runner: float = 1,
):
    """A ``PPOConfig`` (see the module docstring); counts are validated by the caller."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    from .env_runner import FormationEnvRunner
    from .envs import SHARED_MODULE, register_pettingzoo_env, shared_policy_mapping
    from .module import FormationPPOModule
    from .normalizer import SharedObservationNormalizer

    check_hyperparams(hyperparams)
    sampler = hyperparams.get("sampler", "batched")
    normalize = bool(hyperparams.get("normalize", True))
    training = {k: v for k, v in hyperparams.items() if k in PPO_KEYS}
    total_batch = int(training.pop("train_batch_size", 4000))
    if "lambda" in training:
        training["lambda_"] = training.pop("lambda")
    for key in ("vf_clip_param", "grad_clip"):
        if key in training and training[key] is not None:
            training[key] = float(training[key])
    learners = max(1, num_learners)
    module_spec = RLModuleSpec(module_class=FormationPPOModule, model_config=dict(hyperparams.get("model") or {}))
    runner_options = {
        "num_env_runners": num_env_runners,
        "num_envs_per_env_runner": envs_per_runner,
        "num_cpus_per_env_runner": num_cpus_per_env_runner,
        "rollout_fragment_length": max(1, math.ceil(total_batch / (envs_per_runner * num_env_runners))),
        "batch_mode": "truncate_episodes",
    }
    if sampler == "batched":
        runner_options["env_runner_cls"] = FormationEnvRunner
    if normalize:
        runner_options["env_to_module_connector"] = lambda env, spaces=None, device=None: SharedObservationNormalizer()
    return (
        PPOConfig()
        .framework("torch")
        .environment(register_pettingzoo_env(), env_config=dict(env_options), disable_env_checking=True)
        .multi_agent(policies={SHARED_MODULE}, policy_mapping_fn=shared_policy_mapping, count_steps_by="agent_steps")
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={SHARED_MODULE: module_spec}))
        .env_runners(**runner_options)
        .learners(num_learners=num_learners)
        .training(train_batch_size_per_learner=math.ceil(total_batch / learners), **training)
        .debugging(seed=seed)
    )
