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


def _training_returns(run_dir: Path) -> tuple[list[float], list[float]]:
    steps, returns = [], []
    with (run_dir / "progress.csv").open() as handle:
        for row in csv.DictReader(handle):
            if row.get("rollout/ep_rew_mean") and row.get("time/total_timesteps"):
                steps.append(float(row["time/total_timesteps"]))
                returns.append(float(row["rollout/ep_rew_mean"]))
    return steps, returns


def seed_band(run_dirs, path: str | Path, title: str = "", reference: str = "consensus law (feedforward) = 1") -> Path:
    """Learning curves of several seeds of one recipe: the mean over the seeds with a band of
    ± one standard deviation (ddof = 1), for the training return (on a common grid of
    timesteps, each seed interpolated, up to the shortest run) and the scores of
    ``evaluations.json`` (interpolated likewise at every run's evaluation points, up to the
    earliest last one)."""
    import numpy as np
    from matplotlib.figure import Figure

    run_dirs = [Path(d) for d in run_dirs]
    if len(run_dirs) < 2:
        raise ValueError(f"a seed band needs at least two runs, got {len(run_dirs)}")
    curves = [_training_returns(d) for d in run_dirs]
    if any(len(steps) < 2 for steps, _ in curves):
        raise ValueError("every run needs at least two logged returns in progress.csv")
    end = min(steps[-1] for steps, _ in curves)
    grid = np.linspace(max(steps[0] for steps, _ in curves), end, 200)
    returns = np.array([np.interp(grid, steps, values) for steps, values in curves])
    fig = Figure(figsize=(7.5, 6.0))
    top, bottom = fig.subplots(2, 1, sharex=True)
    mean, std = returns.mean(axis=0), returns.std(axis=0, ddof=1)
    top.plot(grid, mean, color="C0", label=f"mean of {len(run_dirs)} seeds")
    top.fill_between(grid, mean - std, mean + std, color="C0", alpha=0.25, label="± 1 std")
    top.set_ylabel("mean episode return\nper follower (training)")
    top.legend(fontsize=8)
    top.grid(alpha=0.3)
    histories = [json.loads((d / "evaluations.json").read_text()) for d in run_dirs]
    histories = [[e for e in history if e["score"] is not None] for history in histories]
    if all(histories):
        last = min(h[-1]["timesteps"] for h in histories)
        common = sorted({e["timesteps"] for h in histories for e in h if e["timesteps"] <= last})
        table = np.array(
            [np.interp(common, [e["timesteps"] for e in h], [e["score"] for e in h]) for h in histories]
        )  # each run's scores at every evaluation point of any run (linear between its own)
        mean, std = table.mean(axis=0), table.std(axis=0, ddof=1)
        bottom.plot(common, mean, "o-", color="C1", label="policy (mean)")
        bottom.fill_between(common, mean - std, mean + std, color="C1", alpha=0.25, label="± 1 std")
    bottom.axhline(1.0, color="black", ls="--", lw=1.0, label=reference)
    bottom.set_ylabel("score during training\n(higher is better)")
    bottom.set_xlabel("timesteps (follower transitions)")
    bottom.legend(fontsize=8)
    bottom.grid(alpha=0.3)
    if title:
        top.set_title(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path
