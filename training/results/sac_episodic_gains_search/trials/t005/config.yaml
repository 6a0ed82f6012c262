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
num_teams: 32
num_followers: 6
episodes: 200000
max_minutes: 4.0
seed: 505
hyperparams:
  learning_rate: 0.027897005213455693
  buffer_size: 20000
  learning_starts: 128
  batch_size: 128
  gamma: 0.0
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch:
      pi: []
      qf:
      - 64
      - 64
    log_std_init: -1.5
command: 'python -m training.episodic --algo sac --seed 505 --run-dir training/results/sac_episodic_gains_search/trials/t005
  --no-progress --max-minutes 4.0 --num-teams 32 --set learning_rate=0.027897005213455693
  batch_size=128 gradient_steps=1 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -1.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-135920
finished:
  wall_seconds: 240.4
  timesteps_done: 79488000
  episodes_done: 22080
  stopped_by_budget: true
  final_action:
  - - 0.9949617385864258
    - 0.9217722415924072
    - -0.014176249504089355
    - -0.6993358135223389
    - 0.8178348541259766
    - -0.04437965154647827
