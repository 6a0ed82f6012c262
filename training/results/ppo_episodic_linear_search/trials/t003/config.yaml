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
num_teams: 128
num_followers: 6
episodes: 200000
max_minutes: 4.0
seed: 503
hyperparams:
  batch_size: 128
  learning_rate: 0.0005805342265678583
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
    log_std_init: -0.5
command: 'python -m training.episodic --policy linear-snap --init random-stable --seed
  503 --run-dir training/results/ppo_episodic_linear_search/trials/t003 --no-progress
  --max-minutes 4.0 --num-teams 128 --set learning_rate=0.0005805342265678583 n_epochs=5
  clip_range=0.2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'': [],
  ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -0.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-110247
finished:
  wall_seconds: 240.9
  timesteps_done: 30241644
  episodes_done: 20608
  stopped_by_budget: true
  final_action:
  - - 0.2138473093509674
    - 0.4830910563468933
    - 0.1573179066181183
    - 0.2580503821372986
    - 0.5319077372550964
    - 0.03904558718204498
    - 0.10511524230241776
    - -0.23299241065979004
