algo: ppo
backend: rllib
env_id: quadform/Formation-v0
env_kwargs: {}
policy_sharing: follower
sampler: batched
num_env_runners: 1
envs_per_runner: 32
num_learners: 0
address: null
env_runner_nodes: 1
num_followers: 6
timesteps: 30000000
max_minutes: 14.0
seed: 0
resumed_from: null
hyperparams:
  n_timesteps: 3.0e7
  sampler: batched
  num_env_runners: 1
  envs_per_runner: 32
  num_learners: 0
  normalize: true
  train_batch_size: 12288
  minibatch_size: 1536
  num_epochs: 5
  lr: 0.0003
  gamma: 0.99
  lambda: 0.95
  clip_param: 0.2
  vf_clip_param: .inf
  vf_loss_coeff: 0.5
  entropy_coeff: 0.0
  grad_clip: 0.5
  use_kl_loss: false
  model:
    fcnet_hiddens:
    - 128
    - 128
    fcnet_activation: tanh
    vf_share_layers: false
    free_log_std: true
    log_std_init: -1.0
eval:
  suite: quick
  freq: 250000
command: quadform train train --backend rllib --env quadform/Formation-v0 --max-minutes
  14 --seed 0 --eval-freq 250000 --run-dir training/results/rllib_ppo
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.2.2
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
  ray: 2.61.0
started: 20261216-071014
finished:
  wall_seconds: 838.7
  timesteps_done: 5038080
  iterations: 410
  stopped_by_budget: true
  timesteps_per_second: 6006.7
