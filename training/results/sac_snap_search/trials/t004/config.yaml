algo: sac
env_id: quadform/Formation-v0
env_kwargs:
  link_ages: false
policy_sharing: follower
num_teams: 4
num_followers: 6
timesteps: 1000000
max_minutes: 4.0
seed: 504
hyperparams:
  policy: MlpPolicy
  num_teams: 4
  normalize: true
  n_timesteps: 1.0e6
  learning_rate: 7.469594505121955e-05
  buffer_size: 300000
  batch_size: 512
  learning_starts: 10000
  train_freq: 4
  gradient_steps: 2
  gamma: 0.99
  tau: 0.02
  policy_kwargs:
    net_arch:
    - 256
    - 256
    log_std_init: -2.0
  target_entropy: -12.0
  critic_warmup: 50000
eval:
  suite: validation
  freq: 1000000000000
command: 'python -m training.train --algo sac --env quadform/Formation-v0 --threads
  1 --seed 504 --run-dir training/results/sac_snap_search/trials/t004 --no-progress
  --max-minutes 4.0 --eval-freq 1000000000000 --checkpoint-freq 1000000000000 --set
  learning_rate=7.469594505121955e-05 batch_size=512 train_freq=4 gradient_steps=2
  gamma=0.99 tau=0.02 learning_starts=10000 target_entropy=-12.0 critic_warmup=50000
  ''policy_kwargs={''"''"''net_arch''"''"'': [256, 256], ''"''"''log_std_init''"''"'':
  -2.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-134711
finished:
  wall_seconds: 240.5
  timesteps_done: 395832
  stopped_by_budget: true
  timesteps_per_second: 1646.1
