algo: ppo
backend: rllib
env_id: quadform/FormationSetpoint-v0
env_kwargs:
  action_mode: setpoint
  leader_reference: random
  link_ages: false
policy_sharing: follower
sampler: batched
num_env_runners: 1
envs_per_runner: 32
num_learners: 0
address: null
env_runner_nodes: 1
num_followers: 6
timesteps: 1000000000000
max_minutes: 4.0
seed: 504
resumed_from: null
hyperparams:
  n_timesteps: 3.0e7
  sampler: batched
  num_env_runners: 1
  envs_per_runner: 32
  num_learners: 0
  normalize: true
  train_batch_size: 98304
  minibatch_size: 12288
  num_epochs: 5
  lr: 1.5116700283505828e-05
  gamma: 0.99
  lambda: 0.95
  clip_param: 0.1
  vf_clip_param: .inf
  vf_loss_coeff: 0.5
  entropy_coeff: 0.0
  grad_clip: 0.5
  use_kl_loss: false
  model:
    fcnet_hiddens:
    - 128
    - 128
    fcnet_activation: tanh
    vf_share_layers: false
    free_log_std: true
    zero_init_actions: true
    log_std_init: -2.3
eval:
  suite: validation
  freq: 1000000000000
command: 'python -m training.train --backend rllib --env quadform/FormationSetpoint-v0
  --threads 1 --seed 504 --run-dir training/results/rllib_ppo_setpoint_search/trials/t004
  --no-progress --max-minutes 4.0 --timesteps 1000000000000 --eval-freq 1000000000000
  --checkpoint-freq 1000000000000 --set lr=1.5116700283505828e-05 train_batch_size=98304
  minibatch_size=12288 num_epochs=5 gamma=0.99 lambda=0.95 clip_param=0.1 ''model={''"''"''fcnet_hiddens''"''"'':
  [128, 128], ''"''"''fcnet_activation''"''"'': ''"''"''tanh''"''"'', ''"''"''vf_share_layers''"''"'':
  False, ''"''"''free_log_std''"''"'': True, ''"''"''zero_init_actions''"''"'': True,
  ''"''"''log_std_init''"''"'': -2.3}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.2.2
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
  ray: 2.61.0
started: 20261224-173724
finished:
  wall_seconds: 243.7
  timesteps_done: 2850816
  iterations: 29
  stopped_by_budget: true
  timesteps_per_second: 11700.0
