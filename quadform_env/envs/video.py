"""Streaming video files: each frame is encoded when it arrives and none is held in memory.

``.gif`` needs only Pillow (a dependency of Matplotlib): every frame gets its own 256-colour
palette and is appended to the open file. ``.mp4`` (H.264) pipes raw frames to the ffmpeg
binary of ``imageio-ffmpeg`` (the ``video`` extra: ``pip install 'quadform-env[video]'``).

Example::

    env = formation_v0.parallel_env(scenario="paper")
    env.start_video("paper.mp4", frame_skip=4)   # 25 frames/s of a 100 Hz control loop
    ...                                          # reset and step as usual
    env.stop_video()

Through Gymnasium's wrappers, which forward no attributes, on the env itself::

    env = gymnasium.make("quadform/Formation-v0")
    env.unwrapped.start_video("team.mp4")        # or env.get_wrapper_attr("start_video")("team.mp4")
    ...                                          # reset and step the wrapped env as usual
    env.unwrapped.stop_video()

or, frame by frame::

    with VideoWriter("episode.gif", fps=20) as video:
        video.append(env.render())
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from quadform_env.extras import require
from quadform_env.task.task import check_actions

VIDEO_SUFFIXES = (".gif", ".mp4")
GIF_MAX_FPS = 50.0  # GIF delays are whole hundredths of a second; viewers slow down delays under 0.02 s


def check_frame_skip(frame_skip) -> int:
    """``frame_skip`` as an int ≥ 1, or ``ValueError``."""
    if isinstance(frame_skip, bool) or not isinstance(frame_skip, (int, np.integer)) or frame_skip < 1:
        raise ValueError(f"frame_skip must be an integer >= 1, got {frame_skip!r}")
    return int(frame_skip)


def require_mp4():
    """``imageio_ffmpeg``, or :class:`~quadform_env.extras.MissingExtra` naming the ``video`` extra."""
    return require("imageio_ffmpeg", "writing MP4", "pip install 'quadform-env[video]' (or write a .gif)")


class VideoWriter:
    """Writes RGB frames to ``path`` as they come; the suffix picks the format.

    Args:
        path: ``.gif`` or ``.mp4``; parent folders are created.
        fps: frames per second of the file (> 0; at most 50 for GIF).
        frame_skip: :meth:`append` keeps one frame in ``frame_skip``, starting with the first.
        size: (width, height) the frames must have; default: the first frame's. MP4 needs
            both even.

    Frames are (H, W, 3) uint8 arrays. Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, path, fps: float, frame_skip: int = 1, size: tuple[int, int] | None = None) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in VIDEO_SUFFIXES:
            raise ValueError(f"unknown video format {self.path.suffix or '(none)'!r} of {self.path}: use .gif or .mp4")
        if not (isinstance(fps, (int, float, np.number)) and np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        if suffix == ".gif" and fps > GIF_MAX_FPS:
            raise ValueError(
                f"GIF plays at most {GIF_MAX_FPS:g} frames/s, got fps={fps:g}: raise frame_skip or write an .mp4"
            )
        if suffix == ".mp4":
            require_mp4()
        self.format = suffix[1:]
        self.fps = float(fps)
        self.frame_skip = check_frame_skip(frame_skip)
        self.size = None if size is None else (int(size[0]), int(size[1]))
        if self.size is not None:
            self._check_size(self.size)
        self.frames_offered = 0
        self.frames_written = 0
        self._sink = None
        self._closed = False
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def _check_size(self, size) -> None:
        if self.format == "mp4" and (size[0] % 2 or size[1] % 2):
            raise ValueError(f"MP4 (yuv420p) needs an even width and height, got {size[0]} x {size[1]}")

    def wants_next(self) -> bool:
        """Count one offered frame; ``True`` if it is one to write (every ``frame_skip``-th)."""
        due = self.frames_offered % self.frame_skip == 0
        self.frames_offered += 1
        return due

    def append(self, frame: np.ndarray) -> bool:
        """Offer ``frame``; it is written if due (see ``frame_skip``). Returns whether it was."""
        if self.wants_next():
            self.write(frame)
            return True
        return False

    def write(self, frame: np.ndarray) -> None:
        """Encode ``frame`` (H, W, 3) uint8 now, whatever ``frame_skip``."""
        if self._closed:
            raise RuntimeError(f"the video {self.path} is closed")
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"a frame must be an (H, W, 3) uint8 array, got {frame.shape} {frame.dtype}")
        size = (frame.shape[1], frame.shape[0])
        if self.size is None:
            self._check_size(size)
            self.size = size
        elif size != self.size:
            raise ValueError(
                f"frame size {size[0]} x {size[1]} differs from the video's {self.size[0]} x {self.size[1]}"
            )
        if self._sink is None:
            self._sink = _GifSink(self.path, self.fps) if self.format == "gif" else _Mp4Sink(self.path, self.fps, size)
        self._sink.write(np.ascontiguousarray(frame))
        self.frames_written += 1

    def close(self) -> Path:
        """Finish the file; returns its path. A video without frames is an error (no file)."""
        if self._closed:
            return self.path
        self._closed = True
        if self._sink is None:
            raise RuntimeError(f"no frame was written to {self.path}")
        self._sink.close()
        return self.path

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.close()
        elif self._sink is not None:
            self._closed = True
            self._sink.close()


class _GifSink:
    """An animated GIF written frame by frame (Pillow's GIF encoder, one palette per frame)."""

    def __init__(self, path: Path, fps: float) -> None:
        self.fps = fps
        self.count = 0
        self.file = path.open("wb")

    def write(self, frame: np.ndarray) -> None:
        from PIL import GifImagePlugin, Image

        image = Image.fromarray(frame, "RGB").quantize(256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        # delays in hundredths of a second, rounded so that their sum follows the clock
        delay = 10 * (round(100 * (self.count + 1) / self.fps) - round(100 * self.count / self.fps))
        if self.count == 0:
            header, _ = GifImagePlugin.getheader(image, info={"loop": 0, "duration": delay})
            self.file.write(b"".join(header))
        for chunk in GifImagePlugin.getdata(image, duration=delay, include_color_table=True):
            self.file.write(chunk)
        self.count += 1

    def close(self) -> None:
        self.file.write(b";")  # GIF trailer
        self.file.close()


class _Mp4Sink:
    """H.264 in an MP4 container, frames piped to ffmpeg (imageio-ffmpeg)."""

    def __init__(self, path: Path, fps: float, size: tuple[int, int]) -> None:
        self.pipe = require_mp4().write_frames(
            str(path),
            size,
            fps=fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            quality=7,
            macro_block_size=1,
            output_params=["-preset", "veryfast"],  # 1.6x the default's speed for the same size here
            ffmpeg_log_level="error",
        )
        self.pipe.send(None)  # start ffmpeg

    def write(self, frame: np.ndarray) -> None:
        self.pipe.send(frame)

    def close(self) -> None:
        self.pipe.close()


def write_video(frames, path, fps: float, frame_skip: int = 1) -> Path:
    """Stream an iterable of frames (a generator holds none) to ``path``; see :class:`VideoWriter`."""
    with VideoWriter(path, fps=fps, frame_skip=frame_skip) as video:
        for frame in frames:
            video.append(frame)
    return video.path


def record_episode(
    env,
    policy,
    path,
    *,
    seed: int | None = 0,
    frame_skip: int = 1,
    fps: float | None = None,
    team_policy: bool = False,
    max_steps: int | None = None,
    progress: bool = False,
) -> dict:
    """Fly one episode of ``env`` (a :class:`~quadform_env.envs.FormationParallelEnv`) under
    ``policy`` and stream it to ``path``: the first state, every ``frame_skip``-th step and
    the last state.

    Args:
        env: the PettingZoo environment (any render mode).
        policy: anything with SB3's ``predict(obs, state, episode_start, deterministic)``,
            called on the (N, D) array of the followers' observations, or on (1, N D) when
            ``team_policy``; its ``bind(task)``, if it has one, is called with the env's task first.
        path: ``.gif`` or ``.mp4``.
        seed: reset seed.
        frame_skip, fps: as for :meth:`~quadform_env.envs.render.TeamRenderingMixin.start_video`.
        max_steps: stop after this many env steps (decisions: one per control step, or per
            ``action_period`` control steps; default: as many as the episode can take).
        progress: a tqdm bar on stderr.

    Returns:
        ``{"path", "steps", "frames", "seconds", "end"}``: ``steps`` env steps, ``seconds`` of
        flight (the team's clock: ``steps`` × the decision period unless the episode ended
        within a held decision), ``end`` the termination reason, ``"truncated"`` or
        ``"max_steps"``.
    """
    check_frame_skip(frame_skip)
    if max_steps is not None and (isinstance(max_steps, bool) or int(max_steps) != max_steps or max_steps < 1):
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    decisions = -(-env.max_cycles // env.task.action_period)  # env steps in a full episode
    total = decisions if max_steps is None else min(int(max_steps), decisions)
    observations, _ = env.reset(seed=seed)
    bind = getattr(policy, "bind", None)
    if callable(bind):  # a policy that depends on the scenario (e.g. its control period) adapts to it
        bind(env.task)
    video = env.start_video(path, fps=fps, frame_skip=frame_skip)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, unit="step", desc=f"video {Path(path).name}", dynamic_ncols=True)
    n = len(env.possible_agents)
    state, episode_start, steps, end = None, np.ones(1 if team_policy else n, dtype=bool), 0, "max_steps"
    try:
        while env.agents and steps < total:
            obs = np.stack([observations[a] for a in env.possible_agents])
            actions, state = policy.predict(obs.reshape(1, -1) if team_policy else obs, state, episode_start, True)
            episode_start[:] = False
            size = env.task.action_size  # the predict() layout of each kind of policy
            expected = (1, size * n) if team_policy else (n, size)
            actions = check_actions(actions, expected, "the policy's actions").reshape(n, size)
            observations, _, terminations, truncations, infos = env.step(
                dict(zip(env.possible_agents, actions, strict=True))
            )
            steps += 1
            if bar is not None:
                bar.update(1)
            if any(terminations.values()):
                end = next(iter(infos.values()))["termination"] or "terminated"
            elif any(truncations.values()):
                end = "truncated"
        env._write_last_video_frame()  # the episode's last state, even between two due frames
    finally:
        if bar is not None:
            bar.close()
        written = video.frames_written
        env.stop_video()
    return {
        "path": Path(path),
        "steps": steps,
        "frames": written,
        "seconds": float(env.task.team.time[0]),
        "end": end,
    }
