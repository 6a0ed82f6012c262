algo: ars
env_id: quadform/FormationRobust-v0
base: tuned-integral:robust
disturbances: robust
env_kwargs:
  action_mode: snap
  link_ages: true
num_followers: 6
seed: 507
hyperparams:
  directions: 8
  seeds_per_direction: 1
  top: 4
  step_size: 0.00034419100041893223
  noise: 0.019178161105195695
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
command: python -m training.ars --seed 507 --run-dir training/results/ars_search/trials/t007
  --max-minutes 5.0 --no-progress --disturbances robust --validate-every 1000 --validation-seeds
  8 --seeds-per-direction 1 --step-size 0.00034419100041893223 --noise 0.019178161105195695
  --directions 8 --top 4 --residual-scale 0.1
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261216-221842
finished:
  wall_seconds: 300.1
  timesteps_done: 5623764
  iterations: 98
  stopped_by_budget: true
  selected_iteration: 98
  selected_validation_score: 1.0006213784397335
  final_validation_score: 1.0006213784397335
