algo: ppo
decision: episode
env_id: quadform/FormationGains-v0
env_kwargs:
  action_mode: gains
  gain_box: learning
task_options:
  leader_reference: random
segment_starts_s:
- 0.0
- 2.0
- 6.0
num_teams: 64
num_followers: 6
episodes: 200000
max_minutes: 8.0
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
    log_std_init: -0.5
command: python -m training.episodic --seed 0 --segments 2 6 --max-minutes 8 --run-dir
  training/results/ppo_episodic_schedule_s0 --no-progress
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-020103
finished:
  wall_seconds: 482.1
  timesteps_done: 162662400
  episodes_done: 45184
  stopped_by_budget: true
  final_action:
  - - 1.0
    - -0.5566164255142212
    - -1.0
    - -0.8084325790405273
    - 1.0
    - 0.6134137511253357
  - - -0.46695324778556824
    - 0.6527286767959595
    - -0.1224609985947609
    - 0.49767908453941345
    - 0.9624987840652466
    - 0.12649330496788025
  - - 1.0
    - 1.0
    - 0.6760485768318176
    - -0.8366315960884094
    - 0.6756775975227356
    - -0.025916043668985367
