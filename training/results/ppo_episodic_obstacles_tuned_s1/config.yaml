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
seed: 1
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
  --seed 1 --max-minutes 8 --no-progress --run-dir training/results/ppo_episodic_obstacles_tuned_s1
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
started: 20261224-061016
finished:
  wall_seconds: 485.5
  timesteps_done: 115634028
  episodes_done: 22272
  stopped_by_budget: true
  final_action:
  - - 0.31586962938308716
    - 0.6051227450370789
    - 0.5410754084587097
    - 0.6495741605758667
    - 0.8223963379859924
    - 0.13431759178638458
    - 1.0
    - 1.0
