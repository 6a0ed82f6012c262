algo: sac
decision: episode
policy: linear-integral
init: tuned
env_id: quadform/FormationRobust-v0
world: robust
safety_filter: null
reward: ratio
env_kwargs:
  action_mode: snap
task_options:
  leader_reference: random
  disturbances: robust
segment_starts_s:
- 0.0
- 3.0
num_teams: 64
num_followers: 6
episodes: 200000
max_minutes: 4.0
seed: 503
hyperparams:
  learning_rate: 0.0027957940913781944
  buffer_size: 20000
  learning_starts: 128
  batch_size: 128
  gamma: 0.0
  train_freq: 1
  gradient_steps: 4
  policy_kwargs:
    net_arch:
      pi: []
      qf:
      - 64
      - 64
    log_std_init: -3.0
command: 'python -m training.episodic --algo sac --policy linear-integral --world
  robust --init tuned --segments 3 --reward ratio --seed 503 --run-dir training/results/sac_episodic_integral_search/trials/t003
  --no-progress --max-minutes 4.0 --num-teams 64 --set learning_rate=0.0027957940913781944
  batch_size=128 gradient_steps=4 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -3.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-145149
finished:
  wall_seconds: 242.0
  timesteps_done: 17675226
  episodes_done: 16512
  stopped_by_budget: true
  final_action:
  - - 0.04148745536804199
    - 0.2794153690338135
    - -0.06090813875198364
    - -0.16267162561416626
    - -0.5510168671607971
    - -0.26309704780578613
    - -0.6872835755348206
    - -0.0535854697227478
    - 0.18949484825134277
  - - -0.2996048927307129
    - 0.11960101127624512
    - 0.02391350269317627
    - -0.13124793767929077
    - -0.402468204498291
    - -0.06081807613372803
    - -0.22297823429107666
    - -0.07838201522827148
    - 0.16540098190307617
