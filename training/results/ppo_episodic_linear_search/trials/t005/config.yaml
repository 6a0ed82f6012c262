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
seed: 505
hyperparams:
  batch_size: 64
  learning_rate: 0.026032905762415893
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
    log_std_init: -2.5
command: 'python -m training.episodic --policy linear-snap --init random-stable --seed
  505 --run-dir training/results/ppo_episodic_linear_search/trials/t005 --no-progress
  --max-minutes 4.0 --num-teams 64 --set learning_rate=0.026032905762415893 n_epochs=10
  clip_range=0.2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'': [],
  ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -2.5}'''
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
  wall_seconds: 240.9
  timesteps_done: 76816290
  episodes_done: 21440
  stopped_by_budget: true
  final_action:
  - - 0.490416020154953
    - 1.0
    - 0.6303337216377258
    - 0.5630592703819275
    - 0.6152004599571228
    - 0.47846537828445435
    - 0.8107447624206543
    - 0.8240304589271545
