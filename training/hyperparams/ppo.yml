# PPO hyperparameters keyed by env id (rl-baselines3-zoo style).
# The policy is shared by every follower: each follower of num_teams teams is one
# sub-environment of quadform_env.envs.sb3.FormationVecEnv.
quadform/Formation-v0: &formation
  policy: MlpPolicy
  num_teams: 8
  normalize: true
  n_timesteps: 3.0e7
  n_steps: 256
  batch_size: 1536
  n_epochs: 5
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: tanh
    log_std_init: -1.0

quadform/FormationResidual-v0: &residual
  # Starts exactly at the consensus law (zero-initialised action layer); small, slow,
  # long-horizon updates because the effect of a snap residual on the slot error is delayed.
  policy: MlpPolicy
  num_teams: 8
  normalize: true
  zero_init_actions: true
  n_timesteps: 3.0e7
  n_steps: 2048
  batch_size: 12288
  n_epochs: 4
  learning_rate: 1.0e-5
  gamma: 0.999
  gae_lambda: 0.99
  clip_range: 0.05
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
    log_std_init: -3.0

# the robust world's task: the nominal world or one disturbance preset per episode
quadform/FormationRobust-v0: *formation
# Found by the Optuna search (python -m training.search --algo ppo, training/results/ppo_search,
# trial 3 of 6: validation score 1.010 after 6 minutes), with the env option residual_scale=0.1
# (train with --env-kwargs residual_scale=0.1). batch_size: 4 minibatches of a rollout of
# 512 steps x 48 followers. See docs/guide/leaderboard.md.
quadform/FormationRobustResidual-v0:
  policy: MlpPolicy
  num_teams: 8
  normalize: true
  zero_init_actions: true
  team_reward: true
  critic_warmup: 200000
  n_timesteps: 3.0e7
  n_steps: 512
  batch_size: 6144
  n_epochs: 3
  learning_rate: 8.124107528147297e-05
  gamma: 0.999
  gae_lambda: 0.99
  clip_range: 0.05
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: tanh
    log_std_init: -2.0
# the law-shaped action modes (gains, setpoint): zero is the law (zero-initialised action
# layer). Chosen in 10-minute pilots, documented in docs/guide/notes/gains-pilots.md: the signal
# of one step's action in the return is weak (correlation <= 0.005 with the return-to-go), so
# exploration is wide (std 0.6: the law tolerates it, scoring 1.18 under such noise), the
# advantage is the Monte-Carlo return (gae_lambda 1: no value bootstrap whose errors the policy
# could chase), batches are large (98 k transitions) and epochs few. Every follower learns
# from its team's mean reward, which is the score's cost.
quadform/FormationGains-v0: &law_shaped
  policy: MlpPolicy
  num_teams: 8
  normalize: true
  zero_init_actions: true
  team_reward: true
  n_timesteps: 3.0e7
  n_steps: 2048
  batch_size: 16384
  n_epochs: 3
  learning_rate: 1.0e-4
  gamma: 0.995
  gae_lambda: 1.0
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [32, 32]
    activation_fn: tanh
    log_std_init: -0.5
quadform/FormationRobustGains-v0: *law_shaped
# setpoint actions move the slot itself (1 m per unit). Found by the Optuna search
# (python -m training.search --algo ppo --env quadform/FormationSetpoint-v0 --recipe-trial,
# training/results/ppo_setpoint_search, trial 3 of 6: validation score 0.925 after 4 minutes,
# where the recipe before it, the gains recipe with exploration std 0.1 (log std -2.3) and a
# 32-32 network, scored 0.754): exploration std 0.05 (5 cm), each follower's own reward, a
# 128-128 network. batch_size: 8 minibatches of a rollout of 2048 steps x 48 followers. The
# ppo-setpoint board entry was trained with the recipe before it (its run folders' config.yaml).
# See docs/guide/notes/recipe-searches.md.
quadform/FormationSetpoint-v0: &setpoint
  policy: MlpPolicy
  num_teams: 8
  normalize: true
  zero_init_actions: true
  team_reward: false
  n_timesteps: 3.0e7
  n_steps: 2048
  batch_size: 12288
  n_epochs: 5
  learning_rate: 2.054277828628595e-04
  gamma: 0.99
  gae_lambda: 1.0
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: tanh
    log_std_init: -3.0
# the robust world's setpoint task: the same recipe (not searched on its task)
quadform/FormationRobustSetpoint-v0: *setpoint
