algo: ars
env_id: quadform/FormationRobust-v0
base: tuned-integral:robust
disturbances: robust
env_kwargs:
  action_mode: snap
  link_ages: true
num_followers: 6
seed: 1
hyperparams:
  directions: 8
  seeds_per_direction: 1
  top: 4
  step_size: 0.00053
  noise: 0.045
  residual_scale: 0.1
  features: errors
  feature_count: 17
  max_cycles: null
validation:
  seeds:
  - 900
  - 901
  - 902
  - 903
  - 904
  - 905
  - 906
  - 907
  every: 10
max_minutes: 25.0
iterations: 100000
command: python -m training.ars --seed 1 --max-minutes 25 --step-size 0.00053 --noise
  0.045 --directions 8 --top 4 --residual-scale 0.1 --run-dir training/results/ars_residual_s1
  --no-progress
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261216-223227
finished:
  wall_seconds: 1503.4
  timesteps_done: 15722778
  iterations: 274
  stopped_by_budget: true
  selected_iteration: 270
  selected_validation_score: 1.00266809666954
  final_validation_score: 1.0025936720563113
