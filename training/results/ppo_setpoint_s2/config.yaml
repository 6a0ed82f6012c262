algo: ppo
env_id: quadform/FormationSetpoint-v0
env_kwargs:
  action_mode: setpoint
  leader_reference: random
  link_ages: false
policy_sharing: follower
num_teams: 8
num_followers: 6
timesteps: 30000000
max_minutes: 25.0
seed: 2
hyperparams:
  policy: MlpPolicy
  num_teams: 8
  normalize: true
  zero_init_actions: true
  team_reward: true
  n_timesteps: 3.0e7
  n_steps: 2048
  batch_size: 16384
  n_epochs: 3
  learning_rate: 0.0001
  gamma: 0.995
  gae_lambda: 1.0
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 32
    - 32
    activation_fn: tanh
    log_std_init: -2.3
eval:
  suite: quick
  freq: 5000000
command: python -m training.train --env quadform/FormationSetpoint-v0 --seed 2 --max-minutes
  25 --timesteps 30000000 --eval-freq 5000000 --eval-suite quick --run-dir training/results/ppo_setpoint_s2
  --no-progress
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261216-134518
finished:
  wall_seconds: 1511.4
  timesteps_done: 10242384
  stopped_by_budget: true
  timesteps_per_second: 6776.9
