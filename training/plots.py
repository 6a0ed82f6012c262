"""Learning curve of a run folder: the training return and the score against the baseline."""

from __future__ import annotations

import csv
import json
from pathlib import Path


def learning_curve(run_dir: str | Path, path: str | Path | None = None) -> Path:
    """Plot ``progress.csv`` (mean episode return per follower) and ``evaluations.json``
    (score against the reference law) of a run into ``learning_curve.png``."""
    from matplotlib.figure import Figure

    run_dir = Path(run_dir)
    path = Path(path) if path is not None else run_dir / "learning_curve.png"
    steps, returns = [], []
    progress = run_dir / "progress.csv"
    if progress.exists():
        with progress.open() as handle:
            for row in csv.DictReader(handle):
                if row.get("rollout/ep_rew_mean") and row.get("time/total_timesteps"):
                    steps.append(float(row["time/total_timesteps"]))
                    returns.append(float(row["rollout/ep_rew_mean"]))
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
    bottom.axhline(1.0, color="black", ls="--", lw=1.0, label="consensus law (feedforward) = 1")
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
