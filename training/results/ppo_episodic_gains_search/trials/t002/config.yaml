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
seed: 502
hyperparams:
  batch_size: 32
  learning_rate: 0.0212968087722177
  n_steps: 1
  n_epochs: 10
  gamma: 0.0
  gae_lambda: 1.0
  clip_range: 0.3
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
      pi: []
      vf: []
    log_std_init: -1.5
command: 'python -m training.episodic --seed 502 --run-dir training/results/ppo_episodic_gains_search/trials/t002
  --no-progress --max-minutes 4.0 --num-teams 32 --set learning_rate=0.0212968087722177
  n_epochs=10 clip_range=0.3 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -1.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-105032
finished:
  wall_seconds: 240.6
  timesteps_done: 52185600
  episodes_done: 14496
  stopped_by_budget: true
  final_action:
  - - 1.0
    - 0.7656700015068054
    - -0.21761643886566162
    - -1.0
    - 0.3468368649482727
    - -0.5167341232299805
