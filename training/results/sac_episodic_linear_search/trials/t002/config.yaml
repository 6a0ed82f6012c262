algo: sac
decision: episode
policy: linear-snap
init: random-stable
env_id: quadform/Formation-v0
world: free
safety_filter: null
reward: log
env_kwargs:
  action_mode: snap
task_options:
  leader_reference: random
segment_starts_s:
- 0.0
num_teams: 32
num_followers: 6
episodes: 200000
max_minutes: 4.0
seed: 502
hyperparams:
  learning_rate: 0.0212968087722177
  buffer_size: 20000
  learning_starts: 128
  batch_size: 128
  gamma: 0.0
  train_freq: 1
  gradient_steps: 4
  policy_kwargs:
    net_arch:
      pi: []
      qf:
      - 64
      - 64
    log_std_init: -2.5
command: 'python -m training.episodic --algo sac --policy linear-snap --init random-stable
  --seed 502 --run-dir training/results/sac_episodic_linear_search/trials/t002 --no-progress
  --max-minutes 4.0 --num-teams 32 --set learning_rate=0.0212968087722177 batch_size=128
  gradient_steps=4 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -2.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-144745
finished:
  wall_seconds: 240.8
  timesteps_done: 14825190
  episodes_done: 35520
  stopped_by_budget: true
  final_action:
  - - 0.8588047027587891
    - 0.9704971313476562
    - -0.1486729383468628
    - -0.8239105939865112
    - -0.9316051006317139
    - 0.46506810188293457
    - -0.7112244367599487
    - 0.46719396114349365
