"""SB3 callbacks that SB3 does not provide: a wall-clock budget, a progress bar that knows it, and
the score against the baseline.

The checkpoints are SB3's ``CheckpointCallback``. SB3's ``ProgressBarCallback`` counts timesteps
only, so under ``--max-minutes`` it would never reach the end; :class:`ProgressBar` shows the larger
of the two fractions.
SB3's ``EvalCallback`` does not serve here: it keeps the model with the best mean reward on an
evaluation VecEnv, while a run keeps the one with the best score against the consensus law on a
fixed suite of seeded scenarios (:func:`baselines.evaluation.report`). SB3's stop callbacks end on
episodes, reward thresholds or stalled evaluations, none on wall-clock time.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import torch
from stable_baselines3.common.callbacks import BaseCallback

from baselines.evaluation import SB3Policy, report
from baselines.reports import history_entry


class ProgressBar(BaseCallback):
    """tqdm bar of a training run that stops at ``total`` timesteps or after ``seconds`` of
    wall-clock time, whichever comes first.

    The bar shows the larger of the two fractions, timesteps done / ``total`` and (with a
    budget) seconds elapsed / ``seconds``, so it reaches 100 % when training stops; the text
    beside it gives both counts and the rate. (SB3's own bar counts timesteps only.)

    Args:
        total: timesteps (follower transitions) the run asks for.
        seconds: wall-clock budget [s], or ``None``.
        refresh: least time between redraws [s].
    """

    def __init__(self, total: int, seconds: float | None = None, refresh: float = 0.5) -> None:
        super().__init__()
        self.total = int(total)
        self.seconds = None if seconds is None else float(seconds)
        self.refresh = float(refresh)
        self.bar = None
        self.start = 0.0
        self._next_draw = 0.0

    def fraction(self, timesteps: int, elapsed: float) -> float:
        """Progress in [0, 1] after ``timesteps`` and ``elapsed`` seconds."""
        done = timesteps / self.total if self.total > 0 else 1.0
        if self.seconds is not None:
            done = max(done, elapsed / self.seconds if self.seconds > 0 else 1.0)
        return min(done, 1.0)

    def describe(self, timesteps: int, elapsed: float) -> str:
        """``"1.2M/30M steps, 3.1/25 min, 6.7k steps/s"`` (the budget only when there is one)."""
        text = f"{_si(timesteps)}/{_si(self.total)} steps"
        if self.seconds is not None:
            text += f", {elapsed / 60:.1f}/{self.seconds / 60:.4g} min"
        if elapsed > 0:
            text += f", {_si(timesteps / elapsed)} steps/s"
        return text

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self.start = time.monotonic()
        self.bar = tqdm(
            total=1000, desc="training", dynamic_ncols=True, bar_format="{desc}: {percentage:3.0f}%|{bar}| {postfix}"
        )
        self._draw(0)

    def _on_step(self) -> bool:
        if time.monotonic() >= self._next_draw:
            self._draw(self.num_timesteps)
        return True

    def _draw(self, timesteps: int) -> None:
        now = time.monotonic()
        elapsed = now - self.start
        self.bar.n = round(1000 * self.fraction(timesteps, elapsed))
        self.bar.set_postfix_str(self.describe(timesteps, elapsed), refresh=False)
        self.bar.refresh()
        self._next_draw = now + self.refresh

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self._draw(self.num_timesteps)
            self.bar.close()


def _si(value: float) -> str:
    """1234567 → ``1.23M``."""
    for factor, suffix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(value) >= factor:
            return f"{value / factor:.3g}{suffix}"
    return f"{value:.3g}"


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


def actor_parameters(model) -> list:
    """The parameters that set a PPO or SAC model's actions (not its critic's value)."""
    if hasattr(model, "actor"):  # SAC: the actor has its own features extractor
        return list(model.actor.parameters())
    policy = model.policy  # PPO
    parts = [policy.mlp_extractor.policy_net, policy.action_net]
    if not policy.share_features_extractor:
        parts.append(policy.pi_features_extractor)
    params = [p for part in parts for p in part.parameters()]
    return params + ([policy.log_std] if isinstance(getattr(policy, "log_std", None), torch.nn.Parameter) else [])


class CriticWarmup(BaseCallback):
    """Critic warm-up: for the first ``timesteps`` transitions only the critic learns.

    The actor's parameters (:func:`actor_parameters`) are frozen (``requires_grad`` off, so
    the optimiser skips them) while the value function or Q-functions fit the returns of the
    initial policy, which for a zero-initialised residual is the analytic law itself. Then
    the first policy updates follow a critic that knows that policy, not a random one, whose
    errors would move the actor away from the law. PPO updates after each rollout, so the
    actor starts learning with the first rollout that ends past ``timesteps``."""

    def __init__(self, timesteps: int) -> None:
        super().__init__()
        self.timesteps = int(timesteps)
        self.frozen = False

    def _set(self, frozen: bool) -> None:
        for parameter in actor_parameters(self.model):
            parameter.requires_grad_(not frozen)
        self.frozen = frozen

    def _on_training_start(self) -> None:
        if self.num_timesteps < self.timesteps:
            self._set(True)

    def _on_step(self) -> bool:
        if self.frozen and self.num_timesteps >= self.timesteps:
            self._set(False)
        return True

    def _on_training_end(self) -> None:
        if self.frozen:
            self._set(False)


class BaselineScore(BaseCallback):
    """Every ``eval_freq`` timesteps, score the current policy against the reference law on a
    validation suite (:data:`baselines.suites.VALIDATION_SUITES`: training seeds, since it picks
    ``best_model.zip``), log ``eval/score``, append to ``evaluations.json`` and keep the best
    model as ``best_model.zip``."""

    def __init__(
        self,
        eval_freq: int,
        run_dir: Path,
        suite: str = "validation",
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
        self.history.append(history_entry(result, self.num_timesteps))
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
