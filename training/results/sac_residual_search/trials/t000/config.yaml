algo: sac
env_id: quadform/FormationRobustResidual-v0
env_kwargs:
  disturbances: robust
  action_mode: residual
  residual_scale: 0.1
  link_ages: true
policy_sharing: follower
num_teams: 4
num_followers: 6
timesteps: 1000000
max_minutes: 4.0
seed: 500
hyperparams:
  policy: MlpPolicy
  num_teams: 4
  normalize: true
  zero_init_actions: true
  n_timesteps: 1.0e6
  learning_rate: 6.737922153052581e-05
  buffer_size: 300000
  batch_size: 512
  learning_starts: 5000
  train_freq: 4
  gradient_steps: 4
  gamma: 0.99
  tau: 0.005
  target_entropy: -8.0
  policy_kwargs:
    net_arch:
    - 256
    - 256
    log_std_init: -4.0
  critic_warmup: 0
eval:
  suite: robust-validation
  freq: 1000000000000
command: 'python -m training.train --algo sac --env quadform/FormationRobustResidual-v0
  --threads 1 --seed 500 --run-dir training/results/sac_residual_search/trials/t000
  --no-progress --max-minutes 4.0 --eval-freq 1000000000000 --checkpoint-freq 1000000000000
  --env-kwargs residual_scale=0.1 --set learning_rate=6.737922153052581e-05 batch_size=512
  train_freq=4 gradient_steps=4 gamma=0.99 tau=0.005 learning_starts=5000 target_entropy=-8.0
  critic_warmup=0 ''policy_kwargs={''"''"''net_arch''"''"'': [256, 256], ''"''"''log_std_init''"''"'':
  -4.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-140325
finished:
  wall_seconds: 248.2
  timesteps_done: 197400
  stopped_by_budget: true
  timesteps_per_second: 795.4
