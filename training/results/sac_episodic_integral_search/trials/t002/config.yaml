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
seed: 502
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
    log_std_init: -4.0
command: 'python -m training.episodic --algo sac --policy linear-integral --world
  robust --init tuned --segments 3 --reward ratio --seed 502 --run-dir training/results/sac_episodic_integral_search/trials/t002
  --no-progress --max-minutes 4.0 --num-teams 32 --set learning_rate=0.0212968087722177
  batch_size=128 gradient_steps=4 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -4.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-144747
finished:
  wall_seconds: 242.2
  timesteps_done: 8236020
  episodes_done: 18944
  stopped_by_budget: true
  final_action:
  - - 0.978726863861084
    - 0.9480772018432617
    - -0.4885748624801636
    - 0.9147810935974121
    - -0.879830539226532
    - -0.7637438774108887
    - -0.7916997075080872
    - -0.4650043845176697
    - -0.35890281200408936
  - - 0.9242480993270874
    - -0.8487846255302429
    - 0.9665539264678955
    - -0.8746234178543091
    - -0.7377429604530334
    - 0.9300844669342041
    - 0.9435523748397827
    - -0.67942875623703
    - 0.9449665546417236
