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
seed: 505
hyperparams:
  learning_rate: 0.028274381464145525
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
  --seed 505 --run-dir training/results/sac_episodic_linear_search/trials/t005 --no-progress
  --max-minutes 4.0 --num-teams 32 --set learning_rate=0.028274381464145525 batch_size=64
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
started: 20261224-145952
finished:
  wall_seconds: 240.8
  timesteps_done: 36856548
  episodes_done: 11552
  stopped_by_budget: true
  final_action:
  - - 0.422680139541626
    - 0.5872106552124023
    - 0.6680746078491211
    - 0.9649958610534668
    - 0.92952561378479
    - -0.26115405559539795
    - 0.6338319778442383
    - 0.7483148574829102
