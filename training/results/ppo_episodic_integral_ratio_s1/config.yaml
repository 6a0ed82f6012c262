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
max_minutes: 15.0
seed: 1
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
  tuned --segments 3 --reward ratio --seed 1 --max-minutes 15 --run-dir training/results/ppo_episodic_integral_ratio_s1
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
started: 20261224-083937
finished:
  wall_seconds: 908.9
  timesteps_done: 95489058
  episodes_done: 28352
  stopped_by_budget: true
  final_action:
  - - 0.46003109216690063
    - -0.0432363823056221
    - 0.22081832587718964
    - 0.25429069995880127
    - 0.49087369441986084
    - 0.43177109956741333
    - 0.3364551365375519
    - 0.9935041666030884
    - 0.9192596077919006
  - - 0.4759324789047241
    - 0.12585508823394775
    - 0.24778583645820618
    - 0.22703711688518524
    - 0.4073667526245117
    - 0.4859471619129181
    - 0.36994579434394836
    - 0.9422893524169922
    - 0.7130563855171204
