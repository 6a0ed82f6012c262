algo: mappo
backend: benchmarl
env_id: quadform/FormationRobustResidual-v0
env_kwargs:
  disturbances: robust
  action_mode: residual
  residual_scale: 0.1
  link_ages: true
policy_sharing: follower
num_teams: 8
num_followers: 6
max_minutes: 4.0
seed: 500
hyperparams:
  experiment:
    on_policy_n_envs_per_worker: 8
    on_policy_collected_frames_per_batch: 4096
    on_policy_minibatch_size: 1024
    on_policy_n_minibatch_iters: 12
    lr: 8.124107528147297e-05
    gamma: 0.999
    clip_grad_val: 0.5
    max_n_frames: 1000000000
  algorithm:
    lmbda: 0.99
    clip_epsilon: 0.05
  model:
    num_cells:
    - 128
    - 128
    zero_init_actions: 'true'
eval:
  suite: robust-validation
  every_iterations: 10
command: python -m training.marl --algo mappo --env quadform/FormationRobustResidual-v0
  --seed 500 --max-minutes 4 --threads 1 --run-dir training/results/marl_zero_init_pilots/mappo_residual
  --no-progress --set model.zero_init_actions=true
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
started: 20261224-174746
finished:
  wall_seconds: 249.4
  timesteps_done: 1179648
  iterations: 48
  stopped_by_budget: true
