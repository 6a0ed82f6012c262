r"""Evaluation suites: fixed, documented scenarios and seeds that every policy is scored on.

The ``standard`` suite:

=========  ==========================================================  ==================
scenario   what                                                        seeds
=========  ==========================================================  ==================
train      the default training task (hovering leader, scatter 1 m)    1000 … 1019
circle     the same with the leader flying a 5 m circle in 60 s         2000 … 2009
paper      the paper's section V (fixed start, 100 s at 0.01 s)         0
=========  ==========================================================  ==================

``robust``: the training task in the nominal world and under each preset of
:mod:`quadform_env.disturbances` (``wind``, ``mismatch``, ``rotors``, ``noise``, ``links``,
``combined``), on seeds 3000 … 3009 each (the same initial states in every world).

``obstacles``: the obstacle layouts of :mod:`quadform_env.sim.obstacles` (``forest``, ``gate``,
``crossing``; each with its leader path, 45 s, every follower hearing the leader), on seeds
4000 … 4009, 4100 … 4109 and 4200 … 4209; ``obstacles-validation`` the same layouts on the
validation seeds 900 … 915.

Evaluation seeds are never training seeds (training uses 0 … 999). ``quick`` is a short
version of ``standard`` for tests and smoke runs; its seeds are evaluation seeds, so it never
selects a model.

Two suites on *training* seeds (the validation seeds 900 … 999, which no run trains on:
training teams start from the seeds 0 …) serve what learning itself decides: keeping a run's
best model, a hyperparameter search's value, a learning curve.

===================  ========================================================  ==================
suite                scenarios                                                 seeds
===================  ========================================================  ==================
validation           ``train`` and ``circle`` as in ``standard``               900 … 911; 912 … 915
robust-validation    the ``robust`` suite's worlds                             900 … 907 each
===================  ========================================================  ==================
"""

from __future__ import annotations

from dataclasses import dataclass

from quadform_env.control.leader import Circle
from quadform_env.disturbances import PRESETS

#: Environment options of a trained policy that the evaluation keeps (what the policy was
#: built for); the scenario, leader, start, horizon, limits and rewards are the suite's.
POLICY_OPTIONS = (
    "num_followers",
    "topology",
    "topology_seed",
    "formation",
    "action_mode",
    "residual_scale",
    "snap_limit",
    "yaw_accel_limit",
    "control_period",
    "substeps",
    "baseline_variant",
    "gain_box",
    "setpoint_bounds",
    "link_ages",
    "action_period",
    "obstacle_block",
)


@dataclass(frozen=True)
class EvalScenario:
    """A named environment configuration and its evaluation seeds."""

    name: str
    options: dict
    seeds: tuple[int, ...]


#: The obstacle layouts of the ``obstacles`` suites.
OBSTACLE_LAYOUTS = ("forest", "gate", "crossing")
#: Seeds of every scenario of the ``robust`` suite.
ROBUST_SEEDS = tuple(range(3000, 3010))
#: Training seeds kept for validation (model selection and searches), never trained on.
VALIDATION_SEEDS = tuple(range(900, 1000))
_CIRCLE = Circle(radius=5.0, period=60.0)
_ROBUST_WORLDS = (("nominal", {}),) + tuple((name, {"disturbances": name}) for name in PRESETS)

SUITES: dict[str, tuple[EvalScenario, ...]] = {
    "standard": (
        EvalScenario("train", {}, tuple(range(1000, 1020))),
        EvalScenario("circle", {"leader_reference": _CIRCLE}, tuple(range(2000, 2010))),
        EvalScenario("paper", {"scenario": "paper"}, (0,)),
    ),
    "quick": (
        EvalScenario("train", {}, tuple(range(1000, 1006))),
        EvalScenario("circle", {"leader_reference": _CIRCLE}, (2000, 2001)),
    ),
    "robust": tuple(EvalScenario(name, options, ROBUST_SEEDS) for name, options in _ROBUST_WORLDS),
    "validation": (
        EvalScenario("train", {}, VALIDATION_SEEDS[:12]),
        EvalScenario("circle", {"leader_reference": _CIRCLE}, VALIDATION_SEEDS[12:16]),
    ),
    "robust-validation": tuple(EvalScenario(name, options, VALIDATION_SEEDS[:8]) for name, options in _ROBUST_WORLDS),
    "obstacles": tuple(
        EvalScenario(name, {"obstacles": name}, tuple(range(4000 + 100 * k, 4010 + 100 * k)))
        for k, name in enumerate(OBSTACLE_LAYOUTS)
    ),
    "obstacles-validation": tuple(
        EvalScenario(name, {"obstacles": name}, VALIDATION_SEEDS[:16]) for name in OBSTACLE_LAYOUTS
    ),
}
#: The suites on validation seeds, for what training decides (module docstring).
VALIDATION_SUITES = ("validation", "robust-validation", "obstacles-validation")


def validation_suite(env_options: dict) -> str:
    """The validation suite for a policy trained with ``env_options``: ``obstacles-validation``
    if they name obstacles, ``robust-validation`` if they name disturbances, else ``validation``."""
    if env_options.get("obstacles"):
        return "obstacles-validation"
    return "robust-validation" if env_options.get("disturbances") else "validation"


def suite(name: str) -> tuple[EvalScenario, ...]:
    """The scenarios of suite ``name``; an unknown name raises ``ValueError`` listing the suites."""
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; choose one of {sorted(SUITES)}")
    return SUITES[name]


def policy_options(env_options: dict | None) -> dict:
    """The part of a policy's environment options that evaluation keeps (:data:`POLICY_OPTIONS`)."""
    return {k: v for k, v in (env_options or {}).items() if k in POLICY_OPTIONS}
