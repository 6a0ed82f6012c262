"""The adapters as other tools use them: pickled and copied mid-episode, video through
Gymnasium's wrappers, same-step autoreset, the message of a missing extra."""

import copy
import os
import pickle
import struct
import subprocess
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest

from quadform_env import formation_v0
from quadform_env.envs.gym_team import FormationTeamEnv
from quadform_env.envs.sb3 import FormationVecEnv
from quadform_env.envs.vector import FormationVectorEnv
from quadform_env.sim.engine import make_engine

MAX_CYCLES = 6  # short episodes: the steps after the copy cross an episode's end and a reset
STEPS_BEFORE_COPY = 4
STEPS_AFTER_COPY = 11


def assert_bitwise_equal(got, expected, where="") -> None:
    """``got`` and ``expected`` hold the same values bit for bit: arrays of the same dtype and
    shape and bytes, floats with the same bits, dicts with the same keys, recursively."""
    if hasattr(expected, "to_dict") and hasattr(expected, "batch_size"):  # a tensordict
        assert got.batch_size == expected.batch_size, where
        expected, got = expected.to_dict(), got.to_dict()
    if hasattr(expected, "numpy") and hasattr(expected, "dtype"):  # a torch tensor
        assert got.dtype == expected.dtype, where
        expected, got = expected.numpy(), got.numpy()
    if isinstance(expected, dict):
        assert isinstance(got, dict) and set(got) == set(expected), f"{where}: keys {set(got)} != {set(expected)}"
        for key in expected:
            assert_bitwise_equal(got[key], expected[key], f"{where}[{key!r}]")
    elif isinstance(expected, (list, tuple)):
        assert type(got) is type(expected) and len(got) == len(expected), where
        for k, (g, e) in enumerate(zip(got, expected, strict=True)):
            assert_bitwise_equal(g, e, f"{where}[{k}]")
    elif isinstance(expected, np.ndarray):
        assert isinstance(got, np.ndarray), f"{where}: {type(got).__name__} is not an array"
        assert got.dtype == expected.dtype and got.shape == expected.shape, f"{where}: {got.dtype}{got.shape}"
        if expected.dtype == object:
            for k in np.ndindex(expected.shape):
                assert_bitwise_equal(got[k], expected[k], f"{where}[{k}]")
        else:
            assert got.tobytes() == expected.tobytes(), f"{where}: values differ"
    elif isinstance(expected, float):
        assert type(got) is type(expected) and struct.pack("d", got) == struct.pack("d", expected), (
            f"{where}: {got} != {expected}"
        )
    else:
        assert type(got) is type(expected) and got == expected, f"{where}: {got!r} != {expected!r}"


# ------------------------------------------------------------------------------------ drivers
# Each driver resets its env with a seed, steps it with actions drawn from a fixed generator and,
# where the adapter does not reset by itself, calls reset() without a seed at an episode's end
# (so the initial states after the copy come from the copied random state).


class ParallelDriver:
    def make(self, **options):
        return formation_v0.parallel_env(max_cycles=MAX_CYCLES, **options)

    def reset(self, env, seed):
        return env.reset(seed=seed)

    def step(self, env, rng):
        if not env.agents:
            return ("reset", env.reset())
        actions = {agent: rng.uniform(-1, 1, 4).astype(np.float32) for agent in env.agents}
        return env.step(actions)


class AecDriver:
    """Steps the AEC view agent by agent; an outcome is, for each turn of a control step,
    ``last()`` and the env's dicts."""

    def make(self, **options):
        return formation_v0.env(max_cycles=MAX_CYCLES, **options)

    def reset(self, env, seed):
        env.reset(seed=seed)
        return env.last()

    def step(self, env, rng):
        if not env.agents:
            env.reset()
            return ("reset", env.last())
        turns = []
        for _ in range(len(env.agents)):  # one control step: every agent's turn
            agent = env.agent_selection
            _, _, terminated, truncated, _ = env.last()
            env.step(None if terminated or truncated else rng.uniform(-1, 1, 4).astype(np.float32))
            turns.append(
                (
                    agent,
                    env.last() if env.agents else None,
                    dict(env.rewards),
                    dict(env.terminations),
                    dict(env.truncations),
                )
            )
        return turns


class TeamDriver:
    def __init__(self, through_make: bool) -> None:
        self.through_make = through_make

    def make(self, **options):
        if self.through_make:
            return gymnasium.make("quadform/Formation-v0", max_cycles=MAX_CYCLES, **options)
        return FormationTeamEnv(max_cycles=MAX_CYCLES, **options)

    def reset(self, env, seed):
        self.ended = False
        return env.reset(seed=seed)

    def step(self, env, rng):
        if self.ended:
            self.ended = False
            return ("reset", env.reset())
        outcome = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        self.ended = outcome[2] or outcome[3]
        return outcome


class VectorDriver:
    def __init__(self, through_make: bool) -> None:
        self.through_make = through_make

    def make(self, **options):
        if self.through_make:
            return gymnasium.make_vec("quadform/Formation-v0", num_envs=3, max_cycles=MAX_CYCLES, **options)
        return FormationVectorEnv(num_envs=3, max_cycles=MAX_CYCLES, **options)

    def reset(self, env, seed):
        return env.reset(seed=seed)

    def step(self, env, rng):
        return env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))


class Sb3Driver:
    def make(self, **options):
        return FormationVecEnv(num_teams=2, seed=3, max_cycles=MAX_CYCLES, **options)

    def reset(self, env, seed):
        return env.reset()

    def step(self, env, rng):
        return env.step(rng.uniform(-1, 1, (env.num_envs, 4)).astype(np.float32))


class TorchRLDriver:
    def make(self, **options):
        pytest.importorskip("torchrl")
        from quadform_env.envs.torchrl import FormationTorchRLEnv

        return FormationTorchRLEnv(num_teams=2, seed=3, max_cycles=MAX_CYCLES, **options)

    def reset(self, env, seed):
        self.td = env.reset()
        return self.td.clone()

    def step(self, env, rng):
        import torch

        from quadform_env.envs.torchrl import GROUP

        action = rng.uniform(-1, 1, (2, env.num_followers, 4)).astype(np.float32)
        self.td.set((GROUP, "action"), torch.from_numpy(action))
        stepped, self.td = env.step_and_maybe_reset(self.td)  # resets the teams that ended
        return stepped.clone(), self.td.clone()


DRIVERS = {
    "pettingzoo-parallel": ParallelDriver,
    "pettingzoo-aec": AecDriver,
    "team-env": lambda: TeamDriver(through_make=False),
    "gymnasium.make": lambda: TeamDriver(through_make=True),
    "vector-env": lambda: VectorDriver(through_make=False),
    "gymnasium.make_vec": lambda: VectorDriver(through_make=True),
    "sb3-vecenv": Sb3Driver,
    "torchrl": TorchRLDriver,
}


def _steps(driver, env, rng, count):
    return [driver.step(env, rng) for _ in range(count)]


def _round_trip(copier, env):
    return pickle.loads(pickle.dumps(env)) if copier == "pickle" else copy.deepcopy(env)


@pytest.mark.parametrize("copier", ["pickle", "deepcopy"])
@pytest.mark.parametrize("adapter", list(DRIVERS))
def test_a_copied_adapter_continues_bitwise_like_the_original(adapter, copier):
    """Pickled (or deep-copied) mid-episode, every adapter's copy goes on exactly as the
    original: the same observations, rewards, flags and infos bit for bit for the same
    actions, through the episode's end and the reset drawn from the copied random state."""
    driver = DRIVERS[adapter]()
    env = driver.make()
    driver.reset(env, seed=21)
    actions = np.random.default_rng(5)
    _steps(driver, env, actions, STEPS_BEFORE_COPY)
    twin = _round_trip(copier, env)
    state = copy.deepcopy(driver.__dict__)  # a driver's own bookkeeping (the TorchRL tensordict)
    later = copy.deepcopy(actions.bit_generator.state)
    expected = _steps(driver, env, actions, STEPS_AFTER_COPY)
    driver.__dict__.update(state)
    actions.bit_generator.state = later
    got = _steps(driver, twin, actions, STEPS_AFTER_COPY)
    if isinstance(driver, (ParallelDriver, AecDriver, TeamDriver)):  # the copy crossed a reset of its own
        assert sum(isinstance(outcome[0], str) and outcome[0] == "reset" for outcome in expected) >= 1
    assert_bitwise_equal(got, expected)


@pytest.mark.parametrize("copier", ["pickle", "deepcopy"])
def test_a_copied_vector_env_continues_the_per_step_random_numbers_of_its_disturbances(copier):
    """In the robust world the disturbances draw random numbers every step from the env's
    generator; the copy draws the same ones (the numpy engine: no compilation for the test)."""
    driver = VectorDriver(through_make=False)
    env = driver.make(disturbances="robust")
    env.task.team.engine = make_engine("numpy")
    driver.reset(env, seed=8)
    actions = np.random.default_rng(2)
    _steps(driver, env, actions, STEPS_BEFORE_COPY)
    twin = _round_trip(copier, env)
    later = copy.deepcopy(actions.bit_generator.state)
    expected = _steps(driver, env, actions, STEPS_AFTER_COPY)
    actions.bit_generator.state = later
    assert_bitwise_equal(_steps(driver, twin, actions, STEPS_AFTER_COPY), expected)


# ------------------------------------------------------------------------- same-step autoreset
def _autoreset_run(mode, steps: int, teams: int = 6):
    """Per team: the transitions (obs, action, reward, terminated, truncated, next obs) and
    the first observation of each episode, under ``mode``; each team's actions come from its
    own generator and are drawn only for steps the team really takes."""
    from gymnasium.vector import AutoresetMode

    env = gymnasium.make_vec(
        "quadform/Formation-v0",
        num_envs=teams,
        autoreset_mode=mode,
        max_cycles=10,
        snap_limit=20.0,
        limits={"max_tilt": 0.1},  # a tight tilt limit: teams terminate at different steps
    )
    assert env.metadata["autoreset_mode"] == mode and env.num_followers == 6
    obs, _ = env.reset(seed=4)
    streams = [np.random.default_rng(100 + b) for b in range(teams)]
    transitions = [[] for _ in range(teams)]
    starts = [[obs[b]] for b in range(teams)]
    final_infos = [[] for _ in range(teams)]
    resetting = np.zeros(teams, dtype=bool)  # NEXT_STEP: this step resets the team
    for _ in range(steps):
        actions = np.zeros((teams, 24), np.float32)
        for b in np.flatnonzero(~resetting):
            actions[b] = streams[b].uniform(-1, 1, 24).astype(np.float32)
        next_obs, rewards, terminated, truncated, infos = env.step(actions)
        for b in range(teams):
            if resetting[b]:
                starts[b].append(next_obs[b])
                continue
            ended = terminated[b] or truncated[b]
            last = next_obs[b]
            if mode == AutoresetMode.SAME_STEP and ended:
                assert infos["_final_obs"][b] and infos["_final_info"][b]
                last = infos["final_obs"][b]
                final_infos[b].append({key: infos["final_info"][key][b] for key in ("termination", "slot_error_m")})
                starts[b].append(next_obs[b])
                assert infos["time_s"][b] == 0.0 and infos["termination"][b] == 0  # the new episode's infos
            elif ended:
                final_infos[b].append({key: infos[key][b] for key in ("termination", "slot_error_m")})
            else:
                assert mode == AutoresetMode.NEXT_STEP or not infos.get("_final_obs", np.zeros(teams, bool))[b]
            transitions[b].append((obs[b], actions[b], rewards[b], terminated[b], truncated[b], last))
        if mode == AutoresetMode.NEXT_STEP:
            resetting = terminated | truncated
        obs = next_obs
    return transitions, starts, final_infos


def test_same_step_autoreset_gives_the_transitions_of_next_step_autoreset():
    """``autoreset_mode=SAME_STEP``: with the same seed and each team's same actions, every
    transition (observation, action, reward, flags, the episode's last observation from
    ``final_obs``), every episode's first observation and the last infos (``final_info``)
    equal, bit for bit, those of the default ``NEXT_STEP`` mode, which spends a step on
    each reset."""
    from gymnasium.vector import AutoresetMode

    same = _autoreset_run(AutoresetMode.SAME_STEP, steps=40)
    following = _autoreset_run(AutoresetMode.NEXT_STEP, steps=40)
    episodes = terminations = truncations = 0
    for b, (reference, got) in enumerate(zip(following[0], same[0], strict=True)):
        assert len(got) == 40 and len(reference) < 40  # next-step mode lost a step to each reset
        assert_bitwise_equal(got[: len(reference)], reference, f"team {b}")
        ended = sum(bool(t[3] or t[4]) for t in reference)
        terminations += sum(bool(t[3]) for t in reference)
        truncations += sum(bool(t[4]) for t in reference)
        episodes += ended
        assert_bitwise_equal(same[1][b][: len(following[1][b])], following[1][b], f"team {b} starts")
        assert_bitwise_equal(same[2][b][:ended], following[2][b][:ended], f"team {b} final infos")
    assert episodes >= 12 and terminations and truncations  # both ends, crossed several times


def test_autoreset_mode_is_checked_by_name():
    from gymnasium.vector import AutoresetMode

    assert FormationVectorEnv(num_envs=1, autoreset_mode="SameStep").autoreset_mode == AutoresetMode.SAME_STEP
    with pytest.raises(ValueError, match=r"autoreset_mode .*not supported.*SAME_STEP"):
        FormationVectorEnv(num_envs=1, autoreset_mode=AutoresetMode.DISABLED)
    with pytest.raises(ValueError, match="unknown autoreset_mode 'same'"):
        FormationVectorEnv(num_envs=1, autoreset_mode="same")


# ---------------------------------------------------------------------- video through make()
def _fly(env, steps: int) -> None:
    env.reset(seed=1)
    for _ in range(steps):
        env.step(np.full(env.action_space.shape, 0.8, np.float32))


def test_a_video_through_gymnasium_make_writes_its_frames(tmp_path):
    """Gymnasium 1.x wrappers forward no attributes, so ``gymnasium.make``'s env reaches the
    video through ``env.unwrapped`` (or ``env.get_wrapper_attr``): an MP4 (the ``video``
    extra) and a GIF hold the reset's frame and every second step's, of a team that moves."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="the video extra is not installed")
    from PIL import Image

    env = gymnasium.make("quadform/Formation-v0", max_cycles=50)
    assert isinstance(env, gymnasium.Wrapper)  # the wrappers are in the way
    env.unwrapped.configure_rendering(size=(160, 120))
    video = env.unwrapped.start_video(tmp_path / "team.mp4", frame_skip=2)
    _fly(env, 8)
    assert env.unwrapped.stop_video() == tmp_path / "team.mp4" and video.frames_written == 5
    reader = imageio_ffmpeg.read_frames(str(tmp_path / "team.mp4"))
    assert next(reader)["size"] == (160, 120)
    mp4_frames = [np.frombuffer(frame, np.uint8).reshape(120, 160, 3) for frame in reader]
    assert len(mp4_frames) == 5 and np.abs(mp4_frames[0].astype(int) - mp4_frames[-1]).max() > 50

    env.get_wrapper_attr("start_video")(tmp_path / "team.gif", frame_skip=2)
    _fly(env, 8)
    env.get_wrapper_attr("stop_video")()
    with Image.open(tmp_path / "team.gif") as gif:
        assert gif.n_frames == 5 and gif.size == (160, 120)
        first = np.asarray(gif.convert("RGB"), dtype=int)
        gif.seek(4)
        assert np.abs(np.asarray(gif.convert("RGB"), dtype=int) - first).max() > 50


# -------------------------------------------------------------------------- a missing extra
#: The checkout under test, put first on the path of the subprocesses.
ROOT = Path(__file__).resolve().parents[1]

HIDE_AND_IMPORT = """
import sys

class Hidden:  # the packages of an extra that is not installed
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {hidden!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)

sys.meta_path.insert(0, Hidden())
try:
    import {module}
except ImportError as error:
    print(type(error).__name__, error, sep=": ")
"""


@pytest.mark.parametrize(
    ("module", "hidden", "message"),
    [
        (
            "quadform_env.envs.torchrl",
            ("tensordict",),
            "MissingExtra: quadform_env.envs.torchrl needs tensordict: pip install 'quadform-env[torchrl]'",
        ),
        (
            "quadform_env.envs.torchrl",
            ("torchrl", "tensordict"),
            "MissingExtra: quadform_env.envs.torchrl needs tensordict: pip install 'quadform-env[torchrl]'",
        ),
        (
            "quadform_env.envs.benchmarl",
            ("benchmarl",),
            "MissingExtra: quadform_env.envs.benchmarl needs benchmarl: pip install 'quadform-env[benchmarl]'",
        ),
    ],
)
def test_importing_an_adapter_without_its_extra_names_the_extra(module, hidden, message):
    """With the extra's packages hidden, the import raises MissingExtra (an ImportError, so
    ``except ImportError`` still catches it) whose message names the extra to install."""
    code = HIDE_AND_IMPORT.format(hidden=set(hidden), module=module)
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    run = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
        env=os.environ | {"PYTHONPATH": path},
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == message


def test_a_module_missing_inside_an_installed_extra_is_not_blamed_on_the_extra():
    """A broken install (some other module missing) raises its own error, unchanged."""
    from quadform_env.extras import MissingExtra, raise_missing

    inner = ModuleNotFoundError("No module named 'packaging'", name="packaging")
    with pytest.raises(ModuleNotFoundError) as caught:
        raise_missing(inner, ("torchrl", "tensordict"), "x", "pip install x")
    assert caught.value is inner and not isinstance(caught.value, MissingExtra)


def test_the_vector_and_team_envs_name_their_follower_count():
    """``num_followers`` without ``.unwrapped.task``, through make_vec and make too."""
    vector = gymnasium.make_vec("quadform/Formation-v0", num_envs=2, num_followers=3, topology="path")
    assert vector.num_followers == 3 and vector.single_action_space.shape == (12,)
    setpoint = FormationVectorEnv(num_envs=2, action_mode="setpoint")
    assert setpoint.num_followers == 6 and setpoint.single_action_space.shape == (60,)
    team = gymnasium.make("quadform/Formation-v0", num_followers=3, topology="path")
    assert team.unwrapped.num_followers == team.get_wrapper_attr("num_followers") == 3
