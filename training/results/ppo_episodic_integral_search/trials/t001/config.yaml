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
seed: 501
hyperparams:
  batch_size: 32
  learning_rate: 0.00375619614449984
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
    log_std_init: -3.0
command: 'python -m training.episodic --policy linear-integral --world robust --init
  tuned --segments 3 --reward ratio --seed 501 --run-dir training/results/ppo_episodic_integral_search/trials/t001
  --no-progress --max-minutes 4.0 --num-teams 32 --set learning_rate=0.00375619614449984
  n_epochs=5 clip_range=0.2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -3.0}'''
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
  wall_seconds: 246.2
  timesteps_done: 21664332
  episodes_done: 6464
  stopped_by_budget: true
  final_action:
  - - 0.386930912733078
    - 0.019762570038437843
    - 0.18791569769382477
    - 0.17741861939430237
    - 0.4902573227882385
    - 0.5524492859840393
    - 0.5073732137680054
    - 0.9067193865776062
    - 0.9261353611946106
  - - 0.4534900188446045
    - 0.07499872893095016
    - 0.21536043286323547
    - 0.21416988968849182
    - 0.4730398654937744
    - 0.5134009718894958
    - 0.4390026330947876
    - 0.915006160736084
    - 0.77497798204422
