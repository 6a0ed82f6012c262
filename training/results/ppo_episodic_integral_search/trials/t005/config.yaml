algo: ppo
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
    log_std_init: -4.0
command: 'python -m training.episodic --policy linear-integral --world robust --init
  tuned --segments 3 --reward ratio --seed 505 --run-dir training/results/ppo_episodic_integral_search/trials/t005
  --no-progress --max-minutes 4.0 --num-teams 64 --set learning_rate=0.026032905762415893
  n_epochs=10 clip_range=0.2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -4.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-111914
finished:
  wall_seconds: 243.8
  timesteps_done: 36394230
  episodes_done: 11072
  stopped_by_budget: true
  final_action:
  - - 0.3548860251903534
    - 0.015811100602149963
    - 0.11358301341533661
    - -0.003108866745606065
    - 0.44496026635169983
    - 0.300051748752594
    - 0.32938432693481445
    - 0.8006168603897095
    - 0.5335482358932495
  - - 0.46533286571502686
    - 0.055057719349861145
    - 0.21484121680259705
    - 0.22533966600894928
    - 0.47917261719703674
    - 0.515055239200592
    - 0.2252575308084488
    - 1.0
    - 1.0
