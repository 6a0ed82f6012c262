algo: ppo
env_id: quadform/Formation-v0
env_kwargs:
  link_ages: false
policy_sharing: follower
num_teams: 8
num_followers: 6
timesteps: 30000000
max_minutes: 12.0
seed: 2
hyperparams:
  policy: MlpPolicy
  num_teams: 8
  normalize: true
  n_timesteps: 3.0e7
  n_steps: 256
  batch_size: 1536
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 128
    - 128
    activation_fn: tanh
    log_std_init: -1.0
eval:
  suite: validation
  freq: 1000000000
command: python -m training.train --algo ppo --env quadform/Formation-v0 --seed 2
  --max-minutes 12 --timesteps 30000000 --eval-freq 1000000000 --run-dir training/results/ppo_snap_s2
  --no-progress
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261217-020643
finished:
  wall_seconds: 725.2
  timesteps_done: 4013424
  stopped_by_budget: true
  timesteps_per_second: 5534.5
