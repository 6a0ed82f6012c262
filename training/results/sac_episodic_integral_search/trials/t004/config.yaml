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
seed: 504
hyperparams:
  learning_rate: 0.0003204891347134046
  buffer_size: 20000
  learning_starts: 128
  batch_size: 128
  gamma: 0.0
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch:
      pi: []
      qf:
      - 64
      - 64
    log_std_init: -3.0
command: 'python -m training.episodic --algo sac --policy linear-integral --world
  robust --init tuned --segments 3 --reward ratio --seed 504 --run-dir training/results/sac_episodic_integral_search/trials/t004
  --no-progress --max-minutes 4.0 --num-teams 32 --set learning_rate=0.0003204891347134046
  batch_size=128 gradient_steps=1 ''policy_kwargs={''"''"''net_arch''"''"'': {''"''"''pi''"''"'':
  [], ''"''"''qf''"''"'': [64, 64]}, ''"''"''log_std_init''"''"'': -3.0}'''
versions:
  quadform_env: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  pettingzoo: 1.28.0
  numpy: 2.4.6
  python: 3.11.7
started: 20261224-145552
finished:
  wall_seconds: 244.0
  timesteps_done: 21058524
  episodes_done: 6752
  stopped_by_budget: true
  final_action:
  - - 0.4489574432373047
    - -0.0016385316848754883
    - 0.11192953586578369
    - 0.11307764053344727
    - 0.25578367710113525
    - 0.35855889320373535
    - 0.44896137714385986
    - 0.9362764358520508
    - 0.7845039367675781
  - - 0.4480680227279663
    - 0.002781987190246582
    - 0.10994040966033936
    - 0.11400580406188965
    - 0.2549177408218384
    - 0.36157941818237305
    - 0.4485752582550049
    - 0.9362807273864746
    - 0.7844969034194946
