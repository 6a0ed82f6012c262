algo: sac
decision: episode
policy: linear-integral
init: tuned
env_id: quadform/FormationRobust-v0
world: robust
safety_filter: null
reward: ratio
env_kwargs:
  action_mode: snap
task_options:
  leader_reference: random
  disturbances: robust
segment_starts_s:
- 0.0
- 3.0
num_teams: 32
num_followers: 6
episodes: 200000
max_minutes: 4.0
seed: 500
hyperparams:
  learning_rate: 0.0212968087722177
  buffer_size: 20000
  learning_starts: 128
  batch_size: 128
  gamma: 0.0
  train_freq: 1
  gradient_steps: 4
  policy_kwargs:
    net_arch:
      pi: []
      qf:
      - 64
      - 64
    log_std_init: -3.0
command: 'python -m training.episodic --algo sac --policy linear-integral --world
  robust --init tuned --segments 3 --reward ratio --seed 500 --run-dir training/results/sac_episodic_integral_search/trials/t000
  --no-progress --max-minutes 4.0 --num-teams 32 --set learning_rate=0.0212968087722177
  batch_size=128 gradient_steps=4 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -3.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-143937
finished:
  wall_seconds: 244.6
  timesteps_done: 8562138
  episodes_done: 20544
  stopped_by_budget: true
  final_action:
  - - 0.15563678741455078
    - 0.9023103713989258
    - 0.8869361877441406
    - -0.5826566219329834
    - -0.5277708768844604
    - -0.578183650970459
    - -0.03290581703186035
    - 0.563550591468811
    - -0.40364062786102295
  - - -0.022955894470214844
    - -0.1946355104446411
    - -0.5158426761627197
    - 0.0020782947540283203
    - -0.09093683958053589
    - 0.015477299690246582
    - 0.8001885414123535
    - 0.10445153713226318
    - -0.22275054454803467
