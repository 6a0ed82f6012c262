"""PettingZoo loop: the paper's scenario flown by the reference consensus law.

Every follower sees only its neighbours (and the leader if it hears it); the policy reads the
observations alone, through SB3's ``predict()``. Run: ``python examples/pettingzoo_loop.py``.
"""

import os

from baselines import ConsensusPolicy
from quadform_env import formation_v0

TINY = os.environ.get("QUADFORM_EXAMPLE_BUDGET") == "tiny"  # CI runs every example at a tiny budget

env = formation_v0.parallel_env(scenario="paper", max_cycles=50 if TINY else 3000)  # 0.5 s or 30 s at 100 Hz
policy = ConsensusPolicy.from_env(env)  # the feedforward law, from observations only
print("The first reset compiles: up to a minute when not cached", flush=True)
observations, infos = env.reset(seed=0)
print(f"{len(env.agents)} followers, observation {env.observation_space(env.agents[0]).shape}, action (4,)")
print(f"t = 0 s: largest slot error {max(info['slot_error_m'] for info in infos.values()):.3f} m")
total = dict.fromkeys(env.agents, 0.0)
while env.agents:
    actions, _ = policy.predict(observations)  # a dict of (4,) actions in [-1, 1]
    observations, rewards, terminations, truncations, infos = env.step(actions)
    for agent, reward in rewards.items():
        total[agent] += reward
time = next(iter(infos.values()))["time_s"]
print(f"t = {time:.2f} s: largest slot error {max(info['slot_error_m'] for info in infos.values()):.3f} m")
print(f"mean return per follower {sum(total.values()) / len(total):.3f}")
env.close()
