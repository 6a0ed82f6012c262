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
    log_std_init: -4.0
command: 'python -m training.episodic --policy linear-integral --world robust --init
  tuned --segments 3 --reward ratio --seed 502 --run-dir training/results/ppo_episodic_integral_search/trials/t002
  --no-progress --max-minutes 4.0 --num-teams 32 --set learning_rate=0.0212968087722177
  n_epochs=10 clip_range=0.3 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -4.0}'''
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
  wall_seconds: 243.7
  timesteps_done: 21316266
  episodes_done: 6496
  stopped_by_budget: true
  final_action:
  - - 0.44171538949012756
    - 0.008129021152853966
    - 0.17255301773548126
    - 0.2915162742137909
    - 0.40241125226020813
    - 0.33358579874038696
    - 0.3670937716960907
    - 0.8348190188407898
    - 0.5614655017852783
  - - 0.429470032453537
    - 0.023838061839342117
    - 0.10789739340543747
    - 0.13810966908931732
    - 0.3684215843677521
    - 0.40764182806015015
    - 0.21852460503578186
    - 0.9702783823013306
    - 0.908229649066925
