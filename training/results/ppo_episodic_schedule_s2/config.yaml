algo: ppo
decision: episode
env_id: quadform/FormationGains-v0
env_kwargs:
  action_mode: gains
  gain_box: learning
task_options:
  leader_reference: random
segment_starts_s:
- 0.0
- 2.0
- 6.0
num_teams: 64
num_followers: 6
episodes: 200000
max_minutes: 8.0
seed: 2
hyperparams:
  batch_size: 64
  learning_rate: 0.003
  n_steps: 1
  n_epochs: 10
  gamma: 0.0
  gae_lambda: 1.0
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
      pi: []
      vf: []
    log_std_init: -0.5
command: python -m training.episodic --seed 2 --segments 2 6 --max-minutes 8 --run-dir
  training/results/ppo_episodic_schedule_s2 --no-progress
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-020958
finished:
  wall_seconds: 481.2
  timesteps_done: 152985600
  episodes_done: 42496
  stopped_by_budget: true
  final_action:
  - - 1.0
    - -1.0
    - -1.0
    - -0.6807692050933838
    - 1.0
    - 1.0
  - - -0.6263400912284851
    - 0.6354638338088989
    - -0.6171936392784119
    - 0.6622774600982666
    - 0.818537712097168
    - 0.9243437051773071
  - - 1.0
    - 1.0
    - 0.6509562730789185
    - -1.0
    - 0.34769436717033386
    - -0.22896741330623627
