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
num_teams: 64
num_followers: 6
episodes: 200000
max_minutes: 4.0
seed: 504
hyperparams:
  learning_rate: 0.0028153322992352653
  buffer_size: 20000
  learning_starts: 128
  batch_size: 64
  gamma: 0.0
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch:
      pi: []
      qf:
      - 64
      - 64
    log_std_init: -0.5
command: 'python -m training.episodic --algo sac --policy linear-snap --init random-stable
  --seed 504 --run-dir training/results/sac_episodic_linear_search/trials/t004 --no-progress
  --max-minutes 4.0 --num-teams 64 --set learning_rate=0.0028153322992352653 batch_size=64
  gradient_steps=1 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -0.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-145549
finished:
  wall_seconds: 241.4
  timesteps_done: 23292570
  episodes_done: 16704
  stopped_by_budget: true
  final_action:
  - - -0.7234181761741638
    - 0.1628704071044922
    - -0.07887208461761475
    - 0.30384349822998047
    - 0.1194005012512207
    - 0.12615811824798584
    - 0.3050558567047119
    - 0.07338261604309082
