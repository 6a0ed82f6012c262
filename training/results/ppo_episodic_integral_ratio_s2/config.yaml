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
  tuned --segments 3 --reward ratio --seed 2 --max-minutes 15 --run-dir training/results/ppo_episodic_integral_ratio_s2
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
  wall_seconds: 907.7
  timesteps_done: 96344256
  episodes_done: 28544
  stopped_by_budget: true
  final_action:
  - - 0.47280192375183105
    - -0.038612000644207
    - 0.20436209440231323
    - 0.26841631531715393
    - 0.4363975524902344
    - 0.4989934265613556
    - 0.621334433555603
    - 0.8557751178741455
    - 0.7296903729438782
  - - 0.4704435169696808
    - 0.10800140351057053
    - 0.23414981365203857
    - 0.23056358098983765
    - 0.46357420086860657
    - 0.5358451008796692
    - 0.49623844027519226
    - 0.9807820320129395
    - 0.6182860732078552
