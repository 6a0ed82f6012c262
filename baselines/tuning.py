r"""Tuning the consensus law's gains for a suite's cost: CMA-ES, constrained by the certificate.

**Search space.** Six log-factors x ∈ [−ln 4, ln 4]⁶ relative to the paper's gains:
α_p = α_p^paper ⊙ exp(x₁…₄), α_ψ = α_ψ^paper ⊙ exp(x₅, x₆), so every gain may move by a factor
of up to 4 either way. The start is x = 0 (the paper's law), the initial step σ₀ = 0.4.

**Objective** (minimised): the mean over the suite's tuning scenarios of ln(J / J_ref), with J the
total episode cost of the ``feedforward`` law with the candidate gains and J_ref that of the
paper's gains on the same episodes; −objective is the log of the score the scorer would give on
those episodes (geometric mean of cost ratios). A candidate that is not Hurwitz or that the
certificate (:func:`~quadform_env.control.certificate.stability_certificate`, the exact
sampled-data modes) finds unstable on the suite's topology at any of its control periods is not
flown; it costs :data:`UNSTABLE_COST` plus its largest mode real part, so the search is pushed back
into the certified region.

**Tuning episodes** (:func:`tuning_scenarios`): the suite's scenarios with seeds from the
training range 0 … 999, disjoint from the evaluation seeds of :mod:`baselines.suites` (checked):
``train`` 100 … 107, ``circle`` 200 … 203, each ``robust`` world 300 … 305. The ``paper``
scenario has a fixed start, so any seed replays the evaluated episode: it is left out of tuning
(held out).

**The integral law** (``--law integral``): the same search over seven log-factors of the
integral law's gains (α_p⁰ … α_p⁴ relative to
:class:`~quadform_env.control.integral.IntegralGains`' pole-placed defaults, then α_ψ¹, α_ψ²),
each candidate certified by :func:`~quadform_env.control.integral.integral_certificate` (χ_I
Hurwitz and the sampled-data modes stable at every control period of the suite).

**Optimiser.** The ``cma`` package (N. Hansen's CMA-ES, bounded by its own boundary handling),
population 8, seeded; it stops at the wall-clock budget or at its own convergence criteria. The
best candidate seen is returned.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from quadform_env.control.certificate import stability_certificate
from quadform_env.control.gains import FollowerGains, is_hurwitz
from quadform_env.control.integral import IntegralGains, integral_certificate
from quadform_env.task.config import build_task

from .analytic import IntegralPolicy
from .consensus import ConsensusPolicy
from .rollout import rollout_scenario
from .suites import EvalScenario, suite

#: The objective of a candidate that is not certified stable (plus its largest mode real part).
UNSTABLE_COST = 10.0
#: Largest factor by which a gain may move from the paper's value, either way.
MAX_FACTOR = 4.0
#: Tuning seeds per scenario name (the robust worlds share theirs); see the module docstring.
TUNING_SEEDS = {"train": tuple(range(100, 108)), "circle": tuple(range(200, 204)), "robust": tuple(range(300, 306))}
#: Scenarios whose start does not depend on the seed: never tuned on.
HELD_OUT = ("paper",)


def tuning_scenarios(suite_name: str) -> tuple[EvalScenario, ...]:
    """The suite's scenarios on tuning seeds (disjoint from its evaluation seeds), ``paper`` held out."""
    scenarios = []
    for scenario in suite(suite_name):
        if scenario.name in HELD_OUT:
            continue
        seeds = TUNING_SEEDS.get(scenario.name, TUNING_SEEDS["robust"] if suite_name == "robust" else None)
        if seeds is None:
            raise ValueError(f"no tuning seeds for scenario {scenario.name!r} of suite {suite_name!r}")
        overlap = set(seeds) & set(scenario.seeds)
        if overlap:
            raise ValueError(f"tuning seeds {sorted(overlap)} of {scenario.name!r} are evaluation seeds")
        scenarios.append(replace(scenario, seeds=seeds))
    return tuple(scenarios)


def gains_of(x, base=FollowerGains()) -> tuple[np.ndarray, np.ndarray]:
    """(α_p (P,), α_ψ (2,)) of log-factors ``x`` (P + 2,) relative to ``base`` (P = 4, or 5 for
    :class:`~quadform_env.control.integral.IntegralGains`)."""
    x = np.asarray(x, dtype=np.float64)
    p = len(base.position)
    return np.asarray(base.position) * np.exp(x[:p]), np.asarray(base.yaw) * np.exp(x[p : p + 2])


#: The laws the tuner can tune: ``feedforward`` (6 gains) and ``integral`` (7 gains).
LAWS = ("feedforward", "integral")


def certified(alpha_p, alpha_psi, topology, dts) -> tuple[bool, float]:
    """(stable, largest mode real part [1/s]) of the feedforward law (4 position gains) or the
    integral law (5) over the control periods ``dts``."""
    if not (is_hurwitz(alpha_p) and is_hurwitz(alpha_psi)):
        return False, math.inf
    worst = -math.inf
    for dt in dts:
        if len(alpha_p) == 5:
            certificate = integral_certificate(topology, IntegralGains(tuple(alpha_p), tuple(alpha_psi)), dt)
        else:
            gains = FollowerGains(tuple(alpha_p), tuple(alpha_psi))
            certificate = stability_certificate(topology, gains, "feedforward", dt=dt)
        worst = max(worst, certificate.position.max_real_part, certificate.yaw.max_real_part)
    return worst < 0.0, worst


@dataclass
class TuningResult:
    """The best gains found and how they were found (:meth:`to_dict` is the JSON file)."""

    suite: str
    law: str
    alpha_p: tuple[float, ...]
    alpha_psi: tuple[float, ...]
    objective: float  #: mean ln(J/J_ref) over the tuning scenarios (lower is better)
    per_scenario: dict  #: J_ref / J per tuning scenario
    evaluations: int
    wall_s: float
    seed: int
    budget_s: float
    max_real_part: float  #: the certificate's largest mode real part over the suite's dts [1/s]

    def to_dict(self) -> dict:
        import cma

        return {
            "suite": self.suite,
            "law": self.law,
            "alpha_p": list(self.alpha_p),
            "alpha_psi": list(self.alpha_psi),
            "tuning_score": math.exp(-self.objective),
            "tuning_score_per_scenario": self.per_scenario,
            "objective": self.objective,
            "tuning_seeds": {s.name: list(s.seeds) for s in tuning_scenarios(self.suite)},
            "held_out": [name for name in HELD_OUT if any(s.name == name for s in suite(self.suite))],
            "certificate_max_real_part": self.max_real_part,
            "optimizer": f"cma {cma.__version__} (CMA-ES), popsize 8, sigma0 0.4, log-factor bounds ±ln {MAX_FACTOR:g}",
            "start": "the paper's gains" if self.law == "feedforward" else "IntegralGains() (pole placement)",
            "seed": self.seed,
            "evaluations": self.evaluations,
            "wall_s": self.wall_s,
            "budget_s": self.budget_s,
        }


class SuiteObjective:
    """The objective of the module docstring for one suite, with the reference costs computed once."""

    def __init__(self, suite_name: str, law: str = "feedforward") -> None:
        if law not in LAWS:
            raise ValueError(f"unknown law {law!r}; the tuner tunes {list(LAWS)}")
        self.suite = suite_name
        self.law = law
        self.scenarios = tuning_scenarios(suite_name)
        tasks = [build_task(**s.options) for s in suite(suite_name)]
        self.topology = tasks[0].scenario.topology
        self.dts = sorted({task.scenario.control_period for task in tasks})
        self.base = FollowerGains() if law == "feedforward" else IntegralGains()
        self.size = len(self.base.position) + 2
        self.reference = [self._cost(FollowerGains(), s, "feedforward") for s in self.scenarios]
        self.evaluations = 0

    def _cost(self, gains, scenario: EvalScenario, law: str | None = None) -> float:
        if (law or self.law) == "integral":
            policy = IntegralPolicy(gains)  # bound to the scenario's task by the rollout
        else:
            policy = ConsensusPolicy.for_task(build_task(**scenario.options), "feedforward")
            policy.gains = gains
        return rollout_scenario(policy, scenario).total_cost

    def __call__(self, x) -> tuple[float, dict]:
        """(objective, {scenario: J_ref / J}) of log-factors ``x``."""
        alpha_p, alpha_psi = gains_of(x, self.base)
        stable, worst = certified(alpha_p, alpha_psi, self.topology, self.dts)
        if not stable:
            return UNSTABLE_COST + min(worst, 100.0), {}
        kind = FollowerGains if self.law == "feedforward" else IntegralGains
        gains = kind(tuple(alpha_p), tuple(alpha_psi))
        self.evaluations += 1
        ratios = {}
        for scenario, ref in zip(self.scenarios, self.reference, strict=True):
            cost = self._cost(gains, scenario)
            ratios[scenario.name] = ref / cost if cost > 0 else math.inf
        logs = [-math.log(r) if 0 < r < math.inf else UNSTABLE_COST for r in ratios.values()]
        return float(np.mean(logs)), ratios


def tune(
    suite_name: str = "standard",
    budget_s: float = 600.0,
    seed: int = 1,
    progress: bool = True,
    law: str = "feedforward",
) -> TuningResult:
    """CMA-ES on the objective of ``suite_name`` for ``law`` for at most ``budget_s`` seconds of
    wall clock. The objective is relative to the paper's feedforward law in both cases."""
    from quadform_env.extras import require

    cma = require("cma", "quadform tune", "pip install 'quadform_env[tune]'")

    if not (math.isfinite(budget_s) and budget_s > 0):
        raise ValueError(f"budget_s must be a finite number of seconds > 0, got {budget_s!r}")
    start = time.monotonic()
    objective = SuiteObjective(suite_name, law)
    bound = math.log(MAX_FACTOR)
    size = objective.size
    es = cma.CMAEvolutionStrategy(
        np.zeros(size), 0.4, {"bounds": [-bound, bound], "popsize": 8, "seed": seed, "verbose": -9}
    )
    best_x, (best_f, best_ratios) = np.zeros(size), objective(np.zeros(size))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=int(budget_s), desc=f"tune {suite_name}", unit="s")
    try:
        while not es.stop() and time.monotonic() - start < budget_s:
            candidates = es.ask()
            values = []
            for x in candidates:
                f, ratios = objective(x)
                values.append(f)
                if f < best_f:
                    best_x, best_f, best_ratios = np.array(x), f, ratios
                if time.monotonic() - start >= budget_s:
                    break
            if len(values) < len(candidates):
                break  # the budget ran out inside a generation
            es.tell(candidates, values)
            if bar is not None:
                bar.n = min(int(time.monotonic() - start), int(budget_s))
                bar.set_postfix(best_score=f"{math.exp(-best_f):.4f}", evals=objective.evaluations)
                bar.refresh()
    finally:
        if bar is not None:
            bar.close()
    alpha_p, alpha_psi = gains_of(best_x, objective.base)
    stable, worst = certified(alpha_p, alpha_psi, objective.topology, objective.dts)
    if not stable:  # cannot happen: unstable candidates cost more than the paper's gains
        raise RuntimeError("the best candidate is not certified stable")
    return TuningResult(
        suite=suite_name,
        law=law,
        alpha_p=tuple(float(v) for v in alpha_p),
        alpha_psi=tuple(float(v) for v in alpha_psi),
        objective=best_f,
        per_scenario=best_ratios,
        evaluations=objective.evaluations,
        wall_s=time.monotonic() - start,
        seed=seed,
        budget_s=float(budget_s),
        max_real_part=worst,
    )


def write_tuning(result: TuningResult, path: str | Path, command: str | None = None) -> Path:
    """Write a :class:`TuningResult` as JSON (what ``--policy tuned`` loads); with ``command``,
    the file also records the command, the machine and the date that produced it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = result.to_dict()
    if command is not None:
        from quadform_env.provenance import provenance

        data |= provenance(command)
    path.write_text(json.dumps(data, indent=2) + "\n")
    return path


__all__ = [
    "HELD_OUT",
    "LAWS",
    "MAX_FACTOR",
    "TUNING_SEEDS",
    "UNSTABLE_COST",
    "SuiteObjective",
    "TuningResult",
    "certified",
    "gains_of",
    "tune",
    "tuning_scenarios",
    "write_tuning",
]
