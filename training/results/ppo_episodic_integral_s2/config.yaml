algo: ppo
decision: episode
policy: linear-integral
init: tuned
env_id: quadform/FormationRobust-v0
world: robust
safety_filter: null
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
max_minutes: 25.0
seed: 2
hyperparams:
  batch_size: 64
  learning_rate: 0.003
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
    log_std_init: -3.0
command: 'python -m training.episodic --policy linear-integral --world robust --init
  tuned --segments 3 --seed 2 --max-minutes 25 --run-dir training/results/ppo_episodic_integral_s2
  --no-progress --set ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -3.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-072859
finished:
  wall_seconds: 1508.9
  timesteps_done: 127268442
  episodes_done: 38144
  stopped_by_budget: true
  final_action:
  - - 0.44451984763145447
    - -0.044828712940216064
    - 0.2081298977136612
    - 0.278917521238327
    - 0.4115418791770935
    - 0.5899509191513062
    - 0.5816327929496765
    - 0.8756557703018188
    - 1.0
  - - 0.4850936532020569
    - 0.15056212246418
    - 0.1935989111661911
    - 0.2719648480415344
    - 0.35574349761009216
    - 0.5215842723846436
    - 0.5204750299453735
    - 1.0
    - 0.6025676131248474
