algo: ppo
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
    log_std_init: -1.0
command: 'python -m training.episodic --seed 501 --run-dir training/results/ppo_episodic_gains_search/trials/t001
  --no-progress --max-minutes 4.0 --num-teams 32 --set learning_rate=0.00375619614449984
  n_epochs=5 clip_range=0.2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -1.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-104626
finished:
  wall_seconds: 242.0
  timesteps_done: 46540800
  episodes_done: 12928
  stopped_by_budget: true
  final_action:
  - - 1.0
    - 0.7921206951141357
    - -0.27680066227912903
    - -1.0
    - 0.8427507281303406
    - -0.23712502419948578
