algo: sac
env_id: quadform/FormationGains-v0
env_kwargs:
  action_mode: gains
  leader_reference: random
  gain_box: learning
  link_ages: false
policy_sharing: follower
num_teams: 4
num_followers: 6
timesteps: 1000000
max_minutes: 4.0
seed: 505
hyperparams:
  policy: MlpPolicy
  num_teams: 4
  normalize: true
  zero_init_actions: true
  n_timesteps: 1.0e6
  learning_rate: 3.673594983145708e-05
  buffer_size: 300000
  batch_size: 1024
  learning_starts: 10000
  train_freq: 4
  gradient_steps: 8
  gamma: 0.99
  tau: 0.005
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
command: 'python -m training.train --algo sac --env quadform/FormationGains-v0 --threads
  1 --seed 505 --run-dir training/results/sac_gains_search/trials/t005 --no-progress
  --max-minutes 4.0 --eval-freq 1000000000000 --checkpoint-freq 1000000000000 --set
  learning_rate=3.673594983145708e-05 batch_size=1024 train_freq=4 gradient_steps=8
  gamma=0.99 tau=0.005 learning_starts=10000 ''target_entropy=''"''"''auto''"''"''''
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
started: 20261224-132246
finished:
  wall_seconds: 242.1
  timesteps_done: 61944
  stopped_by_budget: true
  timesteps_per_second: 255.8
