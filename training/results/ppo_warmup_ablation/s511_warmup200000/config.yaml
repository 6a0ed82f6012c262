algo: ppo
env_id: quadform/FormationRobustResidual-v0
env_kwargs:
  disturbances: robust
  action_mode: residual
  residual_scale: 0.1
  link_ages: true
policy_sharing: follower
num_teams: 8
num_followers: 6
timesteps: 30000000
max_minutes: 6.0
seed: 511
hyperparams:
  policy: MlpPolicy
  num_teams: 8
  normalize: true
  zero_init_actions: true
  team_reward: true
  critic_warmup: 200000
  n_timesteps: 3.0e7
  n_steps: 512
  batch_size: 6144
  n_epochs: 3
  learning_rate: 8.124107528147297e-05
  gamma: 0.999
  gae_lambda: 0.99
  clip_range: 0.05
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 128
    - 128
    activation_fn: tanh
    log_std_init: -2.0
eval:
  suite: robust-validation
  freq: 1000000000000
command: python -m training.train --algo ppo --env quadform/FormationRobustResidual-v0
  --seed 511 --max-minutes 6 --eval-freq 1000000000000 --checkpoint-freq 1000000000000
  --env-kwargs residual_scale=0.1 --set critic_warmup=200000 --run-dir training/results/ppo_warmup_ablation/s511_warmup200000
  --no-progress
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261217-024036
finished:
  wall_seconds: 389.4
  timesteps_done: 1671216
  stopped_by_budget: true
  timesteps_per_second: 4291.3
