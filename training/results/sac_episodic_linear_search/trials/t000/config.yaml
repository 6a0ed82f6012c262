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
seed: 500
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
    log_std_init: -1.5
command: 'python -m training.episodic --algo sac --policy linear-snap --init random-stable
  --seed 500 --run-dir training/results/sac_episodic_linear_search/trials/t000 --no-progress
  --max-minutes 4.0 --num-teams 32 --set learning_rate=0.0212968087722177 batch_size=128
  gradient_steps=4 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -1.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-143937
finished:
  wall_seconds: 241.2
  timesteps_done: 15086754
  episodes_done: 33632
  stopped_by_budget: true
  final_action:
  - - 0.6621490716934204
    - 0.7602914571762085
    - 0.23012185096740723
    - -0.5116767883300781
    - -0.7920185923576355
    - -0.14511245489120483
    - 0.08532965183258057
    - 0.5056748390197754
