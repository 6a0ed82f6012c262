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
num_teams: 128
num_followers: 6
episodes: 200000
max_minutes: 4.0
seed: 503
hyperparams:
  batch_size: 128
  learning_rate: 0.0005805342265678583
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
    log_std_init: -2.0
command: 'python -m training.episodic --policy linear-integral --world robust --init
  tuned --segments 3 --reward ratio --seed 503 --run-dir training/results/ppo_episodic_integral_search/trials/t003
  --no-progress --max-minutes 4.0 --num-teams 128 --set learning_rate=0.0005805342265678583
  n_epochs=5 clip_range=0.2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -2.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-111507
finished:
  wall_seconds: 246.1
  timesteps_done: 39430134
  episodes_done: 14592
  stopped_by_budget: true
  final_action:
  - - 0.3514585793018341
    - -0.01575702428817749
    - 0.12427109479904175
    - 0.24625377357006073
    - 0.3902598023414612
    - 0.5203673243522644
    - 0.49993813037872314
    - 0.9335851073265076
    - 0.8596113920211792
  - - 0.40093639492988586
    - 0.1019129604101181
    - 0.2587816119194031
    - 0.2586604654788971
    - 0.6510133147239685
    - 0.6583788394927979
    - 0.489190012216568
    - 0.9422792196273804
    - 0.7723664045333862
