"""3-D views of a team and its formation slots; episodes saved as GIF or MP4."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np

from quadform_env.physics import layout as L
from quadform_env.sim.scenario import Scenario

RENDER_MODES = ("human", "rgb_array")


class TeamRenderer:
    """Draws one team: followers (coloured), leader (black star), slots around the leader
    (red rings), communication links (grey) and a short trail of each agent.

    The view follows the leader with a fixed half-width; the z axis is drawn inverted
    (the paper's z points down), so "up" on the screen is up in the world.

    Args:
        scenario: the team's scenario (formation and topology are drawn).
        mode: ``rgb_array`` (``render`` returns an (H, W, 3) uint8 image) or ``human``
            (a matplotlib window, updated in place; ``render`` returns ``None``).
        size: image size in pixels (width, height).
        trail: number of past positions drawn per agent.
    """

    def __init__(self, scenario: Scenario, mode: str = "rgb_array", size=(480, 400), trail: int = 60) -> None:
        if mode not in RENDER_MODES:
            raise ValueError(f"unknown render mode {mode!r}; choose one of {list(RENDER_MODES)}")
        self.scenario = scenario
        self.mode = mode
        self.size = (int(size[0]), int(size[1]))
        self.trail: deque = deque(maxlen=max(1, int(trail)))
        extent = np.abs(scenario.formation.offsets).max() if scenario.num_followers else 1.0
        self.half_width = 1.5 * float(extent) + 0.5
        topology = scenario.topology
        rows, cols = topology.adjacency.nonzero()
        keep = rows < cols if not topology.directed else np.ones(rows.size, dtype=bool)
        self.links = np.stack([rows[keep], cols[keep]], axis=1)
        self.informed = np.flatnonzero(topology.leader_access > 0)
        self._figure = None
        self._axes = None

    def reset(self) -> None:
        self.trail.clear()

    def render(self, team_state: np.ndarray, time: float) -> np.ndarray | None:
        """Draw ``team_state`` (N + 1, 14) at ``time`` [s]."""
        positions = np.asarray(team_state)[:, L.POSITION]
        self.trail.append(positions.copy())
        fig, ax = self._canvas()
        ax.cla()
        n = self.scenario.num_followers
        leader = positions[-1]
        colours = [f"C{i % 10}" for i in range(n)]
        history = np.array(self.trail)
        for i in range(n + 1):
            colour = "black" if i == n else colours[i]
            ax.plot(history[:, i, 0], history[:, i, 1], history[:, i, 2], color=colour, lw=0.8, alpha=0.6)
        for i, j in self.links:
            segment = positions[[i, j]]
            ax.plot(segment[:, 0], segment[:, 1], segment[:, 2], color="0.6", lw=0.6)
        for i in self.informed:
            segment = positions[[i, n]]
            ax.plot(segment[:, 0], segment[:, 1], segment[:, 2], color="0.3", lw=0.6, ls="--")
        slots = leader + self.scenario.formation.offsets
        ax.scatter(slots[:, 0], slots[:, 1], slots[:, 2], facecolors="none", edgecolors="red", s=50)
        ax.scatter(positions[:n, 0], positions[:n, 1], positions[:n, 2], c=colours, s=25, depthshade=False)
        ax.scatter(*leader, color="black", marker="*", s=90, depthshade=False)
        w = self.half_width
        ax.set_xlim(leader[0] - w, leader[0] + w)
        ax.set_ylim(leader[1] - w, leader[1] + w)
        ax.set_zlim(leader[2] + w, leader[2] - w)  # inverted: z points down
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m] (down)")
        error = np.linalg.norm(positions[:n] - slots, axis=1).max() if n else 0.0
        ax.set_title(f"t = {time:6.2f} s   max slot error {error:.3f} m", fontsize=9)
        if self.mode == "human":
            fig.canvas.draw_idle()
            fig.canvas.flush_events()
            return None
        fig.canvas.draw()
        image = np.asarray(fig.canvas.buffer_rgba())[..., :3]
        return np.ascontiguousarray(image)

    def _canvas(self):
        if self._figure is None:
            dpi = 80
            figsize = (self.size[0] / dpi, self.size[1] / dpi)
            if self.mode == "human":
                import matplotlib.pyplot as plt

                plt.ion()
                self._figure = plt.figure(figsize=figsize, dpi=dpi)
            else:
                from matplotlib.backends.backend_agg import FigureCanvasAgg
                from matplotlib.figure import Figure

                self._figure = Figure(figsize=figsize, dpi=dpi)
                FigureCanvasAgg(self._figure)
            self._axes = self._figure.add_subplot(projection="3d")
            self._figure.subplots_adjust(left=0.0, right=0.95, bottom=0.02, top=0.95)
        return self._figure, self._axes

    def close(self) -> None:
        if self._figure is not None and self.mode == "human":
            import matplotlib.pyplot as plt

            plt.close(self._figure)
        self._figure = None
        self._axes = None


class TeamRenderingMixin:
    """Rendering for environments over ``self.task`` (team 0) with a ``render_mode``: frames
    of ``rgb_array`` renders are kept since the last reset, for :meth:`save_video`."""

    _renderer: TeamRenderer | None = None
    _frames: list

    def render(self):
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self._renderer is None:
            self._renderer = TeamRenderer(self.task.scenario, self.render_mode)
        frame = self._renderer.render(self.task.team.state[0], float(self.task.team.time[0]))
        if frame is not None:
            self._frames.append(frame)
        return frame

    def _reset_rendering(self) -> None:
        if self._renderer is not None:
            self._renderer.reset()
        self._frames = []

    def save_video(self, path, fps: float | None = None) -> Path:
        """Write the frames rendered since the last reset (``rgb_array`` mode) as GIF or MP4."""
        if not getattr(self, "_frames", None):
            raise RuntimeError("no frames recorded: create the env with render_mode='rgb_array' and call render()")
        return save_video(self._frames, path, fps or self.metadata["render_fps"])

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_renderer"] = None  # a matplotlib figure does not pickle; it is rebuilt on demand
        return state


def save_video(frames, path: str | Path, fps: float = 20.0) -> Path:
    """Write RGB frames (each (H, W, 3) uint8) to ``path``: ``.gif`` (Pillow, always
    available with matplotlib) or ``.mp4`` (needs ``imageio`` with ``imageio-ffmpeg``)."""
    path = Path(path)
    frames = [np.asarray(f, dtype=np.uint8) for f in frames]
    if not frames:
        raise ValueError("no frames to save")
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    if suffix == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000.0 / fps), loop=0)
        return path
    if suffix == ".mp4":
        try:
            import imageio.v2 as imageio
        except ImportError as error:  # pragma: no cover - optional dependency
            raise RuntimeError(
                "saving MP4 needs imageio and imageio-ffmpeg: pip install 'quadform-env[video]'"
            ) from error
        imageio.mimwrite(path, frames, fps=fps)
        return path
    raise ValueError(f"unknown video format {suffix!r}: use .gif or .mp4")
