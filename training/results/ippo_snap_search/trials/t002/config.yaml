algo: ippo
backend: benchmarl
env_id: quadform/Formation-v0
env_kwargs:
  link_ages: false
policy_sharing: follower
num_teams: 8
num_followers: 6
max_minutes: 4.0
seed: 502
hyperparams:
  experiment:
    on_policy_n_envs_per_worker: 8
    on_policy_collected_frames_per_batch: 2048
    on_policy_minibatch_size: 256
    on_policy_n_minibatch_iters: 24
    lr: 0.00039656750817710094
    gamma: 0.995
    clip_grad_val: 0.5
    max_n_frames: 1000000000
  algorithm:
    lmbda: 0.99
    clip_epsilon: 0.2
    scale_mapping: biased_softplus_0.14
  model:
    num_cells:
    - 128
    - 128
eval:
  suite: validation
  every_iterations: 10
command: python -m training.marl --algo ippo --env quadform/Formation-v0 --seed 502
  --run-dir training/results/ippo_snap_search/trials/t002 --no-progress --max-minutes
  4.0 --env-kwargs --set experiment.lr=0.00039656750817710094 experiment.gamma=0.995
  experiment.on_policy_n_minibatch_iters=24 algorithm.lmbda=0.99 algorithm.clip_epsilon=0.2
  'model.num_cells=[128, 128]' 'algorithm.scale_mapping='"'"'biased_softplus_0.14'"'"''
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
started: 20261224-164917
finished:
  wall_seconds: 241.2
  timesteps_done: 528384
  iterations: 43
  stopped_by_budget: true
