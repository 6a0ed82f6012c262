algo: ars
env_id: quadform/FormationRobust-v0
base: tuned-integral:robust
disturbances: robust
env_kwargs:
  action_mode: snap
  link_ages: true
num_followers: 6
seed: 503
hyperparams:
  directions: 16
  seeds_per_direction: 2
  top: 8
  step_size: 0.0026164065370985145
  noise: 0.04093508746966163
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
  every: 1000
max_minutes: 5.0
iterations: 100000
command: python -m training.ars --seed 503 --run-dir training/results/ars_search/trials/t003
  --max-minutes 5.0 --no-progress --disturbances robust --validate-every 1000 --validation-seeds
  8 --seeds-per-direction 2 --step-size 0.0026164065370985145 --noise 0.04093508746966163
  --directions 16 --top 8 --residual-scale 0.1
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261216-220806
finished:
  wall_seconds: 304.8
  timesteps_done: 10334898
  iterations: 45
  stopped_by_budget: true
  selected_iteration: 0
  selected_validation_score: 1.0
  final_validation_score: 0.9997824309620095
