algo: sac
env_id: quadform/FormationSetpoint-v0
env_kwargs:
  action_mode: setpoint
  leader_reference: random
  link_ages: false
policy_sharing: follower
num_teams: 4
num_followers: 6
timesteps: 1000000
max_minutes: 4.0
seed: 502
hyperparams:
  policy: MlpPolicy
  num_teams: 4
  normalize: true
  zero_init_actions: true
  n_timesteps: 1.0e6
  learning_rate: 1.9351140885595265e-05
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  train_freq: 4
  gradient_steps: 4
  gamma: 0.995
  tau: 0.02
  policy_kwargs:
    net_arch:
    - 256
    - 256
    log_std_init: -3.0
  target_entropy: auto
  critic_warmup: 0
eval:
  suite: validation
  freq: 1000000000000
command: 'python -m training.train --algo sac --env quadform/FormationSetpoint-v0
  --threads 1 --seed 502 --run-dir training/results/sac_setpoint_search/trials/t002
  --no-progress --max-minutes 4.0 --eval-freq 1000000000000 --checkpoint-freq 1000000000000
  --set learning_rate=1.9351140885595265e-05 batch_size=256 train_freq=4 gradient_steps=4
  gamma=0.995 tau=0.02 learning_starts=5000 ''target_entropy=''"''"''auto''"''"''''
  critic_warmup=0 ''policy_kwargs={''"''"''net_arch''"''"'': [256, 256], ''"''"''log_std_init''"''"'':
  -3.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-133058
finished:
  wall_seconds: 241.8
  timesteps_done: 297912
  stopped_by_budget: true
  timesteps_per_second: 1232.0
