"""The renderer (perspective, colours, trails, window) and streaming video files."""

import copy
import tracemalloc

import numpy as np
import pytest
from PIL import Image

from quadform_env import formation_v0
from quadform_env.envs.render import FOLLOWER_COLOURS, Camera, TeamRenderer, follower_colour, rotation_matrices
from quadform_env.envs.video import VideoWriter, write_video
from quadform_env.physics import layout as L
from quadform_env.sim.scenario import paper_scenario


@pytest.fixture(scope="module")
def paper_start():
    """The paper's team at t = 0 (followers 3 m from their slots) and its scenario."""
    env = formation_v0.parallel_env(scenario="paper")
    env.reset(seed=0)
    return env.task.scenario, env.task.team.state[0].copy()


def test_up_on_the_screen_is_up_in_the_world_and_far_is_small():
    renderer = TeamRenderer(paper_scenario(), camera=Camera(azimuth_deg=90.0, elevation_deg=20.0, distance=8.0))
    leader = np.array([3.0, -2.0, 5.0])
    eye = renderer.eye(leader)
    (centre, above, _, _), depth = renderer.project(
        np.array([leader, leader - [0, 0, 1.0], leader + [0, 1.0, 0], leader - [0, 1.0, 0]]), eye
    )
    assert np.allclose(centre, [320, 240])  # the camera looks at the leader
    assert above[1] < centre[1] - 20 and abs(above[0] - centre[0]) < 1e-9  # z = -1 (up) is higher on the screen
    assert depth[2] < depth[1] < depth[3]  # from azimuth 90° the eye is on the +y side
    # a horizontal bar 1 m long looks longer near the eye than far from it
    (left_near, right_near, left_far, right_far), _ = renderer.project(
        np.array([leader + [-0.5, 1, 0], leader + [0.5, 1, 0], leader + [-0.5, -1, 0], leader + [0.5, -1, 0]]), eye
    )
    assert (right_near - left_near)[0] > 1.2 * (right_far - left_far)[0] > 0
    # +x points right when the eye is on the +y side (a right-handed frame with z down)
    assert right_near[0] > left_near[0]


def test_rotation_matrices_match_the_thrust_direction_of_the_model():
    angles = np.array([[0.3, -0.2, 1.1], [0.0, 0.0, 0.0]])
    rot = rotation_matrices(angles)
    phi, theta, psi = angles[0]
    a = [
        np.cos(phi) * np.sin(theta) * np.cos(psi) + np.sin(phi) * np.sin(psi),
        np.cos(phi) * np.sin(theta) * np.sin(psi) - np.sin(phi) * np.cos(psi),
        np.cos(phi) * np.cos(theta),
    ]
    assert np.allclose(rot[0, :, 2], a)
    assert np.allclose(rot[0] @ rot[0].T, np.eye(3)) and np.allclose(rot[1], np.eye(3))


def _near(frame, point, colour, radius=2):
    """Smallest colour distance to ``colour`` among the pixels within ``radius`` of ``point``."""
    x, y = (round(float(v)) for v in point)
    patch = frame[max(y - radius, 0) : y + radius + 1, max(x - radius, 0) : x + radius + 1].reshape(-1, 3)
    return np.abs(patch.astype(int) - colour).sum(axis=1).min()


def test_slots_are_drawn_in_the_colour_of_their_follower(paper_start):
    scenario, state = paper_start
    renderer = TeamRenderer(scenario)
    frame = renderer.render(state, 0.0)
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    leader = state[-1, L.POSITION]
    eye = renderer.eye(leader)
    ring = np.zeros((8, 3))
    ring[:, 0], ring[:, 1] = (
        np.cos(np.linspace(0, 2 * np.pi, 8, endpoint=False)),
        np.sin(np.linspace(0, 2 * np.pi, 8, endpoint=False)),
    )
    for i, offset in enumerate(scenario.formation.offsets):
        points, _ = renderer.project(leader + offset + 0.16 * ring, eye)
        mine = np.median([_near(frame, p, follower_colour(i)) for p in points])
        others = min(np.median([_near(frame, p, follower_colour(j)) for p in points]) for j in range(6) if j != i)
        assert mine < 60 < others, (i, mine, others)
    # and each follower's body is drawn in its colour
    centres, _ = renderer.project(state[:-1, L.POSITION], eye)
    for i, centre in enumerate(centres):
        assert _near(frame, centre, follower_colour(i), radius=1) < 10


def test_trails_follow_the_recorded_path(paper_start):
    scenario, state = paper_start
    renderer = TeamRenderer(scenario, trail_seconds=2.0)
    path = np.linspace(0.0, 1.5, 31)
    for t, dy in zip(np.linspace(0.0, 1.5, 31), path, strict=True):
        moved = state.copy()
        moved[0, 1] += dy  # follower 0 flies 1.5 m along +y
        renderer.record(moved, t)
    with_trail = renderer.render(moved, 1.5)
    assert renderer.trail(1.5).shape == (31, 7, 3)
    renderer.reset()
    without = renderer.render(moved, 1.5)
    eye = renderer.eye(state[-1, L.POSITION])
    middle = state[0, L.POSITION] + [0.0, 0.75, 0.0]  # only the trail passes here
    (pixel,), _ = renderer.project(middle[None], eye)
    colour = np.array(FOLLOWER_COLOURS[0])
    assert _near(with_trail, pixel, colour) < _near(without, pixel, colour) - 100
    # the trail keeps only its last trail_seconds
    renderer.record(moved, 10.0)
    assert renderer.trail(10.0).shape[0] == 1


def test_rgb_array_rendering_holds_no_frames():
    env = formation_v0.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for _ in range(40):
        env.step({a: np.zeros(4) for a in env.agents})
        frame = env.render()
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    assert frame.nbytes == 921_600
    assert grown < 2 * frame.nbytes  # 40 kept frames would be 37 MB


def test_gif_is_streamed_with_frame_skip_and_reads_back(tmp_path, paper_start):
    scenario, state = paper_start
    renderer = TeamRenderer(scenario, size=(320, 240))
    frames = []
    for k in range(12):
        moved = state.copy()
        moved[:, 0] += 0.1 * k
        frames.append(renderer.render(moved, 0.1 * k))
    tracemalloc.start()
    with VideoWriter(tmp_path / "out.gif", fps=20, frame_skip=3) as video:
        for frame in frames:
            video.append(frame)
        peak_while_writing = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert (video.frames_offered, video.frames_written) == (12, 4)
    assert peak_while_writing < 3 * frames[0].nbytes + 1_000_000  # no frame list
    with Image.open(tmp_path / "out.gif") as gif:
        assert gif.n_frames == 4 and gif.size == (320, 240)
        durations = []
        for k in range(4):
            gif.seek(k)
            durations.append(gif.info["duration"])
            decoded = np.asarray(gif.convert("RGB"), dtype=int)
            assert np.abs(decoded - frames[3 * k]).mean() < 3.0
    assert durations == [50, 50, 50, 50]


def test_gif_delays_follow_the_clock_at_fractional_rates(tmp_path):
    frames = (np.full((64, 64, 3), 10 * k, np.uint8) for k in range(9))
    write_video(frames, tmp_path / "thirty.gif", fps=30)
    with Image.open(tmp_path / "thirty.gif") as gif:
        delays = []
        for k in range(gif.n_frames):
            gif.seek(k)
            delays.append(gif.info["duration"])
    assert sorted(set(delays)) == [30, 40] and sum(delays) == 300


def test_mp4_is_streamed(tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="the video extra is not installed")
    frames = [np.full((120, 160, 3), (20 * k, 100, 200 - 20 * k), np.uint8) for k in range(10)]
    path = write_video(iter(frames), tmp_path / "out.mp4", fps=10)
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    decoded = [np.frombuffer(f, np.uint8).reshape(120, 160, 3) for f in reader]
    assert meta["size"] == (160, 120) and len(decoded) == 10
    assert np.abs(decoded[5].astype(int) - frames[5]).mean() < 6
    with pytest.raises(ValueError, match="even width and height"):
        VideoWriter(tmp_path / "odd.mp4", fps=10, size=(65, 64))


def test_video_writer_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match=r"use \.gif or \.mp4"):
        VideoWriter(tmp_path / "x.avi", fps=10)
    with pytest.raises(ValueError, match="GIF plays at most 50"):
        VideoWriter(tmp_path / "x.gif", fps=100)
    with pytest.raises(ValueError, match="fps must be a positive number"):
        VideoWriter(tmp_path / "x.gif", fps=0)
    with pytest.raises(ValueError, match="frame_skip"):
        VideoWriter(tmp_path / "x.gif", fps=10, frame_skip=0)
    video = VideoWriter(tmp_path / "x.gif", fps=10)
    video.write(np.zeros((64, 64, 3), np.uint8))
    with pytest.raises(ValueError, match="differs from the video's 64 x 64"):
        video.write(np.zeros((64, 80, 3), np.uint8))
    with pytest.raises(ValueError, match=r"\(H, W, 3\) uint8"):
        video.write(np.zeros((64, 64, 3)))
    video.close()
    with pytest.raises(RuntimeError, match="no frame was written"):
        VideoWriter(tmp_path / "empty.gif", fps=10).close()


def test_env_streams_a_video_across_resets_and_copies_do_not_write(tmp_path):
    env = formation_v0.parallel_env(max_cycles=10)  # no render mode needed
    env.reset(seed=0)
    video = env.start_video(tmp_path / "ep.gif", frame_skip=4)
    with pytest.raises(RuntimeError, match="already being recorded"):
        env.start_video(tmp_path / "other.gif")
    clone = copy.deepcopy(env)
    assert clone.stop_video() is None
    for _ in range(2):
        while env.agents:
            env.step({a: np.zeros(4) for a in env.agents})
        env.reset(seed=1)
    # offered: the state at start_video, 10 steps, the reset, 10 steps, the reset → 23; kept every 4th
    assert (video.frames_offered, video.frames_written) == (23, 6)
    path = env.stop_video()
    with Image.open(path) as gif:
        assert gif.n_frames == 6 and gif.size == (640, 480)
        assert gif.info["duration"] == 200  # real time: 4 steps of 0.05 s per frame
    assert env.stop_video() is None


def test_configure_rendering_and_bad_options():
    env = formation_v0.parallel_env(render_mode="rgb_array")
    env.configure_rendering(size=(320, 200), camera=Camera(elevation_deg=60.0), trail_seconds=0.0)
    env.reset(seed=0)
    assert env.render().shape == (200, 320, 3)
    with pytest.raises(ValueError, match="at least 64 x 64"):
        env.configure_rendering(size=(32, 32))
    with pytest.raises(ValueError, match="elevation_deg"):
        Camera(elevation_deg=90.0)
    with pytest.raises(RuntimeError, match="before reset"):
        formation_v0.parallel_env(render_mode="rgb_array").render()


def test_human_mode_shows_every_step_in_a_window(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # headless: a window no one sees
    env = formation_v0.parallel_env(render_mode="human", max_cycles=3)
    env.reset(seed=0)
    assert env.render() is None
    env.step({a: np.zeros(4) for a in env.agents})
    window = env._renderer.window_surface()
    assert window is not None and window.get_size() == (640, 480)
    shown = np.transpose(__import__("pygame").surfarray.array3d(window), (1, 0, 2))
    assert np.array_equal(shown, env._renderer.frame())  # the window holds the step's frame
    env.close()
    assert env._renderer is None
