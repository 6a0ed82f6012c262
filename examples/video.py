"""Write a video of the paper's scenario under the consensus law, streamed frame by frame.

``.gif`` needs nothing more; ``.mp4`` needs ``pip install 'quadform-env[video]'``. The same
from the command line: ``quadform video --policy feedforward --scenario paper --out paper.mp4``.
Run: ``python examples/video.py [OUT]``.
"""

import os
import sys

from baselines import ConsensusPolicy
from quadform_env import formation_v0

TINY = os.environ.get("QUADFORM_EXAMPLE_BUDGET") == "tiny"
out = sys.argv[1] if len(sys.argv) > 1 else "paper.gif"

env = formation_v0.parallel_env(scenario="paper", max_cycles=40 if TINY else 3000)  # 30 s at 100 Hz
env.configure_rendering(size=(320, 240) if TINY else (640, 480), trail_seconds=4.0)
policy = ConsensusPolicy.from_env(env)
print(
    f"flying {env.max_cycles} steps into {out} (the first reset compiles: up to a minute when not cached)",
    flush=True,
)
observations, _ = env.reset(seed=0)
video = env.start_video(out, frame_skip=4)  # 25 frames/s of real time; nothing is kept in memory
steps = 0
while env.agents:
    actions, _ = policy.predict(observations)
    observations, *_ = env.step(actions)
    steps += 1
    if steps % 500 == 0:  # a line every 5 s of flight
        print(f"  {steps} / {env.max_cycles} steps, {video.frames_written} frames", flush=True)
print(f"wrote {env.stop_video()}: {video.frames_written} frames at {video.fps:g} frames/s")
env.close()
