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
  tuned --segments 3 --reward ratio --seed 0 --max-minutes 15 --run-dir training/results/ppo_episodic_integral_ratio_s0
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
  wall_seconds: 908.3
  timesteps_done: 95141448
  episodes_done: 28352
  stopped_by_budget: true
  final_action:
  - - 0.4786197543144226
    - 0.004553725942969322
    - 0.23399752378463745
    - 0.2582572400569916
    - 0.4436300992965698
    - 0.5477014780044556
    - 0.5185624957084656
    - 0.8762896656990051
    - 0.7426354885101318
  - - 0.48162657022476196
    - 0.06162885203957558
    - 0.13984854519367218
    - 0.23941196501255035
    - 0.3667951226234436
    - 0.5023107528686523
    - 0.361569881439209
    - 0.8936470746994019
    - 0.8764770030975342
