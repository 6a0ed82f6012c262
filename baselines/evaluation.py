r"""Scoring any policy with ``predict()`` against the reference consensus law: the whole API
in one import.

The pieces live in their own modules:

- :mod:`baselines.suites`: the fixed, documented scenarios and seeds (``standard``, ``quick``);
- :mod:`baselines.rollout`: batched rollouts and the per-episode metrics;
- :mod:`baselines.scoring`: the score (cost ratio to the reference law, geometric mean over
  scenarios) and JSON-ready reports;
- :mod:`baselines.reports`: text tables and JSON files;
- :mod:`baselines.loading`: policies by name or path (trained SB3 models with their
  ``VecNormalize`` statistics).
- :mod:`baselines.analytic`: the stronger analytic baselines (``integral``, ``tuned``);
  :mod:`baselines.tuning`: the certified CMA-ES tuner behind ``quadform tune``;
  :mod:`baselines.references`: the cached scores behind "against the best analytic baseline".

SB3 model files are pickles: load them only from sources you trust.
"""

from __future__ import annotations

from .loading import BUILTIN_POLICIES, SB3Policy, resolve_policy
from .reports import format_report, text_table, write_report
from .rollout import SETTLE_THRESHOLD_M, ScenarioResult, episode_metrics, evaluate, rollout_scenario
from .scoring import REFERENCE, ReferenceCache, report, score
from .suites import POLICY_OPTIONS, SUITES, EvalScenario, policy_options, suite

__all__ = [
    "BUILTIN_POLICIES",
    "POLICY_OPTIONS",
    "REFERENCE",
    "SETTLE_THRESHOLD_M",
    "SUITES",
    "EvalScenario",
    "ReferenceCache",
    "SB3Policy",
    "ScenarioResult",
    "episode_metrics",
    "evaluate",
    "format_report",
    "policy_options",
    "report",
    "resolve_policy",
    "rollout_scenario",
    "score",
    "suite",
    "text_table",
    "write_report",
]
