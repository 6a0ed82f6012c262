algo: sac
decision: episode
policy: gains
init: zero
env_id: quadform/FormationGains-v0
world: free
safety_filter: null
reward: log
env_kwargs:
  action_mode: gains
  gain_box: learning
task_options:
  leader_reference: random
segment_starts_s:
- 0.0
num_teams: 128
num_followers: 6
episodes: 200000
max_minutes: 4.0
seed: 503
hyperparams:
  learning_rate: 0.0005805342265678583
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
    log_std_init: -0.5
command: 'python -m training.episodic --algo sac --seed 503 --run-dir training/results/sac_episodic_gains_search/trials/t003
  --no-progress --max-minutes 4.0 --num-teams 128 --set learning_rate=0.0005805342265678583
  batch_size=64 gradient_steps=2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -0.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-135519
finished:
  wall_seconds: 240.6
  timesteps_done: 153446400
  episodes_done: 42624
  stopped_by_budget: true
  final_action:
  - - 0.5447392463684082
    - -0.3809027671813965
    - -0.003130197525024414
    - 0.4544656276702881
    - -0.010077714920043945
    - 0.007637739181518555
