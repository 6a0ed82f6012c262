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
seed: 501
hyperparams:
  learning_rate: 0.00375619614449984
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
    log_std_init: -1.0
command: 'python -m training.episodic --algo sac --seed 501 --run-dir training/results/sac_episodic_gains_search/trials/t001
  --no-progress --max-minutes 4.0 --num-teams 32 --set learning_rate=0.00375619614449984
  batch_size=64 gradient_steps=2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -1.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-135116
finished:
  wall_seconds: 241.0
  timesteps_done: 77990400
  episodes_done: 21664
  stopped_by_budget: true
  final_action:
  - - 0.9213134050369263
    - 0.7773559093475342
    - -0.4183903932571411
    - -0.7810773253440857
    - 0.20584678649902344
    - -0.0694955587387085
