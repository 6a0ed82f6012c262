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
seed: 504
hyperparams:
  batch_size: 64
  learning_rate: 0.0012876444020764692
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
  tuned --segments 3 --reward ratio --seed 504 --run-dir training/results/ppo_episodic_integral_search/trials/t004
  --no-progress --max-minutes 4.0 --num-teams 64 --set learning_rate=0.0012876444020764692
  n_epochs=10 clip_range=0.2 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''vf''"''"'': []}, ''"''"''log_std_init''"''"'': -3.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-111914
finished:
  wall_seconds: 243.7
  timesteps_done: 37750050
  episodes_done: 11200
  stopped_by_budget: true
  final_action:
  - - 0.45694664120674133
    - -0.044247664511203766
    - 0.16933666169643402
    - 0.24712638556957245
    - 0.31589964032173157
    - 0.4458971619606018
    - 0.5414972901344299
    - 0.9190587997436523
    - 0.9679983854293823
  - - 0.47070831060409546
    - 0.09998626261949539
    - 0.24629046022891998
    - 0.21905842423439026
    - 0.5028184652328491
    - 0.5576809644699097
    - 0.4635053277015686
    - 0.9919912219047546
    - 0.8798748254776001
