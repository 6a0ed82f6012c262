"""Learning curve of a run folder: the training return and the score against the baseline."""

from __future__ import annotations

import csv
import json
from pathlib import Path


def learning_curve(
    run_dir: str | Path, path: str | Path | None = None, reference: str = "consensus law (feedforward) = 1"
) -> Path:
    """Plot ``progress.csv`` (mean episode return per follower) and ``evaluations.json``
    (score against the reference law, named by ``reference``) of a run into ``learning_curve.png``."""
    from matplotlib.figure import Figure

    run_dir = Path(run_dir)
    path = Path(path) if path is not None else run_dir / "learning_curve.png"
    steps, returns = _training_returns(run_dir) if (run_dir / "progress.csv").exists() else ([], [])
    evaluations = []
    if (run_dir / "evaluations.json").exists():
        evaluations = json.loads((run_dir / "evaluations.json").read_text())
    fig = Figure(figsize=(7.5, 6.0))
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(steps, returns, color="C0")
    top.set_ylabel("mean episode return\nper follower (training)")
    top.grid(alpha=0.3)
    scored = [e for e in evaluations if e["score"] is not None]
    if scored:
        bottom.plot([e["timesteps"] for e in scored], [e["score"] for e in scored], "o-", color="C1", label="policy")
    bottom.axhline(1.0, color="black", ls="--", lw=1.0, label=reference)
    bottom.set_ylabel("score vs baseline\n(higher is better)")
    bottom.set_xlabel("timesteps (follower transitions)")
    bottom.legend(fontsize=8)
    bottom.grid(alpha=0.3)
    config = run_dir / "config.yaml"
    if config.exists():
        import yaml

        resolved = yaml.safe_load(config.read_text())
        top.set_title(
            f"{resolved.get('algo', '').upper()}{' (RLlib)' if resolved.get('backend') == 'rllib' else ''} on "
            f"{resolved.get('env_id', '')} (seed {resolved.get('seed')})",
            fontsize=10,
        )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _timesteps(row: dict) -> str | None:
    """A ``progress.csv`` row's follower transitions: ``time/follower_transitions`` where the
    learner's own count is of something else (one-decision episodes), else ``time/total_timesteps``."""
    return row.get("time/follower_transitions") or row.get("time/total_timesteps")


def _training_returns(run_dir: Path) -> tuple[list[float], list[float]]:
    steps, returns = [], []
    with (run_dir / "progress.csv").open() as handle:
        for row in csv.DictReader(handle):
            timesteps = _timesteps(row)
            if row.get("rollout/ep_rew_mean") and timesteps:
                steps.append(float(timesteps))
                returns.append(float(row["rollout/ep_rew_mean"]))
    return steps, returns


def _wall_clock(run_dir: Path) -> tuple[list[float], list[float]]:
    """(timesteps, wall seconds) of each row of a run's ``progress.csv`` (SB3's
    ``time/time_elapsed`` or random search's ``time/wall_seconds``)."""
    steps, seconds = [0.0], [0.0]
    with (run_dir / "progress.csv").open() as handle:
        for row in csv.DictReader(handle):
            clock = row.get("time/wall_seconds") or row.get("time/time_elapsed")
            if clock and _timesteps(row):
                steps.append(float(_timesteps(row)))
                seconds.append(float(clock))
    return steps, seconds


def seed_band(
    run_dirs,
    path: str | Path,
    title: str = "",
    reference: str = "consensus law (feedforward) = 1",
    x: str = "timesteps",
    return_label: str = "mean episode return\nper follower (training)",
) -> Path:
    """Learning curves of several seeds of one recipe: the mean over the seeds with a band of
    ± one standard deviation (ddof = 1), for the training return (on a common grid of
    timesteps, each seed interpolated, up to the shortest run) and the scores of
    ``evaluations.json`` (interpolated likewise at every run's evaluation points, up to the
    earliest last one). ``x="wall"`` puts wall-clock minutes on the x axis instead: each
    logged point at the run's own clock (``progress.csv``; an evaluation at the clock of its
    timesteps, linear between logged rows). ``return_label`` names what the training return is
    (the episodic trainer's is ln(J_ref / J))."""
    import numpy as np
    from matplotlib.figure import Figure

    if x not in ("timesteps", "wall"):
        raise ValueError(f"x must be 'timesteps' or 'wall', got {x!r}")
    run_dirs = [Path(d) for d in run_dirs]
    if len(run_dirs) < 2:
        raise ValueError(f"a seed band needs at least two runs, got {len(run_dirs)}")
    clocks = [_wall_clock(d) for d in run_dirs]

    def axis(k: int, timesteps):
        if x == "timesteps":
            return np.asarray(timesteps, dtype=float)
        return np.interp(timesteps, *clocks[k]) / 60.0

    curves = [_training_returns(d) for d in run_dirs]
    if any(len(steps) < 2 for steps, _ in curves):
        raise ValueError("every run needs at least two logged returns in progress.csv")
    curves = [(axis(k, steps), values) for k, (steps, values) in enumerate(curves)]
    end = min(steps[-1] for steps, _ in curves)
    grid = np.linspace(max(steps[0] for steps, _ in curves), end, 200)
    returns = np.array([np.interp(grid, steps, values) for steps, values in curves])
    fig = Figure(figsize=(7.5, 6.0))
    top, bottom = fig.subplots(2, 1, sharex=True)
    mean, std = returns.mean(axis=0), returns.std(axis=0, ddof=1)
    top.plot(grid, mean, color="C0", label=f"mean of {len(run_dirs)} seeds")
    top.fill_between(grid, mean - std, mean + std, color="C0", alpha=0.25, label="± 1 std")
    top.set_ylabel(return_label)
    top.legend(fontsize=8)
    top.grid(alpha=0.3)
    histories = [json.loads((d / "evaluations.json").read_text()) for d in run_dirs]
    histories = [[e for e in history if e["score"] is not None] for history in histories]
    if all(histories):
        points = [axis(k, [e["timesteps"] for e in h]) for k, h in enumerate(histories)]
        last = min(p[-1] for p in points)
        common = sorted({float(v) for p in points for v in p if v <= last})
        table = np.array(
            [np.interp(common, p, [e["score"] for e in h]) for p, h in zip(points, histories, strict=True)]
        )  # each run's scores at every evaluation point of any run (linear between its own)
        mean, std = table.mean(axis=0), table.std(axis=0, ddof=1)
        bottom.plot(common, mean, "o-", color="C1", label="policy (mean)")
        bottom.fill_between(common, mean - std, mean + std, color="C1", alpha=0.25, label="± 1 std")
    bottom.axhline(1.0, color="black", ls="--", lw=1.0, label=reference)
    bottom.set_ylabel("score during training\n(higher is better)")
    bottom.set_xlabel("timesteps (follower transitions)" if x == "timesteps" else "wall-clock time [min]")
    bottom.legend(fontsize=8)
    bottom.grid(alpha=0.3)
    if title:
        top.set_title(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path
