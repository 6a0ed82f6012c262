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
max_minutes: 4.0
seed: 501
hyperparams:
  policy: MlpPolicy
  num_teams: 8
  normalize: true
  zero_init_actions: true
  team_reward: false
  n_timesteps: 3.0e7
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  learning_rate: 0.00012520653814999459
  gamma: 0.99
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 64
    - 64
    activation_fn: tanh
    log_std_init: -3.0
  critic_warmup: 0
eval:
  suite: validation
  freq: 1000000000000
command: 'python -m training.train --algo ppo --env quadform/FormationSetpoint-v0
  --seed 501 --threads 1 --run-dir training/results/ppo_setpoint_search/trials/t001
  --no-progress --max-minutes 4.0 --eval-freq 1000000000000 --checkpoint-freq 1000000000000
  --set learning_rate=0.00012520653814999459 n_steps=256 n_epochs=5 gamma=0.99 gae_lambda=0.9
  clip_range=0.2 team_reward=False critic_warmup=0 ''policy_kwargs={''"''"''net_arch''"''"'':
  [64, 64], ''"''"''activation_fn''"''"'': ''"''"''tanh''"''"'', ''"''"''log_std_init''"''"'':
  -3.0}'' batch_size=2048'
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-102135
finished:
  wall_seconds: 242.7
  timesteps_done: 3416112
  stopped_by_budget: true
  timesteps_per_second: 14078.0
