# RLlib PPO hyperparameters keyed by env id (quadform train --backend rllib).
# One RLModule ("shared") is trained on every follower's transitions. Counts are agent steps
# (follower transitions), like the SB3 files: train_batch_size is one iteration over all
# env runners, split across learners. model is the RLModule's model_config
# (training.rllib.module.FormationPPOModule: RLlib's default PPO module plus
# zero_init_actions and log_std_init). The values follow ppo.yml where the two libraries
# have the same knob.
quadform/Formation-v0: &formation
  n_timesteps: 3.0e7
  sampler: batched          # batched: FormationEnvRunner; pettingzoo: RLlib's stock runner
  num_env_runners: 1
  envs_per_runner: 32       # teams per env runner, stepped in one call
  num_learners: 0           # 0: the learner runs in the driver process
  normalize: true
  train_batch_size: 12288
  minibatch_size: 1536
  num_epochs: 5
  lr: 3.0e-4
  gamma: 0.99
  lambda: 0.95
  clip_param: 0.2
  vf_clip_param: .inf       # returns reach -100s early on; RLlib's default of 10 would mute the critic
  vf_loss_coeff: 0.5
  entropy_coeff: 0.0
  grad_clip: 0.5
  use_kl_loss: false
  model:
    fcnet_hiddens: [128, 128]
    fcnet_activation: tanh
    vf_share_layers: false
    free_log_std: true
    log_std_init: -1.0

quadform/FormationResidual-v0: &residual
  # Starts exactly at the consensus law (zero-initialised action mean).
  n_timesteps: 3.0e7
  sampler: batched
  num_env_runners: 1
  envs_per_runner: 32
  num_learners: 0
  normalize: true
  train_batch_size: 98304
  minibatch_size: 12288
  num_epochs: 4
  lr: 1.0e-5
  gamma: 0.999
  lambda: 0.99
  clip_param: 0.05
  vf_clip_param: .inf
  vf_loss_coeff: 0.5
  entropy_coeff: 0.0
  grad_clip: 0.5
  use_kl_loss: false
  model:
    fcnet_hiddens: [64, 64]
    fcnet_activation: tanh
    vf_share_layers: false
    free_log_std: true
    zero_init_actions: true
    log_std_init: -3.0

# the robust world's task: the nominal world or one disturbance preset per episode
quadform/FormationRobust-v0: *formation
# Found by the Optuna search (python -m training.search --algo rllib-ppo --recipe-trial,
# training/results/rllib_ppo_residual_search, trial 2 of 6: validation score 1.047 after 4
# minutes, where the FormationResidual-v0 recipe above scored 0.995), with the env option
# residual_scale=0.05 (train with --env-kwargs residual_scale=0.05): a learning rate 25 times
# larger, a shorter horizon (gamma 0.99, lambda 0.95), clip 0.2 and exploration std e^-2 on a
# residual of half the span. The rllib-ppo-residual board entry was trained with the recipe
# before it (residual_scale 0.1). See docs/guide/notes/recipe-searches.md.
quadform/FormationRobustResidual-v0:
  <<: *residual
  lr: 2.497328610406061e-04
  gamma: 0.99
  lambda: 0.95
  clip_param: 0.2
  model:
    fcnet_hiddens: [64, 64]
    fcnet_activation: tanh
    vf_share_layers: false
    free_log_std: true
    zero_init_actions: true
    log_std_init: -2.0
# The law-shaped action modes (gains, setpoint): zero is the law (zero-initialised action
# layer). Their values follow ppo.yml's recipes for the same ids where the two libraries have the
# same knob (RLlib has no team reward): a batch of 98 304 follower transitions (ppo.yml's rollout
# of 8 teams x 2048 steps x 6 followers; here 32 teams x 512 steps), its minibatches, epochs,
# learning rate, discount, GAE lambda, clip, network and initial log std.
quadform/FormationGains-v0: &gains
  <<: *residual
  minibatch_size: 16384     # 6 minibatches
  num_epochs: 3
  lr: 1.0e-4
  gamma: 0.995
  lambda: 1.0
  clip_param: 0.2
  model:
    fcnet_hiddens: [32, 32]
    fcnet_activation: tanh
    vf_share_layers: false
    free_log_std: true
    zero_init_actions: true
    log_std_init: -0.5
quadform/FormationRobustGains-v0: *gains
quadform/FormationSetpoint-v0: &setpoint
  <<: *residual
  minibatch_size: 12288     # 8 minibatches
  num_epochs: 5
  lr: 2.054277828628595e-04
  gamma: 0.99
  lambda: 1.0
  clip_param: 0.1
  model:
    fcnet_hiddens: [128, 128]
    fcnet_activation: tanh
    vf_share_layers: false
    free_log_std: true
    zero_init_actions: true
    log_std_init: -3.0
quadform/FormationRobustSetpoint-v0: *setpoint
