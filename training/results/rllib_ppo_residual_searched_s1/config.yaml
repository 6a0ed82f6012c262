algo: ppo
backend: rllib
env_id: quadform/FormationRobustResidual-v0
env_kwargs:
  disturbances: robust
  action_mode: residual
  residual_scale: 0.05
  link_ages: true
policy_sharing: follower
sampler: batched
num_env_runners: 1
envs_per_runner: 32
num_learners: 0
address: null
env_runner_nodes: 1
num_followers: 6
timesteps: 30000000
max_minutes: 12.0
seed: 1
resumed_from: null
hyperparams:
  n_timesteps: 3.0e7
  sampler: batched
  num_env_runners: 1
  envs_per_runner: 32
  num_learners: 0
  normalize: true
  train_batch_size: 98304
  minibatch_size: 12288
  num_epochs: 4
  lr: 0.0002497328610406061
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
    - 64
    - 64
    fcnet_activation: tanh
    vf_share_layers: false
    free_log_std: true
    zero_init_actions: true
    log_std_init: -2.0
eval:
  suite: robust-validation
  freq: 1000000
command: python -m training.train --backend rllib --env quadform/FormationRobustResidual-v0
  --env-kwargs residual_scale=0.05 --seed 1 --max-minutes 12 --timesteps 30000000
  --eval-freq 1000000 --checkpoint-freq 1000000000 --run-dir training/results/rllib_ppo_residual_searched_s1
  --no-progress
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.2.2
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
  ray: 2.61.0
started: 20261224-122518
finished:
  wall_seconds: 719.2
  timesteps_done: 11993088
  iterations: 122
  stopped_by_budget: true
  timesteps_per_second: 16675.6
