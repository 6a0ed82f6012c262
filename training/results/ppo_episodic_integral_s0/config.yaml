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
seed: 0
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
  tuned --segments 3 --seed 0 --max-minutes 25 --run-dir training/results/ppo_episodic_integral_s0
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
  timesteps_done: 128606430
  episodes_done: 38976
  stopped_by_budget: true
  final_action:
  - - 0.43033525347709656
    - -0.015077626332640648
    - 0.32988741993904114
    - 0.4359404444694519
    - 0.4301985204219818
    - 0.6760267019271851
    - 0.4826939105987549
    - 0.9298152923583984
    - 0.7479974031448364
  - - 0.48394975066185
    - 0.15561307966709137
    - 0.20031853020191193
    - 0.2407604604959488
    - 0.341351181268692
    - 0.5032203197479248
    - 0.4683622717857361
    - 0.822985053062439
    - 0.6903641819953918
