# SAC hyperparameters keyed by env id; one policy shared by all followers.
quadform/Formation-v0: &formation
  policy: MlpPolicy
  num_teams: 4
  normalize: true
  n_timesteps: 1.0e6
  learning_rate: 3.0e-4
  buffer_size: 300000
  batch_size: 512
  learning_starts: 10000
  train_freq: 4
  gradient_steps: 4
  gamma: 0.99
  tau: 0.01
  policy_kwargs:
    net_arch: [256, 256]

quadform/FormationResidual-v0: &residual
  policy: MlpPolicy
  num_teams: 4
  normalize: true
  zero_init_actions: true
  n_timesteps: 1.0e6
  learning_rate: 1.0e-4
  buffer_size: 300000
  batch_size: 512
  learning_starts: 10000
  train_freq: 4
  gradient_steps: 4
  gamma: 0.99
  tau: 0.01
  policy_kwargs:
    net_arch: [256, 256]
    log_std_init: -3.0

# the robust world's task: the nominal world or one disturbance preset per episode
quadform/FormationRobust-v0: *formation
# Found by the Optuna search (python -m training.search --algo sac, training/results/sac_search,
# trial 3 of 6: validation score 0.950 after 6 minutes), with the env option residual_scale=0.1
# (train with --env-kwargs residual_scale=0.1). Every trial drifted below the law; this is the
# one that drifted least (slow updates of a large network). See docs/guide/leaderboard.md.
quadform/FormationRobustResidual-v0:
  policy: MlpPolicy
  num_teams: 4
  normalize: true
  zero_init_actions: true
  n_timesteps: 1.0e6
  learning_rate: 6.737922153052581e-05
  buffer_size: 300000
  batch_size: 512
  learning_starts: 5000
  train_freq: 4
  gradient_steps: 4
  gamma: 0.99
  tau: 0.005
  target_entropy: -8.0
  policy_kwargs:
    net_arch: [256, 256]
    log_std_init: -4.0
# The law-shaped action modes (gains, setpoint): zero is the law, so they start from the residual
# settings (zero-initialised action layer). The gains mode's: trial 4 of its Optuna search
# (python -m training.search --algo sac --env quadform/FormationGains-v0 --recipe-trial,
# training/results/sac_gains_search: validation score 0.991 after 4 minutes, the residual
# settings' own trial 0.844); a wider initial exploration (log std -1) than the residual's.
quadform/FormationGains-v0: &gains
  policy: MlpPolicy
  num_teams: 4
  normalize: true
  zero_init_actions: true
  n_timesteps: 1.0e6
  learning_rate: 1.2286646897212585e-04
  buffer_size: 300000
  batch_size: 512
  learning_starts: 10000
  train_freq: 4
  gradient_steps: 4
  gamma: 0.99
  tau: 0.01
  policy_kwargs:
    net_arch: [256, 256]
    log_std_init: -1.0
quadform/FormationRobustGains-v0: *gains
quadform/FormationSetpoint-v0: *residual
quadform/FormationRobustSetpoint-v0: *residual
