r"""Cached scores of the analytic baselines, so that every evaluation is also judged against the
strongest of them without re-running them.

**What is cached.** ``baselines/analytic_scores.json`` holds, per suite, each analytic baseline's
report (:data:`~baselines.loading.ANALYTIC_BASELINES`: ``feedforward``, ``integral``, ``tuned``,
``tuned:robust``, and on the suites with obstacles also ``cbf`` and ``apf``,
:data:`~baselines.loading.SAFETY_BASELINES`; snap actions) — its score against the paper's law,
its cost per scenario — and the reference law's cost per scenario. It is written by

    quadform references --suites quick standard robust

which re-runs them (minutes); run it again whenever the law, the suites, the tuned gains or the
physics change. The file also records the ``command`` that wrote it, the ``machine`` and the
``date`` (UTC).

**Score against the best analytic baseline.** The best baseline B of a suite is the one with the
highest score there. Scores are ratios of costs to the same reference, so a policy's score
against B is score(policy) / score(B) = the geometric mean over the scenarios of
J_B / J_policy: above 1 beats the best analytic baseline. Per scenario, a report gives both the
ratio to B's score there (``per_scenario``) and the stricter ratio to the best analytic score *on
that scenario* (``best_per_scenario``, naming that baseline). It is reported only when the
evaluation's reference costs equal the cached ones (to 1e-6 relative; otherwise the cache is
stale or the policy's environment options differ), so a stale cache never gives a silent number.

**The ceiling.** The file's ``ceiling`` section (beside ``suites``, never inside it) holds the
scores of the centralised oracles (:data:`~baselines.loading.CEILING_POLICIES`: ``mpc``,
:mod:`baselines.mpc`) with their headroom over ``tuned`` (score_mpc / score_tuned, per suite and
per scenario). An oracle reads the whole true state and the leader's law, so it is not a
decentralised law: it never takes part in the choice of the best analytic baseline. It is
written by

    quadform references --ceiling --suites quick standard robust

which adds to the file (the analytic rows stay as they are); ``quadform references`` without
``--ceiling`` keeps each suite's ceiling while its reference costs still match.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from quadform_env import __version__

#: Where the cached reference numbers live.
ANALYTIC_SCORES_PATH = Path(__file__).resolve().parent / "analytic_scores.json"
#: Relative tolerance on the reference costs for the cache to apply.
COST_TOLERANCE = 1e-6


def compute_analytic_scores(suites, progress: bool = False) -> dict:
    """Reports of every analytic baseline on ``suites``: ``{suite: {"reference_cost": {scenario: J},
    "baselines": {name: {"score", "score_per_scenario", "cost"}}, "best": name}}``."""
    from .loading import ANALYTIC_BASELINES, SAFETY_BASELINES, resolve_policy
    from .scoring import report
    from .suites import suite

    out = {}
    for suite_name in suites:
        baselines = {}
        reference_cost = None
        with_obstacles = any(s.options.get("obstacles") for s in suite(suite_name))
        for name in ANALYTIC_BASELINES + (SAFETY_BASELINES if with_obstacles else ()):
            policy, _, options, team = resolve_policy(name)
            result = report(policy, name, suite_name, options, team, progress=progress)
            reference_cost = {k: v["cost"] for k, v in result["reference_scenarios"].items()}
            baselines[name] = {
                "score": result["score"],
                "score_per_scenario": result["score_per_scenario"],
                "cost": {k: v["cost"] for k, v in result["scenarios"].items()},
            }
        best = max(baselines, key=lambda n: baselines[n]["score"] or 0.0)
        out[suite_name] = {"reference_cost": reference_cost, "baselines": baselines, "best": best}
    return {"version": __version__, "action_mode": "snap", "suites": out}


def compute_ceiling_scores(suites, cache: dict | None, progress: bool = False, replan_s: float | None = None) -> dict:
    """Reports of the ceiling oracles on ``suites``: ``{suite: {"reference_cost": {scenario: J},
    "policies": {name: {"score", "score_per_scenario", "cost", "wall_s", "config",
    "headroom_over_tuned", "headroom_over_tuned_per_scenario"}}}}``. The headroom is the score
    over ``tuned``'s cached score (None where ``cache`` has no ``tuned`` row for the suite with the
    same reference costs). ``replan_s``: the oracle's time between re-plans
    (:class:`~baselines.mpc.MPCPolicy`; ``None``: every control step)."""
    import time

    from .loading import CEILING_POLICIES, resolve_policy
    from .scoring import report

    out = {}
    for suite_name in suites:
        policies = {}
        reference_cost = None
        for name in CEILING_POLICIES:
            policy, _, options, team = resolve_policy(name)
            if replan_s is not None:
                policy = type(policy)(replan_s=replan_s)
            start = time.perf_counter()
            result = report(policy, name, suite_name, options, team, progress=progress)
            wall_s = time.perf_counter() - start
            reference_cost = {k: v["cost"] for k, v in result["reference_scenarios"].items()}
            tuned = _cached_tuned(cache, suite_name, reference_cost)
            per_scenario = result["score_per_scenario"]
            policies[name] = {
                "score": result["score"],
                "score_per_scenario": per_scenario,
                "cost": {k: v["cost"] for k, v in result["scenarios"].items()},
                "collisions": {k: v["collisions"] for k, v in result["scenarios"].items()},
                "terminated_fraction": {k: v["terminated_fraction"] for k, v in result["scenarios"].items()},
                "wall_s": wall_s,
                "config": policy.config(),
                "headroom_over_tuned": None
                if tuned is None or result["score"] is None
                else result["score"] / tuned["score"],
                "headroom_over_tuned_per_scenario": None
                if tuned is None
                else {k: v / tuned["score_per_scenario"][k] for k, v in per_scenario.items()},
            }
        out[suite_name] = {"reference_cost": reference_cost, "policies": policies}
    return out


def _cached_tuned(cache: dict | None, suite: str, reference_cost: dict) -> dict | None:
    """``tuned``'s cached entry on ``suite`` when the cache's reference costs equal ``reference_cost``."""
    entry = (cache or {}).get("suites", {}).get(suite)
    if entry is None or "tuned" not in entry["baselines"] or not _same_costs(entry["reference_cost"], reference_cost):
        return None
    return entry["baselines"]["tuned"]


def _same_costs(a: dict | None, b: dict | None) -> bool:
    if not a or not b or set(a) != set(b):
        return False
    return all(math.isclose(a[k], b[k], rel_tol=COST_TOLERANCE) for k in a)


def merge_ceiling(cache: dict, ceiling: dict) -> dict:
    """``cache`` with the suites of ``ceiling`` (:func:`compute_ceiling_scores`) set in its
    ``ceiling`` section (the other suites' ceiling kept)."""
    merged = dict(cache)
    section = dict(merged.get("ceiling") or {})
    suites = dict(section.get("suites") or {})
    suites.update(ceiling)
    section["note"] = CEILING_NOTE
    section["suites"] = suites
    merged["ceiling"] = section
    return merged


def kept_ceiling(old: dict | None, new: dict) -> dict:
    """``new`` analytic scores with the ceiling of ``old`` for each suite whose reference costs
    are unchanged (a ceiling scored against other reference costs is dropped)."""
    section = (old or {}).get("ceiling")
    if not section:
        return new
    kept = {
        suite: entry
        for suite, entry in section.get("suites", {}).items()
        if suite in new["suites"] and _same_costs(entry["reference_cost"], new["suites"][suite]["reference_cost"])
    }
    return merge_ceiling(new, kept) if kept else new


#: What the ``ceiling`` section is (written into the file beside it).
CEILING_NOTE = (
    "centralised oracles (mpc: receding-horizon optimum of the score's own cost on the linearised model, with the "
    "whole true state and the leader's law); not decentralised laws, never the best analytic baseline"
)


def write_analytic_scores(data: dict, path: str | Path = ANALYTIC_SCORES_PATH) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2) + "\n")
    return path


def load_analytic_scores(path: str | Path = ANALYTIC_SCORES_PATH) -> dict | None:
    """The cached numbers, or None if there is no cache."""
    path = Path(path)
    return json.loads(path.read_text()) if path.is_file() else None


def against_best(report: dict, cache: dict | None = None) -> dict:
    """``{"best": name, "best_score": s, "score": policy score / s, "per_scenario": {…}}`` for a
    report of :func:`baselines.scoring.report`, or ``{"unavailable": reason}``."""
    cache = load_analytic_scores() if cache is None else cache
    if cache is None:
        return {"unavailable": "no cached analytic scores (run `quadform references`)"}
    entry = cache["suites"].get(report["suite"])
    if entry is None:
        return {"unavailable": f"no cached analytic scores for suite {report['suite']!r}"}
    for name, summary in report["reference_scenarios"].items():
        cached = entry["reference_cost"].get(name)
        if cached is None or not math.isclose(summary["cost"], cached, rel_tol=COST_TOLERANCE):
            return {
                "unavailable": f"reference cost of {name!r} ({summary['cost']:.6g}) differs from the cached one "
                f"({cached}): stale cache or other environment options; rerun `quadform references`"
            }
    best = entry["best"]
    best_entry = entry["baselines"][best]
    per_scenario = {
        name: report["score_per_scenario"][name] / best_entry["score_per_scenario"][name]
        for name in report["score_per_scenario"]
    }
    here = best_per_scenario(cache, report["suite"])
    strict = {
        name: {"best": here[name][0], "score": report["score_per_scenario"][name] / here[name][1]}
        for name in report["score_per_scenario"]
    }
    score = None if report["score"] is None else report["score"] / best_entry["score"]
    return {
        "best": best,
        "best_score": best_entry["score"],
        "score": score,
        "per_scenario": per_scenario,
        "best_per_scenario": strict,
    }


def best_per_scenario(cache: dict, suite: str) -> dict:
    """Per scenario of ``suite``: ``(name, score)`` of the best analytic baseline *there* (it may
    differ from scenario to scenario, and from the suite's best)."""
    baselines = cache["suites"][suite]["baselines"]
    scenarios = next(iter(baselines.values()))["score_per_scenario"]
    return {
        s: max(((n, b["score_per_scenario"][s]) for n, b in baselines.items()), key=lambda x: x[1]) for s in scenarios
    }


__all__ = [
    "ANALYTIC_SCORES_PATH",
    "CEILING_NOTE",
    "COST_TOLERANCE",
    "against_best",
    "best_per_scenario",
    "compute_analytic_scores",
    "compute_ceiling_scores",
    "kept_ceiling",
    "load_analytic_scores",
    "merge_ceiling",
    "write_analytic_scores",
]
