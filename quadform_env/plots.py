"""Figures of recorded runs: the analogues of the paper's Figs. 4–8 and an error comparison."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from quadform_env.physics import layout as L
from quadform_env.sim.metrics import max_formation_error, yaw_errors
from quadform_env.sim.simulation import Trajectory


def _figure(figsize):
    """A figure not tied to pyplot's global state (no backend or display needed)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def _agent_labels(n: int) -> list[str]:
    return [f"follower {i + 1}" for i in range(n)] + ["leader"]


def _agent_styles(n: int):
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    styles = [{"color": cmap(i % 10), "lw": 1.0} for i in range(n)]
    styles.append({"color": "black", "lw": 2.0, "ls": "--"})
    return styles


def plot_paths(trajectory: Trajectory, path: Path) -> Path:
    """Fig. 4: 3-D paths, start points and the formation slots around the leader at the end."""
    n = trajectory.scenario.num_followers
    positions = trajectory.states[..., L.POSITION]
    fig = _figure((7.5, 6.0))
    ax = fig.add_subplot(projection="3d")
    for i, (label, style) in enumerate(zip(_agent_labels(n), _agent_styles(n), strict=True)):
        ax.plot(positions[:, i, 0], positions[:, i, 1], positions[:, i, 2], label=label, **style)
        ax.scatter(*positions[0, i], color=style["color"], marker="o", s=12)
    slots = positions[-1, -1] + trajectory.scenario.formation.offsets
    ax.scatter(slots[:, 0], slots[:, 1], slots[:, 2], facecolors="none", edgecolors="red", s=60, label="slots (end)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m] (down)")
    ax.invert_zaxis()
    ax.set_title(f"Paths — {trajectory.label} ({trajectory.status})", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    return _save(fig, path)


def plot_derivative(trajectory: Trajectory, order: int, path: Path) -> Path:
    """Figs. 5–7: the ``order``-th time derivative of every agent's position (1, 2 or 3)."""
    names = {1: ("velocity", "m/s"), 2: ("acceleration", "m/s²"), 3: ("jerk", "m/s³")}
    title, unit = names[order]
    n = trajectory.scenario.num_followers
    values = trajectory.flat[..., 3 * order : 3 * order + 3]
    fig = _figure((7.5, 7.0))
    axes = fig.subplots(3, 1, sharex=True)
    for axis, ax in enumerate(axes):
        for i, (label, style) in enumerate(zip(_agent_labels(n), _agent_styles(n), strict=True)):
            ax.plot(trajectory.times, values[:, i, axis], label=label, **style)
        ax.set_ylabel(f"{'xyz'[axis]} {title} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4)
    axes[0].set_title(f"{title.capitalize()} (order {order}) — {trajectory.label}", fontsize=10)
    axes[-1].set_xlabel("t [s]")
    return _save(fig, path)


def plot_yaw(trajectory: Trajectory, path: Path) -> Path:
    """Fig. 8: heading ψ and its rate ψ̇ of every agent, with the desired heading."""
    n = trajectory.scenario.num_followers
    fig = _figure((7.5, 5.5))
    axes = fig.subplots(2, 1, sharex=True)
    for i, (label, style) in enumerate(zip(_agent_labels(n), _agent_styles(n), strict=True)):
        axes[0].plot(trajectory.times, trajectory.states[:, i, L.YAW], label=label, **style)
        axes[1].plot(trajectory.times, trajectory.states[:, i, L.YAW_RATE], **style)
    axes[0].axhline(trajectory.scenario.leader.heading, color="red", lw=0.8, ls=":", label="ψ_d")
    axes[0].set_ylabel("ψ [rad]")
    axes[1].set_ylabel("ψ̇ [rad/s]")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(fontsize=7, ncol=4)
    axes[0].set_title(f"Heading — {trajectory.label}", fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_error_comparison(trajectories: Sequence[Trajectory], path: Path) -> Path:
    """Largest slot error and yaw error against time on a log scale, one line per run."""
    fig = _figure((7.5, 6.0))
    axes = fig.subplots(2, 1, sharex=True)
    for trajectory in trajectories:
        label = f"{trajectory.label} ({'ok' if trajectory.completed else 'ended ' + f'{trajectory.times[-1]:.1f} s'})"
        axes[0].semilogy(trajectory.times, np.maximum(max_formation_error(trajectory), 1e-16), label=label)
        axes[1].semilogy(trajectory.times, np.maximum(yaw_errors(trajectory).max(axis=1), 1e-16), label=label)
    for threshold in (0.05, 0.01):
        axes[0].axhline(threshold, color="grey", lw=0.7, ls=":")
    axes[0].set_ylabel("max ‖p_i − p_L − d_i‖ [m]")
    axes[1].set_ylabel("max |ψ_i − ψ_L| [rad]")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"Formation and yaw errors — {trajectories[0].scenario.name}", fontsize=10)
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    return _save(fig, path)


def paper_figures(trajectory: Trajectory, out_dir: Path, prefix: str) -> list[Path]:
    """Figs. 4–8 of one run into ``out_dir``, file names starting with ``prefix``."""
    out_dir = Path(out_dir)
    files = [plot_paths(trajectory, out_dir / f"{prefix}_fig4_paths.png")]
    for order, name in ((1, "velocity"), (2, "acceleration"), (3, "jerk")):
        files.append(plot_derivative(trajectory, order, out_dir / f"{prefix}_fig{4 + order}_{name}.png"))
    files.append(plot_yaw(trajectory, out_dir / f"{prefix}_fig8_yaw.png"))
    return files


def _save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path
