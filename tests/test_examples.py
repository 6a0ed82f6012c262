"""Every script of examples/ runs at a tiny budget (QUADFORM_EXAMPLE_BUDGET=tiny) and says what it did."""

import os
import re
import subprocess
import sys
from pathlib import Path

from PIL import Image

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name: str, cwd: Path, *args: str) -> str:
    env = dict(os.environ, QUADFORM_EXAMPLE_BUDGET="tiny", SDL_VIDEODRIVER="dummy")
    run = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return run.stdout


def test_every_example_is_tested():
    tested = {"pettingzoo_loop.py", "gymnasium_vector.py", "sb3_shared_policy.py", "score_policy.py", "video.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_pettingzoo_loop(tmp_path):
    out = run_example("pettingzoo_loop.py", tmp_path)
    assert out.startswith("The first reset compiles")
    assert "6 followers, observation (78,)" in out
    assert re.search(r"t = 0\.50 s: largest slot error \d\.\d{3} m", out)


def test_gymnasium_vector(tmp_path):
    out = run_example("gymnasium_vector.py", tmp_path)
    assert "single team: (468,) (24,)" in out and "4 teams x 20 steps" in out
    assert "4 teams in one vector env (the first reset compiles" in out  # said before the silent compile
    assert [int(s) for s in re.findall(r"^  step (\d+) / 20, ", out, re.MULTILINE)] == [4, 8, 12, 16, 20]


def test_sb3_shared_policy(tmp_path):
    out = run_example("sb3_shared_policy.py", tmp_path)
    assert "12 sub-envs (2 teams of 6 followers)" in out
    assert "trained 384 follower transitions" in out and "(12, 4)" in out
    assert "training PPO for 384 transitions (the first reset compiles" in out
    assert re.search(r"^  384 / 384 transitions, \d+ s$", out, re.MULTILINE)  # one line per rollout


def test_score_policy(tmp_path):
    out = run_example("score_policy.py", tmp_path)
    assert "scoring joint on the quick suite (a progress bar on stderr)" in out
    scores = {name: float(value) for name, value in re.findall(r"^(\w+): score (\d+\.\d+)$", out, re.MULTILINE)}
    assert set(scores) == {"joint", "zero"}
    assert scores["joint"] > 0.9 > 0.5 > scores["zero"]  # the oracle is close to the reference, zero far below


def test_video(tmp_path):
    out = run_example("video.py", tmp_path, "paper.gif")
    assert "11 frames at 25 frames/s" in out  # the reset frame and every 4th of 40 steps
    assert "flying 40 steps into paper.gif (the first reset compiles" in out
    with Image.open(tmp_path / "paper.gif") as gif:
        assert gif.n_frames == 11 and gif.size == (320, 240)
