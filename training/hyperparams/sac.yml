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
quadform/FormationRobustResidual-v0: *residual
# the law-shaped action modes (gains, setpoint): zero is the law, so they start from the residual
# settings (zero-initialised action layer); not yet searched
quadform/FormationGains-v0: *residual
quadform/FormationSetpoint-v0: *residual
quadform/FormationRobustGains-v0: *residual
quadform/FormationRobustSetpoint-v0: *residual
