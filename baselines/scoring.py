r"""The score: a policy's cost relative to the reference consensus law on the same suite.

Per scenario, ``score = Σ_episodes J_ref / Σ_episodes J_policy``: the reference baseline (the
``feedforward`` consensus law, acting through the same environment at every control step, whatever the
policy's ``action_period``) scores exactly 1.0, a
policy with lower cost scores above 1, higher is better. The overall score is the geometric
mean over the scenarios. Each report also gives the score against the best analytic baseline of
the suite (from cached numbers; see :mod:`baselines.references`).
"""

from __future__ import annotations

import math

import numpy as np

from quadform_env.task.config import build_task

from .consensus import ConsensusPolicy
from .rollout import ScenarioResult, evaluate
from .suites import policy_options


def score(results: dict[str, ScenarioResult], reference: dict[str, ScenarioResult]) -> dict:
    """Scores of ``results`` normalised to ``reference`` (1.0 = as good; higher is better):
    ``{"score": geometric mean or None, "per_scenario": {name: ratio}}``."""
    per_scenario = {}
    for name, result in results.items():
        ref_cost, cost = reference[name].total_cost, result.total_cost
        per_scenario[name] = ref_cost / cost if cost > 0 else math.inf
    values = list(per_scenario.values())
    overall = float(np.exp(np.mean(np.log(values)))) if all(0 < v < math.inf for v in values) else None
    return {"score": overall, "per_scenario": per_scenario}


class ReferenceCache:
    """The reference baseline's results per (suite, policy options), computed once."""

    def __init__(self) -> None:
        self._cache: dict[tuple[str, str], dict[str, ScenarioResult]] = {}

    def get(self, suite: str, env_options: dict | None = None) -> dict[str, ScenarioResult]:
        # the reference law decides every control step, whatever action_period the policy has
        options = {k: v for k, v in policy_options(env_options).items() if k != "action_period"}
        key = (suite, repr(sorted(options.items())))
        if key not in self._cache:
            reference = ConsensusPolicy.for_task(build_task(**options), "feedforward")
            self._cache[key] = evaluate(reference, suite, options)
        return self._cache[key]


REFERENCE = ReferenceCache()


def report(
    policy,
    name: str,
    suite: str = "standard",
    env_options: dict | None = None,
    team_policy: bool = False,
    progress: bool = False,
) -> dict:
    """Evaluate ``policy`` and score it against the reference; a JSON-ready report."""
    results = evaluate(policy, suite, env_options, team_policy, progress)
    reference = REFERENCE.get(suite, env_options)
    scores = score(results, reference)
    options = policy_options(env_options)
    out = {
        "policy": name,
        "suite": suite,
        "action_mode": options.get("action_mode", "snap"),
        "env_options": {k: v if isinstance(v, (str, int, float, bool)) else repr(v) for k, v in options.items()},
        "score": scores["score"],
        "score_per_scenario": scores["per_scenario"],
        "scenarios": {k: v.summary() for k, v in results.items()},
        "reference_scenarios": {k: v.summary() for k, v in reference.items()},
        "episodes": {k: v.episodes for k, v in results.items()},
    }
    from .references import against_best

    out["against_best_analytic"] = against_best(out)
    return out
