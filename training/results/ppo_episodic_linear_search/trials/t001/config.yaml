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
num_teams: 32
num_followers: 6
episodes: 200000
max_minutes: 4.0
seed: 501
hyperparams:
  batch_size: 32
  learning_rate: 0.00375619614449984
  n_steps: 1
  n_epochs: 5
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
  501 --run-dir training/results/ppo_episodic_linear_search/trials/t001 --no-progress
  --max-minutes 4.0 --num-teams 32 --set learning_rate=0.00375619614449984 n_epochs=5
  clip_range=0.2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'': [],
  ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -1.5}'''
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
  wall_seconds: 242.2
  timesteps_done: 41872314
  episodes_done: 11712
  stopped_by_budget: true
  final_action:
  - - 0.4465809762477875
    - 1.0
    - 0.8754695653915405
    - 0.9520463943481445
    - 1.0
    - 0.3621827960014343
    - 0.9558085203170776
    - 0.7559542655944824
