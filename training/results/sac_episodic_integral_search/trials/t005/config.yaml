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
num_teams: 128
num_followers: 6
episodes: 200000
max_minutes: 4.0
seed: 505
hyperparams:
  learning_rate: 0.0003190749849991656
  buffer_size: 20000
  learning_starts: 128
  batch_size: 128
  gamma: 0.0
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch:
      pi: []
      qf:
      - 64
      - 64
    log_std_init: -3.0
command: 'python -m training.episodic --algo sac --policy linear-integral --world
  robust --init tuned --segments 3 --reward ratio --seed 505 --run-dir training/results/sac_episodic_integral_search/trials/t005
  --no-progress --max-minutes 4.0 --num-teams 128 --set learning_rate=0.0003190749849991656
  batch_size=128 gradient_steps=1 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -3.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-145956
finished:
  wall_seconds: 244.0
  timesteps_done: 41974434
  episodes_done: 13440
  stopped_by_budget: true
  final_action:
  - - 0.47472918033599854
    - 0.00894784927368164
    - 0.14510774612426758
    - 0.15058767795562744
    - 0.2850757837295532
    - 0.388228178024292
    - 0.47457754611968994
    - 0.9403214454650879
    - 0.7971501350402832
  - - 0.4748358726501465
    - 0.012714862823486328
    - 0.14365553855895996
    - 0.1497175693511963
    - 0.28377771377563477
    - 0.38819050788879395
    - 0.4747588634490967
    - 0.9403212070465088
    - 0.7971248626708984
