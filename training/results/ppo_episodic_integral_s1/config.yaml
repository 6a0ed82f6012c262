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
  tuned --segments 3 --seed 1 --max-minutes 25 --run-dir training/results/ppo_episodic_integral_s1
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
  wall_seconds: 1509.3
  timesteps_done: 128510190
  episodes_done: 38912
  stopped_by_budget: true
  final_action:
  - - 0.4268754720687866
    - -0.0020089999306946993
    - 0.26636841893196106
    - 0.30568698048591614
    - 0.5454374551773071
    - 0.5265364646911621
    - 0.3741307854652405
    - 0.9571402072906494
    - 0.9124792814254761
  - - 0.49277353286743164
    - 0.18634918332099915
    - 0.23716802895069122
    - 0.26086291670799255
    - 0.3825642764568329
    - 0.5447986721992493
    - 0.4696615934371948
    - 0.8871678113937378
    - 0.7468550801277161
