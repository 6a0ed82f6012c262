algo: ppo
backend: rllib
env_id: quadform/FormationGains-v0
env_kwargs:
  action_mode: gains
  leader_reference: random
  gain_box: learning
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
seed: 502
resumed_from: null
hyperparams:
  n_timesteps: 3.0e7
  sampler: batched
  num_env_runners: 1
  envs_per_runner: 32
  num_learners: 0
  normalize: true
  train_batch_size: 24576
  minibatch_size: 6144
  num_epochs: 5
  lr: 0.0003639639356786391
  gamma: 0.999
  lambda: 1.0
  clip_param: 0.05
  vf_clip_param: .inf
  vf_loss_coeff: 0.5
  entropy_coeff: 0.0
  grad_clip: 0.5
  use_kl_loss: false
  model:
    fcnet_hiddens:
    - 32
    - 32
    fcnet_activation: tanh
    vf_share_layers: false
    free_log_std: true
    zero_init_actions: true
    log_std_init: -1.5
eval:
  suite: validation
  freq: 1000000000000
command: 'python -m training.train --backend rllib --env quadform/FormationGains-v0
  --threads 1 --seed 502 --run-dir training/results/rllib_ppo_gains_search/trials/t002
  --no-progress --max-minutes 4.0 --timesteps 1000000000000 --eval-freq 1000000000000
  --checkpoint-freq 1000000000000 --set lr=0.0003639639356786391 train_batch_size=24576
  minibatch_size=6144 num_epochs=5 gamma=0.999 lambda=1.0 clip_param=0.05 ''model={''"''"''fcnet_hiddens''"''"'':
  [32, 32], ''"''"''fcnet_activation''"''"'': ''"''"''tanh''"''"'', ''"''"''vf_share_layers''"''"'':
  False, ''"''"''free_log_std''"''"'': True, ''"''"''zero_init_actions''"''"'': True,
  ''"''"''log_std_init''"''"'': -1.5}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.2.2
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
  ray: 2.61.0
started: 20261224-161108
finished:
  wall_seconds: 240.2
  timesteps_done: 5554176
  iterations: 226
  stopped_by_budget: true
  timesteps_per_second: 23122.4
