# BenchMARL recipes (python -m training.marl) keyed by env id, the same for MAPPO and IPPO but
# for an algorithm's own overrides (its key: sections merged over the entry's).
# Sections: experiment (ExperimentConfig), algorithm (MappoConfig / IppoConfig), model (MlpConfig,
# actor and critic alike); anything not set here is BenchMARL's published default
# (benchmarl/conf). A frame is one team-step (N = 6 follower transitions). The values follow
# ppo.yml (the SB3 ppo-residual recipe, found by training.search) where the two libraries have
# the same knob: 8 teams x 512 steps per batch, minibatches of 6144 follower transitions (1024
# frames) for 3 epochs, its learning rate, discount, GAE lambda, clip range and gradient clip,
# and its 128-128 tanh network. max_n_frames is out of reach: --max-minutes stops the run.
# model.zero_init_actions (ours, not a BenchMARL option: training.marl.zero_actor_output) starts
# the actor's output layer at zero: action 0 (the law in the residual, gains and setpoint modes)
# at the initial scale of scale_mapping, for every observation.
quadform/FormationRobustResidual-v0: &residual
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
    num_cells: [128, 128]
    # start at the law: a 4-minute MAPPO pilot with the recipe's values and seed (500) scored
    # 0.984 on robust-validation, where the recipe's trial from BenchMARL's random actor scored
    # 0.898 (training/results/marl_zero_init_pilots/mappo_residual). The searches ran without it.
    zero_init_actions: true
  # IPPO's search (python -m training.search --algo ippo --recipe-trial,
  # training/results/ippo_residual_search, trial 5 of 6: validation score 0.869 after 4 minutes,
  # where the recipe above scored 0.837) changed only the learning rate. MAPPO's search kept the
  # recipe. The ippo-residual board entry was trained with the recipe above (lr 8.1e-5).
  # FormationResidual-v0 shares this entry, overrides included. See
  # docs/guide/notes/recipe-searches.md.
  ippo:
    experiment:
      lr: 8.819099410215552e-04
quadform/FormationResidual-v0: *residual
# The other action modes. Their values follow ppo.yml's recipes for the same ids where the two
# libraries have the same knob (BenchMARL has no team reward): 8
# teams x n_steps frames per batch, minibatches of batch / (ppo.yml's minibatches) frames
# (rounded to a divisor), ppo.yml's epochs x minibatches as minibatch iterations, its learning
# rate, discount, GAE lambda, clip, network, and its initial exploration std as the TanhNormal's
# initial scale (scale_mapping biased_softplus_<scale>: the scale where the actor's output is 0;
# e^log_std_init, rounded).
# gains: ppo.yml's 2048 steps, 6 minibatches (here 8 of 2048 frames), 3 epochs, std e^-0.5.
quadform/FormationGains-v0: &gains
  experiment:
    on_policy_n_envs_per_worker: 8
    on_policy_collected_frames_per_batch: 16384
    on_policy_minibatch_size: 2048
    on_policy_n_minibatch_iters: 24
    lr: 1.0e-04
    gamma: 0.995
    clip_grad_val: 0.5
    max_n_frames: 1000000000
  algorithm:
    lmbda: 1.0
    clip_epsilon: 0.2
    scale_mapping: biased_softplus_0.6
  model:
    num_cells: [32, 32]
quadform/FormationRobustGains-v0: *gains
# setpoint: ppo.yml's 2048 steps, 8 minibatches, 5 epochs, std e^-3 (5 cm).
quadform/FormationSetpoint-v0: &setpoint
  experiment:
    on_policy_n_envs_per_worker: 8
    on_policy_collected_frames_per_batch: 16384
    on_policy_minibatch_size: 2048
    on_policy_n_minibatch_iters: 40
    lr: 2.054277828628595e-04
    gamma: 0.99
    clip_grad_val: 0.5
    max_n_frames: 1000000000
  algorithm:
    lmbda: 1.0
    clip_epsilon: 0.1
    scale_mapping: biased_softplus_0.05
  model:
    num_cells: [128, 128]
    # start at the law: a 4-minute MAPPO pilot with the recipe's values and seed (500) scored
    # 0.928 on validation, where the recipe's trial from BenchMARL's random actor scored 0.079
    # (training/results/marl_zero_init_pilots/mappo_setpoint). The searches ran without it.
    zero_init_actions: true
  # IPPO's search (python -m training.search --algo ippo --env quadform/FormationSetpoint-v0
  # --recipe-trial, training/results/ippo_setpoint_search, trial 3 of 6: validation score 0.114
  # after 4 minutes, where the recipe above scored 0.079). MAPPO's search kept the recipe.
  ippo:
    experiment:
      lr: 1.648489644254834e-04
    algorithm:
      clip_epsilon: 0.2
quadform/FormationRobustSetpoint-v0: *setpoint
# snap: ppo.yml's 256 steps, 8 minibatches, 5 epochs, std e^-1 (0.37 m/s^4).
quadform/Formation-v0: &snap
  experiment:
    on_policy_n_envs_per_worker: 8
    on_policy_collected_frames_per_batch: 2048
    on_policy_minibatch_size: 256
    on_policy_n_minibatch_iters: 40
    lr: 3.0e-04
    gamma: 0.99
    clip_grad_val: 0.5
    max_n_frames: 1000000000
  algorithm:
    lmbda: 0.95
    clip_epsilon: 0.2
    scale_mapping: biased_softplus_0.37
  model:
    num_cells: [128, 128]
  # IPPO's search (python -m training.search --algo ippo --env quadform/Formation-v0
  # --recipe-trial, training/results/ippo_snap_search, trial 4 of 6: validation score 0.107
  # after 4 minutes, where the recipe above scored 0.057). MAPPO's search kept the recipe.
  ippo:
    experiment:
      lr: 2.4303454715287424e-04
      on_policy_n_minibatch_iters: 6
    algorithm:
      lmbda: 0.9
      clip_epsilon: 0.1
      scale_mapping: biased_softplus_0.6
quadform/FormationRobust-v0: *snap
