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
seed: 500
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
  tuned --segments 3 --reward ratio --seed 500 --run-dir training/results/ppo_episodic_integral_search/trials/t000
  --no-progress --max-minutes 4.0 --num-teams 64 --set learning_rate=0.003 n_epochs=10
  clip_range=0.2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'': [],
  ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -3.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-111058
finished:
  wall_seconds: 246.1
  timesteps_done: 33992166
  episodes_done: 10112
  stopped_by_budget: true
  final_action:
  - - 0.46047061681747437
    - -0.022685224190354347
    - 0.12244848906993866
    - 0.19117382168769836
    - 0.28463849425315857
    - 0.40718987584114075
    - 0.482974648475647
    - 1.0
    - 0.7594523429870605
  - - 0.45312443375587463
    - 0.0948607549071312
    - 0.24041663110256195
    - 0.220262348651886
    - 0.4129545986652374
    - 0.4804988503456116
    - 0.4055222272872925
    - 0.8516228795051575
    - 0.8193215131759644
