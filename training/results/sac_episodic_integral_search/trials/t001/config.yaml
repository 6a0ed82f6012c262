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
    log_std_init: -3.0
command: 'python -m training.episodic --algo sac --policy linear-integral --world
  robust --init tuned --segments 3 --reward ratio --seed 501 --run-dir training/results/sac_episodic_integral_search/trials/t001
  --no-progress --max-minutes 4.0 --num-teams 32 --set learning_rate=0.00375619614449984
  batch_size=64 gradient_steps=2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -3.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-144345
finished:
  wall_seconds: 241.8
  timesteps_done: 10329774
  episodes_done: 11872
  stopped_by_budget: true
  final_action:
  - - 0.5079846382141113
    - 0.1321943998336792
    - 0.2814946174621582
    - -0.3293936252593994
    - -0.5338582396507263
    - -0.3719332814216614
    - -0.482316255569458
    - -0.17181432247161865
    - -0.014242827892303467
  - - -0.04433858394622803
    - -0.05859190225601196
    - 0.29762542247772217
    - -0.24542289972305298
    - -0.7231225967407227
    - -0.3041226863861084
    - -0.20345914363861084
    - -0.09572869539260864
    - -0.08687645196914673
