"""SB3 callbacks that SB3 does not provide: a wall-clock budget and the score against the baseline.

The progress bar (``ProgressBarCallback``) and the checkpoints (``CheckpointCallback``) are SB3's.
SB3's ``EvalCallback`` does not serve here: it keeps the model with the best mean reward on an
evaluation VecEnv, while a run keeps the one with the best score against the consensus law on a
fixed suite of seeded scenarios (:func:`baselines.evaluation.report`). SB3's stop callbacks end on
episodes, reward thresholds or stalled evaluations, none on wall-clock time.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from stable_baselines3.common.callbacks import BaseCallback

from baselines.evaluation import SB3Policy, report


class WallClockBudget(BaseCallback):
    """Stop training after ``seconds`` of wall-clock time."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = float(seconds)
        self.start = 0.0
        self.stopped_early = False

    def _on_training_start(self) -> None:
        self.start = time.monotonic()

    def _on_step(self) -> bool:
        if time.monotonic() - self.start > self.seconds:
            self.stopped_early = True
            return False
        return True


class BaselineScore(BaseCallback):
    """Every ``eval_freq`` timesteps, score the current policy against the reference law on an
    evaluation suite (``quick`` by default), log ``eval/score``, append to
    ``evaluations.json`` and keep the best model as ``best_model.zip``."""

    def __init__(
        self,
        eval_freq: int,
        run_dir: Path,
        suite: str = "quick",
        env_options: dict | None = None,
        team_policy: bool = False,
    ) -> None:
        super().__init__()
        self.eval_freq = int(eval_freq)
        self.run_dir = Path(run_dir)
        self.suite = suite
        self.env_options = dict(env_options or {})
        self.team_policy = team_policy
        self.history: list[dict] = []
        self.best = -float("inf")
        self._last = 0

    def _on_training_start(self) -> None:
        self._evaluate()

    def _on_step(self) -> bool:
        if self.num_timesteps - self._last >= self.eval_freq:
            self._evaluate()
        return True

    def _on_training_end(self) -> None:
        if self.num_timesteps > self._last:
            self._evaluate()

    def _evaluate(self) -> None:
        self._last = self.num_timesteps
        normalizer = self.model.get_vec_normalize_env()  # its statistics do not change while we evaluate
        policy = SB3Policy(self.model, normalizer)
        result = report(policy, "current", self.suite, self.env_options, self.team_policy)
        entry = {
            "timesteps": int(self.num_timesteps),
            "score": result["score"],
            "score_per_scenario": result["score_per_scenario"],
            "formation_rmse_m": {k: v["formation_rmse_m"] for k, v in result["scenarios"].items()},
            "terminated_fraction": {k: v["terminated_fraction"] for k, v in result["scenarios"].items()},
        }
        self.history.append(entry)
        (self.run_dir / "evaluations.json").write_text(json.dumps(self.history, indent=2) + "\n")
        if result["score"] is not None:
            self.logger.record("eval/score", result["score"])
            for name, value in result["score_per_scenario"].items():
                self.logger.record(f"eval/score_{name}", value)
            if result["score"] > self.best:
                self.best = result["score"]
                self.model.save(self.run_dir / "best_model.zip")
                if normalizer is not None:
                    normalizer.save(str(self.run_dir / "best_vecnormalize.pkl"))
