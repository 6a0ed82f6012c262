algo: ppo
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
seed: 500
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
command: 'python -m training.episodic --policy linear-snap --init random-stable --seed
  500 --run-dir training/results/ppo_episodic_linear_search/trials/t000 --no-progress
  --max-minutes 4.0 --num-teams 64 --set learning_rate=0.003 n_epochs=10 clip_range=0.2
  ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'': [], ''"''"''vf''"''"'':
  []}, ''"''"''log_std_init''"''"'': -1.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-105840
finished:
  wall_seconds: 242.3
  timesteps_done: 66476538
  episodes_done: 18752
  stopped_by_budget: true
  final_action:
  - - 0.493102490901947
    - 1.0
    - 0.6984362602233887
    - 0.5861480832099915
    - 0.6348705291748047
    - 0.233078733086586
    - 0.8336957097053528
    - 1.0
