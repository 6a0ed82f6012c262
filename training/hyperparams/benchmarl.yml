# BenchMARL recipes (python -m training.marl) keyed by env id, the same for MAPPO and IPPO but
# for an algorithm's own overrides (its key: sections merged over the entry's).
# Sections: experiment (ExperimentConfig), algorithm (MappoConfig / IppoConfig), model (MlpConfig,
# actor and critic alike); anything not set here is BenchMARL's published default
# (benchmarl/conf). A frame is one team-step (N = 6 follower transitions). The values follow
# ppo.yml (the SB3 ppo-residual recipe, found by training.search) where the two libraries have
# the same knob: 8 teams x 512 steps per batch, minibatches of 6144 follower transitions (1024
# frames) for 3 epochs, its learning rate, discount, GAE lambda, clip range and gradient clip,
# and its 128-128 tanh network. max_n_frames is out of reach: --max-minutes stops the run.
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
