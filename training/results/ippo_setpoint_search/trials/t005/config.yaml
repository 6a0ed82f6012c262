algo: ippo
backend: benchmarl
env_id: quadform/FormationSetpoint-v0
env_kwargs:
  action_mode: setpoint
  leader_reference: random
  link_ages: false
policy_sharing: follower
num_teams: 8
num_followers: 6
max_minutes: 4.0
seed: 505
hyperparams:
  experiment:
    on_policy_n_envs_per_worker: 8
    on_policy_collected_frames_per_batch: 16384
    on_policy_minibatch_size: 2048
    on_policy_n_minibatch_iters: 24
    lr: 1.9106229856919586e-05
    gamma: 0.99
    clip_grad_val: 0.5
    max_n_frames: 1000000000
  algorithm:
    lmbda: 1.0
    clip_epsilon: 0.05
    scale_mapping: biased_softplus_0.1
  model:
    num_cells:
    - 128
    - 128
eval:
  suite: validation
  every_iterations: 10
command: python -m training.marl --algo ippo --env quadform/FormationSetpoint-v0 --seed
  505 --run-dir training/results/ippo_setpoint_search/trials/t005 --no-progress --max-minutes
  4.0 --env-kwargs --set experiment.lr=1.9106229856919586e-05 experiment.gamma=0.99
  experiment.on_policy_n_minibatch_iters=24 algorithm.lmbda=1.0 algorithm.clip_epsilon=0.05
  'model.num_cells=[128, 128]' 'algorithm.scale_mapping='"'"'biased_softplus_0.1'"'"''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
  benchmarl: 1.5.2
  torchrl: 0.11.1
started: 20261224-174304
finished:
  wall_seconds: 249.3
  timesteps_done: 688128
  iterations: 7
  stopped_by_budget: true
