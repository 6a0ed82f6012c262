algo: ppo
decision: episode
policy: linear-snap
init: tuned
env_id: quadform/FormationObstacles-v0
safety_filter: cbf
env_kwargs:
  action_mode: snap
task_options:
  obstacles: mixed
segment_starts_s:
- 0.0
num_teams: 64
num_followers: 6
episodes: 200000
max_minutes: 8.0
seed: 0
hyperparams:
  batch_size: 64
  learning_rate: 0.003
  n_steps: 1
  n_epochs: 10
  gamma: 0.0
  gae_lambda: 1.0
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
      pi: []
      vf: []
    log_std_init: -1.5
command: 'python -m training.episodic --policy linear-snap --init tuned --world obstacles
  --seed 0 --max-minutes 8 --no-progress --run-dir training/results/ppo_episodic_obstacles_tuned_s0
  --set ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'': [], ''"''"''vf''"''"'':
  []}, ''"''"''log_std_init''"''"'': -1.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-060204
finished:
  wall_seconds: 485.2
  timesteps_done: 108683148
  episodes_done: 20992
  stopped_by_budget: true
  final_action:
  - - 0.2799350917339325
    - 0.5266583561897278
    - 0.4716431200504303
    - 0.5829047560691833
    - 0.69092857837677
    - 0.5214303731918335
    - 0.9101796746253967
    - 0.8552756905555725
