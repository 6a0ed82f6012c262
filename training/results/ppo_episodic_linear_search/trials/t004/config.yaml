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
seed: 504
hyperparams:
  batch_size: 64
  learning_rate: 0.0012876444020764692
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
  504 --run-dir training/results/ppo_episodic_linear_search/trials/t004 --no-progress
  --max-minutes 4.0 --num-teams 64 --set learning_rate=0.0012876444020764692 n_epochs=10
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
started: 20261224-110649
finished:
  wall_seconds: 241.3
  timesteps_done: 77142798
  episodes_done: 22208
  stopped_by_budget: true
  final_action:
  - - 0.43368372321128845
    - 1.0
    - 0.8375219106674194
    - 0.8254876136779785
    - 1.0
    - 0.25529175996780396
    - 0.9316380620002747
    - 0.8280820250511169
