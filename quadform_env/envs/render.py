r"""3-D perspective views of a team and its formation slots, drawn with pygame (SDL).

One :class:`TeamRenderer` draws a frame of one team into an off-screen surface: a ground
grid that scrolls with the leader, the agents' shadows, a trail of each agent, the
communication links, the formation slots (rings in the colour of the follower that owns
them) and the quadrotors with their attitude (arms along the body axes, front rotors solid,
rear rotors light), and in a world with obstacles the obstacles (vertical cylinders as pillars
from the ground grid up, spheres as discs) with the team's least clearance. ``rgb_array``
returns the frame as an (H, W, 3) uint8 array; ``human``
shows it in a window. Nothing is kept between frames but the trail.

**Frames.** The paper's world frame has z pointing down (x, y, z = north, east, down); the
camera's up vector is −z, so up on the screen is up in the world. The camera follows the
leader: it looks at the leader from ``distance`` metres, at an azimuth measured about the
vertical from +x towards +y and an elevation above the horizon. A world point p is seen at

.. math::

    q = B\,(p - e), \qquad
    u = \tfrac{W}{2} + f\,\frac{q_1}{q_3}, \qquad
    v = \tfrac{H}{2} - f\,\frac{q_2}{q_3}, \qquad
    f = \frac{H / 2}{\tan(\mathrm{fov}/2)}

with e the eye, B the rows (right, up, forward) of the camera and (u, v) in pixels; points
closer than 0.05 m in front of the eye are clipped.

Why pygame: it is what Gymnasium's and PettingZoo's own renderers draw with (their
``classic-control`` and MPE extras), it renders headless into memory with no display and
in a window with the same code, and a frame of the paper's team at 640×480 takes a few
milliseconds (``quadform bench``, section ``render``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from quadform_env.extras import require
from quadform_env.physics import layout as L
from quadform_env.sim.scenario import Scenario

RENDER_MODES = ("human", "rgb_array")
DEFAULT_SIZE = (640, 480)

#: Follower colours (Matplotlib's tab10 without its grey, which links use); follower i
#: and its slot get colour ``i mod 9``.
FOLLOWER_COLOURS = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
)
LEADER_COLOUR = (25, 25, 25)
BACKGROUND = (246, 247, 249)
GRID_COLOUR = (186, 192, 201)
SHADOW_COLOUR = (222, 225, 230)
LINK_COLOUR = (160, 160, 160)
LEADER_LINK_COLOUR = (90, 90, 90)
ARM_COLOUR = (60, 60, 60)
TEXT_COLOUR = (35, 35, 35)
OBSTACLE_COLOUR = (176, 142, 110, 110)  # translucent: the team shows through
OBSTACLE_EDGE = (120, 92, 66)

NEAR_PLANE = 0.05  # m
ARM_LENGTH = 0.22  # m, centre to rotor hub (drawn, not a model parameter)
ROTOR_RADIUS = 0.085  # m
SLOT_RADIUS = 0.16  # m
SHADOW_RADIUS = 0.2  # m
TRAIL_POINTS = 90  # points drawn per trail (recorded ones are thinned)
DETAILED_TEAM_MAX = 24  # larger teams are drawn as discs, without rotors and labels


def follower_colour(index: int) -> tuple[int, int, int]:
    """RGB colour of follower ``index`` and of its slot."""
    return FOLLOWER_COLOURS[index % len(FOLLOWER_COLOURS)]


def import_pygame():
    """pygame, imported quietly (no banner), with its ``gfxdraw`` submodule."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    require("pygame.gfxdraw", "rendering", "pip install pygame")
    return require("pygame", "rendering", "pip install pygame")


def rotation_matrices(angles: np.ndarray) -> np.ndarray:
    r"""Body-to-world rotations of Euler angles (φ, θ, ψ), shape (K, 3) → (K, 3, 3).

    .. math:: R = R_z(ψ)\,R_y(θ)\,R_x(φ)

    Its third column is the thrust direction a of the model (eq. 3); the first two are the
    body x (front) and y axes [unitless].
    """
    phi, theta, psi = np.asarray(angles, dtype=np.float64).T
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    rot = np.empty((phi.size, 3, 3))
    rot[:, 0, 0] = ct * cp
    rot[:, 0, 1] = sf * st * cp - cf * sp
    rot[:, 0, 2] = cf * st * cp + sf * sp
    rot[:, 1, 0] = ct * sp
    rot[:, 1, 1] = sf * st * sp + cf * cp
    rot[:, 1, 2] = cf * st * sp - sf * cp
    rot[:, 2, 0] = -st
    rot[:, 2, 1] = sf * ct
    rot[:, 2, 2] = cf * ct
    return rot


@dataclass(frozen=True)
class Camera:
    """A perspective camera that follows the leader.

    Attributes:
        azimuth_deg: direction from the leader to the eye, about the vertical, from +x
            towards +y [deg].
        elevation_deg: height of the eye above the leader's horizon [deg], in (−89, 89).
        distance: eye to leader [m]; ``None`` zooms to frame the slots and the followers
            (at most 2.5 times as far as for the slots alone, easing over ``zoom_time``).
        zoom_time: time constant of the automatic zoom [s] of simulated time.
        fov_deg: vertical field of view [deg], in (5, 150).
    """

    azimuth_deg: float = 125.0
    elevation_deg: float = 22.0
    distance: float | None = None
    fov_deg: float = 45.0
    zoom_time: float = 1.0

    def __post_init__(self) -> None:
        if not -89.0 < self.elevation_deg < 89.0:
            raise ValueError(f"Camera elevation_deg must lie in (-89, 89), got {self.elevation_deg}")
        if not self.zoom_time > 0.0:
            raise ValueError(f"Camera zoom_time must be > 0 s, got {self.zoom_time}")
        if not 5.0 < self.fov_deg < 150.0:
            raise ValueError(f"Camera fov_deg must lie in (5, 150), got {self.fov_deg}")
        if self.distance is not None and not self.distance > NEAR_PLANE:
            raise ValueError(f"Camera distance must be > {NEAR_PLANE} m, got {self.distance}")

    def basis(self) -> np.ndarray:
        """Rows (right, up, forward) of the camera in the world frame (z down), (3, 3)."""
        az, el = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        forward = -np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el)])
        world_up = np.array([0.0, 0.0, -1.0])
        right = np.cross(forward, world_up)
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        return np.stack([right, up, forward])


class TeamRenderer:
    """Draws one team of a scenario; see the module docstring for what a frame shows.

    Args:
        scenario: the team's scenario (formation, topology and control period are used).
        mode: ``rgb_array`` (frames as arrays) or ``human`` (a window; frames as arrays too).
        size: (width, height) of a frame in pixels, each ≥ 64.
        trail_seconds: length of the drawn trails [s] (0 for none).
        camera: the view (default :class:`Camera`).
        realtime: in ``human`` mode, play in real time (:meth:`due`): wait when ahead of the
            clock, drop frames when behind (off with SDL's ``dummy`` video driver).
    """

    def __init__(
        self,
        scenario: Scenario,
        mode: str = "rgb_array",
        size: tuple[int, int] = DEFAULT_SIZE,
        trail_seconds: float = 4.0,
        camera: Camera | None = None,
        realtime: bool = True,
    ) -> None:
        if mode not in RENDER_MODES:
            raise ValueError(f"unknown render mode {mode!r}; choose one of {list(RENDER_MODES)}")
        width, height = (int(v) for v in size)
        if width < 64 or height < 64:
            raise ValueError(f"render size must be at least 64 x 64 pixels, got {width} x {height}")
        if not trail_seconds >= 0.0:
            raise ValueError(f"trail_seconds must be >= 0, got {trail_seconds}")
        self.pygame = import_pygame()
        self.scenario = scenario
        self.mode = mode
        self.size = (width, height)
        self.camera = camera or Camera()
        self.realtime = realtime
        self.num_followers = scenario.num_followers
        self.offsets = np.asarray(scenario.formation.offsets, dtype=np.float64)
        extent = float(np.linalg.norm(self.offsets, axis=1).max())
        self.extent = max(extent, 0.5)
        half_fov = math.radians(self.camera.fov_deg) / 2
        self._tan_half_fov = math.tan(half_fov)
        self.distance = self.camera.distance or self._framing_distance(0.0)
        self._zoom_time = None  # simulated time of the last zoom update
        self.focal = (height / 2) / math.tan(half_fov)
        self.basis = self.camera.basis()
        self.grid_drop = max(float(self.offsets[:, 2].max()), 0.0) + 0.8 * self.extent  # grid below the lowest slot
        self.grid_spacing = _nice_step(self.extent)
        topology = scenario.topology
        rows, cols = topology.adjacency.nonzero()
        keep = rows < cols if not topology.directed else np.ones(rows.size, dtype=bool)
        self.links = np.stack([rows[keep], cols[keep]], axis=1).astype(np.int64)
        self.informed = np.flatnonzero(np.asarray(topology.leader_access) > 0)
        self.detailed = self.num_followers <= DETAILED_TEAM_MAX
        self.colours = [follower_colour(i) for i in range(self.num_followers)] + [LEADER_COLOUR]
        capacity = max(2, math.ceil(trail_seconds / scenario.control_period) + 2) if trail_seconds > 0 else 0
        self.trail_seconds = float(trail_seconds)
        self._trail = np.zeros((capacity, self.num_followers + 1, 3))
        self._trail_time = np.full(capacity, -np.inf)
        self._trail_head = 0
        self._trail_count = 0
        # Drawn at 32 bits (pygame's antialiased lines misbehave on 24-bit surfaces), blitted to
        # 24-bit R, G, B bytes for frames (one SDL conversion and a memcpy).
        self.surface = self.pygame.Surface(self.size)
        self._rgb = self.pygame.Surface(self.size, 0, 24, (0xFF, 0xFF00, 0xFF0000, 0))
        self.pygame.font.init()
        self._font = self.pygame.font.Font(None, 20)
        self._small_font = self.pygame.font.Font(None, 17)
        self._labels = [self._small_font.render(str(i), True, self.colours[i]) for i in range(self.num_followers)]
        self._labels.append(self._small_font.render("L", True, LEADER_COLOUR))
        self._legend = self._small_font.render(
            "rings: slots    grey: links    dashed: hears the leader", True, TEXT_COLOUR
        )
        self._axis_labels = [self._small_font.render(name, True, colour) for name, _, colour in _AXES]
        self._grid_shades = [_blend(GRID_COLOUR, BACKGROUND, k / 12) for k in range(12)]
        self._trail_fades = (0.8, 0.6, 0.4)  # oldest piece first
        self._trail_shades = [[_blend(c, BACKGROUND, f) for f in self._trail_fades] for c in self.colours]
        self._light = [_blend(c, BACKGROUND, 0.55) for c in self.colours]
        self._circle = np.stack([np.cos(np.linspace(0, 2 * np.pi, 16, endpoint=False)),
                                 np.sin(np.linspace(0, 2 * np.pi, 16, endpoint=False))], axis=1)  # fmt: skip
        self._window = None
        self._anchor = None  # (wall clock, simulated time) of real-time playback
        self._last_shown = 0.0
        self._window_closed = False

    # ------------------------------------------------------------------ trail
    def reset(self) -> None:
        """Forget the trail and the zoom (a new episode)."""
        self._zoom_time = None
        self._trail_count = 0
        self._trail_time[:] = -np.inf

    def record(self, team_state: np.ndarray, time: float) -> None:
        """Add the positions of ``team_state`` (N + 1, 14) at ``time`` [s] to the trail; a
        second call at the same time replaces the first."""
        if self._trail.shape[0] == 0:
            return
        positions = np.asarray(team_state)[:, L.POSITION]
        last = (self._trail_head - 1) % self._trail.shape[0]
        if self._trail_count and self._trail_time[last] == time:
            self._trail[last] = positions
            return
        self._trail[self._trail_head] = positions
        self._trail_time[self._trail_head] = time
        self._trail_head = (self._trail_head + 1) % self._trail.shape[0]
        self._trail_count = min(self._trail_count + 1, self._trail.shape[0])

    def trail(self, time: float) -> np.ndarray:
        """Recorded positions of the last ``trail_seconds`` before ``time``, oldest first, (T, N + 1, 3)."""
        if self._trail_count == 0:
            return np.zeros((0, self.num_followers + 1, 3))
        capacity = self._trail.shape[0]
        order = (self._trail_head - self._trail_count + np.arange(self._trail_count)) % capacity
        recent = self._trail_time[order] >= time - self.trail_seconds - 1e-9
        return self._trail[order[recent]]

    # ------------------------------------------------------------------- zoom
    def _framing_distance(self, spread: float) -> float:
        """Eye distance [m] that frames the slots and followers up to ``spread`` m from the leader."""
        slots = 1.8 * self.extent + 0.8
        radius = min(max(slots, spread + 0.5), 2.5 * slots)
        return radius / self._tan_half_fov

    def _zoom(self, positions: np.ndarray, time: float) -> None:
        if self.camera.distance is not None:
            return
        spread = float(np.linalg.norm(positions[:-1] - positions[-1], axis=1).max())
        target = self._framing_distance(spread)
        if self._zoom_time is None or time < self._zoom_time:
            self.distance = target
        else:
            ease = 1.0 - math.exp(-(time - self._zoom_time) / self.camera.zoom_time)
            self.distance += ease * (target - self.distance)
        self._zoom_time = time

    # ------------------------------------------------------------- projection
    def eye(self, target: np.ndarray) -> np.ndarray:
        """Camera position [m] when looking at ``target`` (3,)."""
        return np.asarray(target, dtype=np.float64) - self.distance * self.basis[2]

    def to_camera(self, points: np.ndarray, eye: np.ndarray) -> np.ndarray:
        """World points (..., 3) in camera coordinates (right, up, depth) [m]."""
        return (np.asarray(points) - eye) @ self.basis.T

    def project(self, points: np.ndarray, eye: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (..., 2) and depths (...) [m] of world points (..., 3); points
        behind the near plane get NaN pixels."""
        cam = self.to_camera(points, eye)
        depth = cam[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(depth > NEAR_PLANE, self.focal / depth, np.nan)
        pixels = np.stack([self.size[0] / 2 + cam[..., 0] * scale, self.size[1] / 2 - cam[..., 1] * scale], axis=-1)
        return pixels, depth

    def _project_segments(self, starts: np.ndarray, ends: np.ndarray, eye: np.ndarray):
        """Segments (K, 3) → pixel segments (K', 2, 2) clipped at the near plane, and the
        mask (K,) of the K' kept."""
        a, b = self.to_camera(starts, eye), self.to_camera(ends, eye)
        keep = (a[:, 2] > NEAR_PLANE) | (b[:, 2] > NEAR_PLANE)
        a, b = a[keep], b[keep]
        for p, q in ((a, b), (b, a)):
            behind = p[:, 2] <= NEAR_PLANE
            if behind.any():
                w = (NEAR_PLANE - p[behind, 2]) / (q[behind, 2] - p[behind, 2])
                p[behind] += w[:, None] * (q[behind] - p[behind])
        cam = np.stack([a, b], axis=1)
        scale = self.focal / cam[..., 2]
        pixels = np.stack([self.size[0] / 2 + cam[..., 0] * scale, self.size[1] / 2 - cam[..., 1] * scale], axis=-1)
        return pixels, keep

    def _lines(self, segments: np.ndarray, colours, antialiased: bool = True) -> None:
        """Pixel segments (K, 2, 2), clipped to the frame; ``colours`` one or (K,)."""
        segments, keep = _clip_segments(segments, self.size)
        single = isinstance(colours, tuple)
        colours = colours if single else [c for c, k in zip(colours, keep, strict=True) if k]
        draw = self.pygame.draw.aaline if antialiased else self.pygame.draw.line
        for k, (p, q) in enumerate(segments.tolist()):
            draw(self.surface, colours if single else colours[k], p, q)

    # ------------------------------------------------------------------ frame
    def draw(self, team_state: np.ndarray, time: float, obstacles=None) -> None:
        """Draw ``team_state`` (N + 1, 14), the leader last, at ``time`` [s] into :attr:`surface`;
        ``obstacles``: ``(centres (M, 3) now, radii (M,), cylinder flags (M,))`` or None."""
        state = np.asarray(team_state, dtype=np.float64)
        positions = state[:, L.POSITION]
        n = self.num_followers
        leader = positions[n]
        self._zoom(positions, time)
        eye = self.eye(leader)
        self.surface.fill(BACKGROUND)
        ground = leader[2] + self.grid_drop
        self._draw_grid(leader, ground, eye)
        self._draw_shadows(positions, ground, eye)
        clearance = None
        if obstacles is not None:
            clearance = self._draw_obstacles(positions[:n], obstacles, leader, ground, eye)
        self._draw_trails(time, eye)
        self._draw_links(positions, eye)
        slots = leader + self.offsets
        self._draw_slots(slots, eye)
        self._draw_agents(state, eye)
        error = float(np.linalg.norm(positions[:n] - slots, axis=1).max())
        self._draw_text(time, error, leader, clearance)
        self._draw_axes()

    def frame(self) -> np.ndarray:
        """The last drawn frame as a new (H, W, 3) uint8 array."""
        width, height = self.size
        self._rgb.blit(self.surface, (0, 0))
        buffer = np.frombuffer(self._rgb.get_buffer(), np.uint8).reshape(height, self._rgb.get_pitch())
        return buffer[:, : 3 * width].reshape(height, width, 3).copy()

    def render(self, team_state: np.ndarray, time: float) -> np.ndarray:
        """Record, draw and return the frame (:meth:`record`, :meth:`draw`, :meth:`frame`)."""
        self.record(team_state, time)
        self.draw(team_state, time)
        return self.frame()

    # ----------------------------------------------------------------- window
    def due(self, time: float) -> bool:
        """Whether a window frame of simulated ``time`` [s] is due for real-time playback:
        waits if it is early; ``False`` (drop it) if playback is more than a frame behind and
        a frame was shown in the last 0.1 s. When drawing cannot keep up for 0.25 s, playback
        restarts from now (slow motion rather than a frozen window)."""
        import time as clock

        if not self.realtime or self._window is None or self.pygame.display.get_driver() == "dummy":
            return True  # (the first frame opens the window)
        now = clock.monotonic()
        if self._anchor is None or time < self._anchor[1]:
            self._anchor = (now, time)
        behind = now - (self._anchor[0] + time - self._anchor[1])
        if behind > 0.25:
            self._anchor = (now, time)
        elif behind > 1 / 30 and now - self._last_shown < 0.1:
            return False
        elif behind < 0:
            clock.sleep(-behind)
        return True

    def show(self) -> None:
        """Show the last drawn frame in a window (opened on first use). A closed window
        stays closed; the environment keeps running."""
        import time as clock

        pg = self.pygame
        if self._window_closed:
            return
        if self._window is None:
            try:
                pg.display.init()
                self._window = pg.display.set_mode(self.size)
            except pg.error as error:
                raise RuntimeError(
                    f"render_mode='human' needs a display ({error}); use render_mode='rgb_array', or set "
                    "SDL_VIDEODRIVER=dummy to run headless"
                ) from error
            pg.display.set_caption(f"quadform: {self.scenario.name}")
        for event in pg.event.get():
            if event.type == pg.QUIT:
                self._close_window()
                self._window_closed = True
                return
        self._window.blit(self.surface, (0, 0))
        pg.display.flip()
        self._last_shown = clock.monotonic()

    def window_surface(self):
        """The window's surface (``None`` before :meth:`show` or after closing)."""
        return self._window

    def _close_window(self) -> None:
        if self._window is not None:
            self.pygame.display.quit()
            self._window = None

    def close(self) -> None:
        """Close the window, if any."""
        self._close_window()

    # ---------------------------------------------------------------- layers
    def _draw_grid(self, leader: np.ndarray, ground: float, eye: np.ndarray) -> None:
        """Lines every ``grid_spacing`` metres (fixed in the world) within the camera distance of
        the leader (times 0.8), on a horizontal plane ``grid_drop`` below it, fading with the distance."""
        step, radius = self.grid_spacing, 0.8 * self.distance
        starts, ends, fades = [], [], []
        for axis in (0, 1):
            lines = np.arange(math.ceil((leader[axis] - radius) / step), math.floor((leader[axis] + radius) / step) + 1)
            offset = lines * step - leader[axis]
            half = np.sqrt(np.maximum(radius**2 - offset**2, 0.0))
            start = np.empty((lines.size, 3))
            start[:, axis] = lines * step
            start[:, 1 - axis] = leader[1 - axis] - half
            start[:, 2] = ground
            end = start.copy()
            end[:, 1 - axis] = leader[1 - axis] + half
            starts.append(start)
            ends.append(end)
            fades.append(np.abs(offset) / radius)
        segments, keep = self._project_segments(np.vstack(starts), np.vstack(ends), eye)
        shades = len(self._grid_shades)
        levels = np.minimum((np.concatenate(fades)[keep] ** 2 * shades).astype(int), shades - 1)
        self._lines(segments, [self._grid_shades[k] for k in levels], antialiased=False)

    def _draw_shadows(self, positions: np.ndarray, ground: float, eye: np.ndarray) -> None:
        gfx = self.pygame.gfxdraw
        above = positions[:, 2] < ground
        if not above.any():
            return
        feet = positions[above].copy()
        feet[:, 2] = ground
        ring = np.zeros((self._circle.shape[0], 3))
        ring[:, :2] = SHADOW_RADIUS * self._circle
        polygons, _ = self.project(feet[:, None, :] + ring[None], eye)
        for polygon in polygons[self._on_frame(polygons)].tolist():
            gfx.filled_polygon(self.surface, polygon, SHADOW_COLOUR)
            gfx.aapolygon(self.surface, polygon, SHADOW_COLOUR)
        drops, _ = self._project_segments(positions[above], feet, eye)
        self._lines(drops, SHADOW_COLOUR)

    def _draw_trails(self, time: float, eye: np.ndarray) -> None:
        """Each agent's recent path in its colour, older parts lighter."""
        trail = self.trail(time)
        if trail.shape[0] < 2:
            return
        stride = max(1, math.ceil(trail.shape[0] / TRAIL_POINTS))
        trail = trail[::-1][::stride][::-1]  # keeps the newest point
        pixels, _ = self.project(trail, eye)  # (T, N + 1, 2)
        bounds = self._on_frame(pixels.transpose(1, 0, 2))  # per agent
        edges = np.linspace(0, trail.shape[0] - 1, len(self._trail_fades) + 1).round().astype(int)
        for agent in range(trail.shape[1]):
            path = pixels[:, agent]
            for c in range(len(self._trail_fades)):
                piece = path[edges[c] : edges[c + 1] + 1]  # pieces share their end points: no gaps
                if piece.shape[0] < 2:
                    continue
                shade = self._trail_shades[agent][c]
                if bounds[agent]:
                    self.pygame.draw.aalines(self.surface, shade, False, piece.tolist())
                else:  # near or behind the camera: clip segment by segment
                    self._lines(np.stack([piece[:-1], piece[1:]], axis=1), shade)

    def _draw_links(self, positions: np.ndarray, eye: np.ndarray) -> None:
        """Follower-follower links in grey; dashed dark lines to the leader from the followers that hear it."""
        if self.links.size:
            segments, _ = self._project_segments(positions[self.links[:, 0]], positions[self.links[:, 1]], eye)
            self._lines(segments, LINK_COLOUR)
        if self.informed.size:
            k = np.linspace(0.0, 1.0, 13)
            points = (
                positions[self.informed][:, None, :]
                + k[None, :, None] * (positions[self.num_followers] - positions[self.informed])[:, None, :]
            )
            segments, _ = self._project_segments(points[:, 0:-1:2].reshape(-1, 3), points[:, 1::2].reshape(-1, 3), eye)
            self._lines(segments, LEADER_LINK_COLOUR)

    def _draw_slots(self, slots: np.ndarray, eye: np.ndarray) -> None:
        """A double horizontal ring around each slot, in its follower's colour."""
        rings = np.zeros((2, self._circle.shape[0], 3))
        rings[0, :, :2] = SLOT_RADIUS * self._circle
        rings[1, :, :2] = 0.8 * SLOT_RADIUS * self._circle
        polygons, _ = self.project(slots[:, None, None, :] + rings[None], eye)  # (N, 2, 16, 2)
        visible = self._on_frame(polygons.reshape(len(slots), -1, 2))
        for i in np.flatnonzero(visible):
            for ring in polygons[i].tolist():
                self.pygame.draw.aalines(self.surface, self.colours[i], True, ring)

    def _on_frame(self, polygons: np.ndarray) -> np.ndarray:
        """Which pixel polygons (..., K, 2) are finite and within a frame's width of the frame (...)."""
        inside = np.isfinite(polygons) & (polygons > -self.size[0]) & (polygons < 2 * np.array(self.size))
        return inside.all(axis=(-2, -1))

    def _draw_agents(self, state: np.ndarray, eye: np.ndarray) -> None:
        """Quadrotors far to near: arms along the body diagonals, rotor discs in the body plane
        (front ones solid), the body, and the agent's label."""
        gfx = self.pygame.gfxdraw
        positions = state[:, L.POSITION]
        centres, depths = self.project(positions, eye)
        visible = (depths > 4 * NEAR_PLANE) & self._on_frame(centres[:, None, :])
        order = [i for i in np.argsort(-depths) if visible[i]]
        if not self.detailed:
            radii = np.maximum(2, self.focal * 0.12 / np.maximum(depths, NEAR_PLANE)).astype(int)
            for i in order:
                x, y = int(centres[i, 0]), int(centres[i, 1])
                gfx.filled_circle(self.surface, x, y, radii[i], self.colours[i])
                gfx.aacircle(self.surface, x, y, radii[i], self.colours[i])
            return
        rot = rotation_matrices(state[:, L.ATTITUDE])  # (A, 3, 3)
        hubs = positions[:, None, :] + ARM_LENGTH * np.einsum("aij,hj->ahi", rot, _ARM_DIRECTIONS)  # (A, 4, 3)
        ring = ROTOR_RADIUS * np.einsum("aij,kj->aki", rot[:, :, :2], self._circle)  # (A, 16, 3)
        discs, _ = self.project(hubs[:, :, None, :] + ring[:, None], eye)  # (A, 4, 16, 2)
        hub_px, _ = self.project(hubs, eye)  # (A, 4, 2)
        arms = hub_px - centres[:, None, :]
        length = np.maximum(np.linalg.norm(arms, axis=-1, keepdims=True), 1e-6)
        width = np.maximum(1.5, self.focal * 0.022 / np.maximum(depths, NEAR_PLANE))[:, None, None]
        normal = np.stack([-arms[..., 1], arms[..., 0]], axis=-1) * (0.5 * width / length)
        base = centres[:, None, :]
        corners = np.stack([base + normal, hub_px + normal, hub_px - normal, base - normal], axis=2)  # (A, 4, 4, 2)
        sane = self._on_frame(corners.reshape(len(state), -1, 2)) & self._on_frame(discs.reshape(len(state), -1, 2))
        bodies = np.maximum(2, self.focal * 0.045 / np.maximum(depths, NEAR_PLANE)).astype(int)
        labels_at = self.focal * 0.5 * ARM_LENGTH / np.maximum(depths, NEAR_PLANE)
        corners_list, discs_list = corners.tolist(), discs.tolist()
        for i in order:
            colour = self.colours[i]
            if sane[i]:
                for arm in corners_list[i]:
                    gfx.filled_polygon(self.surface, arm, ARM_COLOUR)
                    gfx.aapolygon(self.surface, arm, ARM_COLOUR)
                for h, disc in enumerate(discs_list[i]):  # hubs 0 and 1 lie on the +x (front) side
                    gfx.filled_polygon(self.surface, disc, colour if h < 2 else self._light[i])
                    gfx.aapolygon(self.surface, disc, colour)
            x, y, body = round(centres[i, 0]), round(centres[i, 1]), int(bodies[i])
            gfx.filled_circle(self.surface, x, y, body, colour)
            gfx.aacircle(self.surface, x, y, body, colour)
            label = self._labels[i]
            self.surface.blit(label, (x + body + labels_at[i], y - body - label.get_height()))

    def _draw_obstacles(self, followers, obstacles, leader, ground: float, eye) -> float:
        """Cylinders as pillars from the ground grid to 1.5 m above the leader, spheres as discs,
        nearest the camera last; returns the followers' least clearance [m]."""
        from quadform_env.sim.obstacles import surface_distance

        gfx = self.pygame.gfxdraw
        centers, radii, cylinders = (np.asarray(x) for x in obstacles)
        depth = self.to_camera(centers, eye)[:, 2]
        for k in np.argsort(-depth):
            if cylinders[k]:
                ring = np.zeros((self._circle.shape[0], 3))
                ring[:, :2] = radii[k] * self._circle
                bottom = np.array([centers[k, 0], centers[k, 1], ground]) + ring
                top = bottom.copy()
                top[:, 2] = leader[2] - 1.5
                pixels, _ = self.project(np.concatenate([bottom, top]), eye)
                if not np.all(np.isfinite(pixels)):
                    continue
                hull = _convex_hull(pixels)
                gfx.filled_polygon(self.surface, hull.tolist(), OBSTACLE_COLOUR)
                gfx.aapolygon(self.surface, hull.tolist(), OBSTACLE_EDGE)
                top_ring, _ = self.project(top, eye)
                gfx.aapolygon(self.surface, top_ring.tolist(), OBSTACLE_EDGE)
            else:
                pixel, d = self.project(centers[k], eye)
                if not (d > NEAR_PLANE and np.all(np.isfinite(pixel))):
                    continue
                radius = max(1, round(self.focal * radii[k] / d))
                x, y = (round(v) for v in pixel)
                if abs(x) > 4 * self.size[0] or abs(y) > 4 * self.size[1]:
                    continue
                gfx.filled_circle(self.surface, x, y, radius, OBSTACLE_COLOUR)
                gfx.aacircle(self.surface, x, y, radius, OBSTACLE_EDGE)
        return float(surface_distance(followers, centers, radii, cylinders).min())

    def _draw_text(self, time: float, error: float, leader: np.ndarray, clearance: float | None = None) -> None:
        lines = (
            f"t = {time:7.2f} s    max slot error {error:.3f} m"
            + ("" if clearance is None else f"    clearance {clearance:.2f} m"),
            f"leader altitude {-leader[2] + 0.0:.2f} m (z points down)",
        )
        for k, text in enumerate(lines):
            self.surface.blit(self._font.render(text, True, TEXT_COLOUR), (8, 6 + 18 * k))
        self.surface.blit(self._legend, (8, self.size[1] - self._legend.get_height() - 6))

    def _draw_axes(self) -> None:
        """A small triad of the world axes x, y and up (−z), without perspective."""
        origin = np.array([self.size[0] - 42.0, self.size[1] - 42.0])
        for (_, direction, colour), text in zip(_AXES, self._axis_labels, strict=True):
            cam = self.basis @ np.array(direction)
            tip = origin + 26.0 * np.array([cam[0], -cam[1]])
            self.pygame.draw.aaline(self.surface, colour, origin, tip)
            self.surface.blit(text, tip + 4.0 * np.array([cam[0], -cam[1]]) - np.array(text.get_size()) / 2)


_ARM_DIRECTIONS = np.array([[1, 1, 0], [1, -1, 0], [-1, -1, 0], [-1, 1, 0]], dtype=np.float64) / math.sqrt(2)
_AXES = (
    ("x", (1.0, 0.0, 0.0), (200, 40, 40)),
    ("y", (0.0, 1.0, 0.0), (40, 150, 40)),
    ("up", (0.0, 0.0, -1.0), (40, 70, 200)),
)


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull (K, 2) of pixel points (P, 2), counter-clockwise (Andrew's monotone chain)."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    pts = points[order].tolist()

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _blend(colour, background, amount: float) -> tuple[int, int, int]:
    """``colour`` moved ``amount`` (0…1) of the way towards ``background``."""
    return tuple(round(c + (b - c) * amount) for c, b in zip(colour, background, strict=True))


def _nice_step(extent: float) -> float:
    """A grid spacing of 1, 2 or 5 × 10^k near ``extent``."""
    power = 10.0 ** math.floor(math.log10(extent))
    for factor in (1.0, 2.0, 5.0, 10.0):
        if factor * power >= extent * 0.8:
            return factor * power
    return 10.0 * power


def _clip_segments(segments: np.ndarray, size: tuple[int, int], margin: float = 2.0):
    """Liang–Barsky clipping of pixel segments (K, 2, 2) to the frame grown by ``margin``;
    returns the clipped segments and the mask (K,) of those kept."""
    low_bound = -margin
    high_bound = np.array(size, dtype=np.float64) + margin
    inside = np.all((segments >= low_bound) & (segments <= high_bound), axis=(1, 2))
    if inside.all():
        return segments, inside
    keep = inside.copy()
    out = segments.copy()
    rest = np.flatnonzero(~inside & np.isfinite(segments).all(axis=(1, 2)))
    p, d = segments[rest, 0], segments[rest, 1] - segments[rest, 0]
    low, high = np.zeros(rest.size), np.ones(rest.size)
    ok = np.ones(rest.size, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis in (0, 1):
            for q, r in ((p[:, axis] - low_bound, -d[:, axis]), (high_bound[axis] - p[:, axis], d[:, axis])):
                # the part of the segment inside this edge: r t <= q
                ok &= (r != 0.0) | (q >= 0.0)
                t = q / r
                low = np.where(r < 0.0, np.maximum(low, t), low)
                high = np.where(r > 0.0, np.minimum(high, t), high)
    ok &= low <= high
    out[rest, 0] = p + low[:, None] * d
    out[rest, 1] = p + high[:, None] * d
    keep[rest] = ok
    return out[keep], keep


def obstacles_of(team, b: int):
    """``(centres, radii, cylinder flags)`` of team ``b``'s active obstacles now, or None."""
    obstacles = team.obstacles
    if obstacles is None:
        return None
    active = obstacles.active[b]
    centers = obstacles.centers(team.time)[b, active]
    return centers, obstacles.radius[b, active], obstacles.cylinder[b, active]


class TeamRenderingMixin:
    """Rendering and video for environments over ``self.task`` (team 0) with a
    ``render_mode``.

    ``render()`` draws the current state: an (H, W, 3) uint8 frame in ``rgb_array`` mode
    (nothing is kept: the caller owns it), the window in ``human`` mode (where ``step`` also
    refreshes it, in real time: see :meth:`TeamRenderer.due`). :meth:`start_video` streams
    frames to a GIF or MP4 file while the environment steps, whatever the render mode. The
    environment calls :meth:`_render_after_reset` and :meth:`_render_after_step`.
    """

    _renderer: TeamRenderer | None = None
    _video = None
    _render_key: int = 0  # counts resets and steps: a frame is drawn at most once per state
    _drawn_key: int = -1
    _has_state: bool = False  # reset() was called
    _render_options: dict | None = None

    def render(self):
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if not self._has_state:
            raise RuntimeError("render() before reset(): call reset() first")
        self._draw_current()
        if self.render_mode == "human":
            self._renderer.show()
            return None
        return self._renderer.frame()

    def configure_rendering(
        self, size: tuple[int, int] = DEFAULT_SIZE, camera: Camera | None = None, trail_seconds: float = 4.0
    ) -> None:
        """Frame size (width, height) [px], :class:`Camera` and trail length [s] of the frames
        to come (for ``render()`` and videos); see :class:`TeamRenderer`."""
        if self._video is not None:
            raise RuntimeError("configure_rendering() while a video is recorded: call stop_video() first")
        options = {"size": tuple(size), "camera": camera, "trail_seconds": trail_seconds}
        TeamRenderer(self.task.scenario, "rgb_array", **options).close()  # check the options now
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._render_options = options

    def start_video(self, path, fps: float | None = None, frame_skip: int = 1):
        """Stream a video of the episode(s) to come to ``path``: the current state (or the
        state after the next reset), then every ``frame_skip``-th control step, across
        resets, until :meth:`stop_video` or :meth:`close`. Frames are drawn only when
        written and none is held in memory; the render mode does not matter.

        Args:
            path: output file, ``.gif`` or ``.mp4`` (the ``video`` extra).
            fps: frames per second of the file (default: real time, ``render_fps / frame_skip``).
            frame_skip: write one frame every ``frame_skip`` control steps (an integer ≥ 1).

        Returns:
            The :class:`~quadform_env.envs.video.VideoWriter` (``frames_written`` counts).

        Gymnasium's wrappers (1.x) forward no attributes: on an env from ``gymnasium.make``
        call ``env.unwrapped.start_video(path)`` and ``env.unwrapped.stop_video()`` (or
        ``env.get_wrapper_attr("start_video")(path)``); the frames follow the steps taken
        through the wrappers.
        """
        from .video import VideoWriter, check_frame_skip

        if self._video is not None:
            raise RuntimeError("a video is already being recorded: call stop_video() first")
        check_frame_skip(frame_skip)
        fps = fps if fps is not None else self.metadata["render_fps"] / frame_skip
        renderer = self._get_renderer()
        self._video = VideoWriter(path, fps=fps, frame_skip=frame_skip, size=renderer.size)
        if self._has_state:
            self._offer_video_frame()
        return self._video

    def stop_video(self):
        """Finish the video started by :meth:`start_video`; returns its path (``None`` if none)."""
        video, self._video = self._video, None
        return None if video is None else video.close()

    # ----------------------------------------------------------------- hooks
    def _render_after_reset(self) -> None:
        self._has_state = True
        if self._renderer is not None:
            self._renderer.reset()
        self._render_after_step()

    def _render_after_step(self) -> None:
        self._render_key += 1
        if self.render_mode == "human":
            renderer = self._get_renderer()
            if renderer.due(float(self.task.team.time[0])):
                self._draw_current()
                renderer.show()
        if self._video is not None:
            self._offer_video_frame()
        if self._renderer is not None:  # keep the trail whole between drawn frames
            self._renderer.record(self.task.team.state[0], float(self.task.team.time[0]))

    def _write_last_video_frame(self) -> None:
        """Write the current state if :meth:`_offer_video_frame` skipped it (an episode's end)."""
        if self._video is not None and (self._video.frames_offered - 1) % self._video.frame_skip:
            self._draw_current()
            self._video.write(self._renderer.frame())

    def _offer_video_frame(self) -> None:
        if self._video.wants_next():
            self._draw_current()
            self._video.write(self._renderer.frame())

    def _get_renderer(self) -> TeamRenderer:
        if self._renderer is None:
            options = self._render_options or {}
            self._renderer = TeamRenderer(self.task.scenario, self.render_mode or "rgb_array", **options)
            self._drawn_key = -1
        return self._renderer

    def _draw_current(self) -> None:
        renderer = self._get_renderer()
        if self._drawn_key != self._render_key:
            team = self.task.team
            state, time = team.state[0], float(team.time[0])
            renderer.record(state, time)
            renderer.draw(state, time, obstacles_of(team, 0))
            self._drawn_key = self._render_key

    def close(self) -> None:
        self.stop_video()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_renderer"] = None  # pygame surfaces do not pickle; rebuilt on demand
        state["_video"] = None  # a copy never writes to the original's file
        return state
