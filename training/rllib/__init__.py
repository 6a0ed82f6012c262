"""Training on Ray RLlib (new API stack) with one RLModule shared by every follower.

Needs the ``[rllib]`` extra (``pip install -e ".[rllib]"``). Modules:

- :mod:`~training.rllib.envs`: the registered PettingZoo route and :class:`BatchedTeams`;
- :mod:`~training.rllib.env_runner`: :class:`FormationEnvRunner`, batched sampling of B teams;
- :mod:`~training.rllib.normalizer`: observation normalisation shared by all followers;
- :mod:`~training.rllib.module`: the PPO RLModule with the SB3 path's initialisation options;
- :mod:`~training.rllib.config`: the ``PPOConfig`` of a run;
- :mod:`~training.rllib.train`: ``quadform train --backend rllib``;
- :mod:`~training.rllib.policy`: :class:`RLlibPolicy`, a checkpoint behind ``predict()``;
- :mod:`~training.rllib.bench_sampling`: env steps per second of the two sampling routes.

Importing this package imports nothing of Ray; the modules above do.
"""
