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
seed: 501
hyperparams:
  learning_rate: 0.00375619614449984
  buffer_size: 20000
  learning_starts: 128
  batch_size: 64
  gamma: 0.0
  train_freq: 1
  gradient_steps: 2
  policy_kwargs:
    net_arch:
      pi: []
      qf:
      - 64
      - 64
    log_std_init: -1.5
command: 'python -m training.episodic --algo sac --policy linear-snap --init random-stable
  --seed 501 --run-dir training/results/sac_episodic_linear_search/trials/t001 --no-progress
  --max-minutes 4.0 --num-teams 32 --set learning_rate=0.00375619614449984 batch_size=64
  gradient_steps=2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -1.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-144343
finished:
  wall_seconds: 241.0
  timesteps_done: 28201440
  episodes_done: 10240
  stopped_by_budget: true
  final_action:
  - - 0.3311481475830078
    - 0.45292699337005615
    - 0.4853619337081909
    - 0.8814702033996582
    - 0.864565372467041
    - 0.26795780658721924
    - 0.5988168716430664
    - 0.60875403881073
