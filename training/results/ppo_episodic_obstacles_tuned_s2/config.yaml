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
seed: 2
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
  --seed 2 --max-minutes 8 --no-progress --run-dir training/results/ppo_episodic_obstacles_tuned_s2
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
started: 20261224-061828
finished:
  wall_seconds: 486.6
  timesteps_done: 109278558
  episodes_done: 21184
  stopped_by_budget: true
  final_action:
  - - 0.36995789408683777
    - 0.5084209442138672
    - 0.4685230553150177
    - 0.557607889175415
    - 0.7371954321861267
    - 0.3259473145008087
    - 0.5299453735351562
    - 1.0
