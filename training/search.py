r"""Hyperparameter searches with Optuna, one learner and task at a time: the random-search
residual (:mod:`training.ars`), SB3's PPO and SAC (:mod:`training.train`), the episodic PPO
and SAC (:mod:`training.episodic`), BenchMARL's MAPPO and IPPO (:mod:`training.marl`) and RLlib PPO
(``training.train --backend rllib``).

Usage::

    python -m training.search --trials 10 --jobs 2 --minutes 5 --out training/results/ars_search
    python -m training.search --algo sac --env quadform/FormationRobustResidual-v0 --trials 6 \
        --minutes 6 --startup-trials 3 --out training/results/sac_search
    python -m training.search --algo ppo --env quadform/FormationGains-v0 --recipe-trial --trials 6 \
        --minutes 4 --startup-trials 3 --out training/results/ppo_gains_search
    python -m training.search --algo episodic-ppo --episodic-options "--policy linear-snap --init random-stable" \
        --recipe-trial --trials 6 --minutes 4 --startup-trials 3 --out training/results/ppo_episodic_linear_search

Each trial is a short run (``--minutes`` of wall clock, its own training seed 500 + trial
number, never a seed of the final runs) scored on validation seeds (900 … 999, training seeds
that no run trains on; never evaluation seeds). Optuna's TPE sampler (seeded) proposes the
trials, ``--jobs`` at a time through its ask-and-tell interface, each in its own process with
one thread for numba and one for torch (the trials share the machine's cores). TPE draws its
first ``--startup-trials`` at random (Optuna's default: 10) and models the results after them.

**ARS** (``--algo ars``, the default). The value is the validation score of the run's *last* W
against the base law (the robust suite's worlds, ``--validation-seeds`` seeds each). The last W
rather than the best one: the best of a run's noisy validations is biased upwards, and most by
the runs that wander most. Searched: α (``step_size``, log-uniform 3e-4 … 1e-2), ν (``noise``,
log-uniform 0.01 … 0.1), P (``directions``: 8 or 16, with b = P/2 kept), m
(``seeds_per_direction``: 1, 2 or 4) and ρ (``residual_scale``: 0.05, 0.1, 0.2). At most 64
teams per batch (7 quadrotors each): below the engine's threading threshold, so each trial runs
on one core and ``--jobs`` trials share the machine without oversubscribing it (a first search
with up to 256 teams per batch spent most of its 5-minute trials in threaded steps competing
for the two cores: 1–6 iterations each).

**PPO and SAC** (``--algo ppo|sac`` with ``--env``). Each trial is ``python -m training.train``
with the env id's recipe in ``training/hyperparams/<algo>.yml`` and the searched values set over
it; its value is the score of the run's final model against the paper's law on the validation
suite of its env (:func:`baselines.suites.validation_suite`: ``robust-validation`` for the
robust ids). Searched, for SAC (:data:`SAC_SPACES`, per action mode): the learning rate
(log-uniform 1e-5 … 1e-3), ``batch_size`` (256, 512, 1024), ``gradient_steps`` per 4 env steps
(2, 4, 8), γ (0.98, 0.99, 0.995), τ (0.005, 0.02; 0.01 too outside the residual mode),
``learning_starts`` (5 000, 20 000 transitions; 10 000 too outside the residual mode), the
entropy target (``target_entropy``: SB3's −dim A, −8, −12: a residual that should stay small
may want less exploration), the initial log std of the actor (residual −4, −3, −2; gains −3,
−1.5, −1, −0.5; setpoint −3, −2.3, −1.6; snap SB3's random initialisation, −2, −1, −0.5;
:func:`training.train.make_sb3_model`), the network (64-64 or 256-256) and ``critic_warmup`` (0
or 50 000 transitions, :class:`training.callbacks.CriticWarmup`). For
PPO (:data:`PPO_SPACES`, per action mode): the learning rate (log-uniform; 3e-6 … 3e-4 in the
residual mode, 1e-5 … 1e-3 in the others), ``n_steps`` (512, 2048; 256 too outside the residual
mode), minibatches per epoch (4, 8; 6 too), ``n_epochs`` (3, 5, 10), γ (0.99, 0.995, 0.999), λ
(0.9, 0.95, 0.99, 1.0), ``clip_range`` (0.02, 0.05, 0.1, 0.2), the initial log std (residual
−4, −3, −2; gains −1.5 … 0; setpoint −3, −2.3, −1.6; snap −2, −1, −0.5), the network (64-64 or
128-128; 32-32 too outside the residual mode), ``team_reward`` (each follower's own reward or its
team's mean) and ``critic_warmup`` (0 or 200 000 transitions).

**Episodic PPO and SAC** (``--algo episodic-ppo|episodic-sac``). Each trial is ``python -m
training.episodic --algo ppo|sac`` with the options of ``--episodic-options`` (the policy, world,
start, segments and reward: the task), its value the final decision's validation score (the
last entry of its ``evaluations.json``). Searched: the learning rate (log-uniform 3e-4 …
3e-2), the initial log std (:data:`EPISODIC_LOG_STDS`, per policy) and the teams per update
(``--num-teams``: 32, 64, 128); for PPO ``n_epochs`` (5, 10, 20) and ``clip_range`` (0.1, 0.2,
0.3), for SAC ``batch_size`` (64, 128, 256) and ``gradient_steps`` per update (1, 2, 4).

**MAPPO and IPPO** (``--algo mappo|ippo``, in the ``[benchmarl]`` environment). Each trial is
``python -m training.marl`` with ``training/hyperparams/benchmarl.yml`` and the searched values
set over it (:data:`MARL_KEYS`, :data:`MARL_SPACES` per action mode): the learning rate
(log-uniform 1e-5 … 1e-3), γ (0.99, 0.995, 0.999), minibatch iterations per batch (6, 12, 24;
40 too outside the residual mode), λ (0.9, 0.95, 0.99; 1.0 too outside the residual mode), the
clip ε (0.05, 0.1, 0.2), the network (64-64, 128-128; 32-32 too outside the residual mode) and,
outside the residual mode, the TanhNormal's initial scale (``scale_mapping``
``biased_softplus_<scale>``: gains 0.2, 0.6, 1; setpoint 0.05, 0.1, 0.2; snap 0.14, 0.37, 0.6);
its value the final actor's validation score.

**RLlib PPO** (``--algo rllib-ppo``, in the ``[rllib]`` environment; each trial starts its own
local Ray, so run one at a time: ``--jobs 1``). Each trial is ``training.train --backend
rllib`` with ``training/hyperparams/rllib_ppo.yml`` and the searched values set over it
(:data:`RLLIB_SPACES`, per action mode): the learning rate (log-uniform; 1e-6 … 1e-3 in the
residual mode, 1e-5 … 1e-3 in the others), ``train_batch_size`` (24 576, 98 304 follower
transitions; 12 288 too outside the residual mode), minibatches (4, 8; 6 too), epochs (2, 4, 8
in the residual mode; 3, 5, 10 in the others), γ (0.99, 0.999; 0.995 too), λ (0.95, 0.99; 1.0
too), the clip (0.05, 0.1, 0.2) and the initial log std (PPO's per mode: residual −4, −3, −2;
gains −1.5 … 0; setpoint −3, −2.3, −1.6; snap −2, −1, −0.5).

In the residual mode the PPO, SAC, MAPPO, IPPO and RLlib trials also search the residual's span
ρ (the env option ``residual_scale``: 0.05, 0.1, 0.25; the env's default is 0.25), which sets
how far a residual can move the law.

**The recipe's own trial** (``--recipe-trial``; every learner but ARS): trial 0 flies the
learner's recipe as its file has it (the episodic PPO and SAC: their defaults for the policy,
with PPO at the log std of the board's entry, :data:`EPISODIC_RECIPE_LOG_STD`; in the residual
mode the ρ of the learner's recipe, :data:`RECIPE_RESIDUAL_SCALES`), marked ``"recipe": true``, so the search says
whether any trial beats it under the same budget. A recipe value outside the searched space is
refused before any trial runs. The searches behind the shipped recipes, and the rule that picks
a recipe from them, are in the user guide (docs/guide/notes/recipe-searches.md).

Writes ``<out>/search.json`` (every trial: parameters, value, transitions; the best trial; the
command) and ``<out>/search.png`` (each trial's value against its step size), and prints the
trials as a table. The trials' run folders go to ``<out>/trials/``.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

#: The training seed of trial k is SEED_OFFSET + k (the final runs use 0, 1, 2).
SEED_OFFSET = 500
DIRECTIONS = (8, 16)
SEEDS_PER_DIRECTION = (1, 2, 4)
RESIDUAL_SCALES = (0.05, 0.1, 0.2)


ALGORITHMS = ("ars", "ppo", "sac", "episodic-ppo", "episodic-sac", "mappo", "ippo", "rllib-ppo")
#: Learners whose ``--recipe-trial`` reads a recipe (ARS's recipe is its board entry's command).
RECIPE_ALGORITHMS = ("ppo", "sac", "episodic-ppo", "episodic-sac", "mappo", "ippo", "rllib-ppo")
#: The episodic learners: ``training.episodic --algo`` of each.
EPISODIC_ALGORITHMS = {"episodic-ppo": "ppo", "episodic-sac": "sac"}
#: Options of ``training.episodic`` that a search sets itself (``--episodic-options`` may not).
EPISODIC_SEARCH_SET = ("--algo", "--seed", "--run-dir", "--max-minutes", "--num-teams", "--set", "--no-progress")
#: Trial options that only the ARS trials take, with their defaults.
ARS_OPTIONS = {"disturbances": "robust", "validate_every": 1000, "validation_seeds": 8}
NETWORKS = {"tiny": [32, 32], "small": [64, 64], "medium": [128, 128], "large": [256, 256]}


def suggest(trial) -> dict:
    """The hyperparameters of one ARS trial (module docstring)."""
    directions = trial.suggest_categorical("directions", DIRECTIONS)
    return {
        "seeds_per_direction": trial.suggest_categorical("seeds_per_direction", SEEDS_PER_DIRECTION),
        "step_size": trial.suggest_float("step_size", 3e-4, 1e-2, log=True),
        "noise": trial.suggest_float("noise", 0.01, 0.1, log=True),
        "directions": directions,
        "top": directions // 2,
        "residual_scale": trial.suggest_categorical("residual_scale", RESIDUAL_SCALES),
    }


#: SAC's searched values per action mode (module docstring). The residual mode's are those of
#: the recorded residual search; the other modes add the recipes' own τ and ``learning_starts``
#: and a per-mode initial log std (None: SB3's random initialisation of the log-std layer, which
#: the snap recipe keeps).
SAC_SPACES = {
    "residual": {
        "tau": (0.005, 0.02),
        "learning_starts": (5000, 20000),
        "log_std_init": (-4.0, -3.0, -2.0),
    },
    "gains": {
        "tau": (0.005, 0.01, 0.02),
        "learning_starts": (5000, 10000, 20000),
        "log_std_init": (-3.0, -1.5, -1.0, -0.5),
    },
}
SAC_SPACES["setpoint"] = SAC_SPACES["gains"] | {"log_std_init": (-3.0, -2.3, -1.6)}
SAC_SPACES["snap"] = SAC_SPACES["gains"] | {"log_std_init": (None, -2.0, -1.0, -0.5)}


def suggest_sac(trial, action_mode: str = "residual") -> dict:
    """The hyperparameters of one SAC trial in ``action_mode`` (module docstring,
    :data:`SAC_SPACES`), as ``--set`` takes them."""
    space = SAC_SPACES[action_mode]
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),
        "batch_size": trial.suggest_categorical("batch_size", (256, 512, 1024)),
        "train_freq": 4,
        "gradient_steps": trial.suggest_categorical("gradient_steps", (2, 4, 8)),
        "gamma": trial.suggest_categorical("gamma", (0.98, 0.99, 0.995)),
        "tau": trial.suggest_categorical("tau", space["tau"]),
        "learning_starts": trial.suggest_categorical("learning_starts", space["learning_starts"]),
        "target_entropy": trial.suggest_categorical("target_entropy", ("auto", -8.0, -12.0)),
        "log_std_init": trial.suggest_categorical("log_std_init", space["log_std_init"]),
        "network": trial.suggest_categorical("network", ("small", "large")),
        "critic_warmup": trial.suggest_categorical("critic_warmup", (0, 50000)),
    }


#: PPO's searched values per action mode (module docstring). The residual mode's are those of
#: the recorded residual search; the other modes widen the learning rate and add the recipes'
#: own values (short rollouts, 6 minibatches, a 32-32 network, exploration a law-shaped action
#: tolerates: an initial std of 0.2 … 1 gain unit, 5 … 20 cm of setpoint, 0.14 … 0.6 m/s⁴).
PPO_SPACES = {
    "residual": {
        "learning_rate": (3e-6, 3e-4),
        "n_steps": (512, 2048),
        "minibatches": (4, 8),
        "n_epochs": (3, 5, 10),
        "log_std_init": (-4.0, -3.0, -2.0),
        "network": ("small", "medium"),
    },
    "gains": {
        "learning_rate": (1e-5, 1e-3),
        "n_steps": (256, 512, 2048),
        "minibatches": (4, 6, 8),
        "n_epochs": (3, 5, 10),
        "log_std_init": (-1.5, -1.0, -0.5, 0.0),
        "network": ("tiny", "small", "medium"),
    },
}
PPO_SPACES["setpoint"] = PPO_SPACES["gains"] | {"log_std_init": (-3.0, -2.3, -1.6)}
PPO_SPACES["snap"] = PPO_SPACES["gains"] | {"log_std_init": (-2.0, -1.0, -0.5)}


def suggest_ppo(trial, action_mode: str = "residual") -> dict:
    """The hyperparameters of one PPO trial in ``action_mode`` (module docstring,
    :data:`PPO_SPACES`), as ``--set`` takes them (with ``minibatches``, which
    :func:`sb3_settings` turns into ``batch_size``)."""
    space = PPO_SPACES[action_mode]
    return {
        "learning_rate": trial.suggest_float("learning_rate", *space["learning_rate"], log=True),
        "n_steps": trial.suggest_categorical("n_steps", space["n_steps"]),
        "minibatches": trial.suggest_categorical("minibatches", space["minibatches"]),
        "n_epochs": trial.suggest_categorical("n_epochs", space["n_epochs"]),
        "gamma": trial.suggest_categorical("gamma", (0.99, 0.995, 0.999)),
        "gae_lambda": trial.suggest_categorical("gae_lambda", (0.9, 0.95, 0.99, 1.0)),
        "clip_range": trial.suggest_categorical("clip_range", (0.02, 0.05, 0.1, 0.2)),
        "log_std_init": trial.suggest_categorical("log_std_init", space["log_std_init"]),
        "network": trial.suggest_categorical("network", space["network"]),
        "team_reward": trial.suggest_categorical("team_reward", (False, True)),
        "critic_warmup": trial.suggest_categorical("critic_warmup", (0, 200000)),
    }


#: The episodic PPO's searched initial log std per ``--policy`` (one gain vector: 0.2 … 0.6 of
#: a unit; θ of the linear laws: 0.08 … 0.6, 0.02 … 0.14 for the integral law near its tuned
#: start), and the log std of the board's entry of each (its command's ``--set``), which the
#: recipe trial flies.
EPISODIC_LOG_STDS = {"gains": (-1.5, -1.0, -0.5), "linear-snap": (-2.5, -1.5, -0.5),
                     "linear-integral": (-4.0, -3.0, -2.0)}  # fmt: skip
EPISODIC_RECIPE_LOG_STD = {"gains": -0.5, "linear-snap": -1.5, "linear-integral": -3.0}
#: The BenchMARL (MAPPO, IPPO) trials' values: ``--set section.key`` of ``training.marl``.
MARL_KEYS = {"learning_rate": "experiment.lr", "gamma": "experiment.gamma",
             "n_minibatch_iters": "experiment.on_policy_n_minibatch_iters", "gae_lambda": "algorithm.lmbda",
             "clip_range": "algorithm.clip_epsilon"}  # fmt: skip


#: Each episodic learner's own searched values (module docstring), which its defaults hold too.
EPISODIC_LEARNER_SPACES = {"ppo": {"n_epochs": (5, 10, 20), "clip_range": (0.1, 0.2, 0.3)},
                           "sac": {"batch_size": (64, 128, 256), "gradient_steps": (1, 2, 4)}}  # fmt: skip


def suggest_episodic(trial, policy: str, learner: str = "ppo") -> dict:
    """The hyperparameters of one episodic ``learner`` trial (module docstring) for ``--policy
    policy``: the learning rate, the learner's own values (:data:`EPISODIC_LEARNER_SPACES`), the
    initial log std and the teams per update."""
    params = {"learning_rate": trial.suggest_float("learning_rate", 3e-4, 3e-2, log=True)}
    params |= {key: trial.suggest_categorical(key, values) for key, values in EPISODIC_LEARNER_SPACES[learner].items()}
    params["log_std_init"] = trial.suggest_categorical("log_std_init", EPISODIC_LOG_STDS[policy])
    params["num_teams"] = trial.suggest_categorical("num_teams", (32, 64, 128))
    return params


#: MAPPO's and IPPO's searched values per action mode (module docstring). The residual mode's are
#: those of the recorded residual searches; the other modes add GAE λ = 1, 40 minibatch
#: iterations and a 32-32 network (the values their recipes take from ppo.yml) and the
#: TanhNormal's initial scale (``initial_scale``: ``algorithm.scale_mapping`` =
#: ``biased_softplus_<scale>``; the residual mode keeps BenchMARL's 1.0), per mode as PPO's
#: initial std: 0.2 … 1 gain unit, 5 … 20 cm of setpoint, 0.14 … 0.6 m/s⁴ of snap.
MARL_SPACES = {
    "residual": {
        "n_minibatch_iters": (6, 12, 24),
        "gae_lambda": (0.9, 0.95, 0.99),
        "network": ("small", "medium"),
    },
    "gains": {
        "n_minibatch_iters": (6, 12, 24, 40),
        "gae_lambda": (0.9, 0.95, 0.99, 1.0),
        "network": ("tiny", "small", "medium"),
        "initial_scale": (0.2, 0.6, 1.0),
    },
}
MARL_SPACES["setpoint"] = MARL_SPACES["gains"] | {"initial_scale": (0.05, 0.1, 0.2)}
MARL_SPACES["snap"] = MARL_SPACES["gains"] | {"initial_scale": (0.14, 0.37, 0.6)}
#: The prefix of BenchMARL's ``scale_mapping`` whose number is the initial scale.
SCALE_MAPPING = "biased_softplus_"


def suggest_marl(trial, action_mode: str = "residual") -> dict:
    """The hyperparameters of one MAPPO or IPPO trial in ``action_mode`` (module docstring,
    :data:`MARL_KEYS`, :data:`MARL_SPACES`)."""
    space = MARL_SPACES[action_mode]
    params = {
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),
        "gamma": trial.suggest_categorical("gamma", (0.99, 0.995, 0.999)),
        "n_minibatch_iters": trial.suggest_categorical("n_minibatch_iters", space["n_minibatch_iters"]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", space["gae_lambda"]),
        "clip_range": trial.suggest_categorical("clip_range", (0.05, 0.1, 0.2)),
        "network": trial.suggest_categorical("network", space["network"]),
    }
    if "initial_scale" in space:
        params["initial_scale"] = trial.suggest_categorical("initial_scale", space["initial_scale"])
    return params


#: RLlib PPO's searched values per action mode (module docstring). The residual mode's are those
#: of the recorded residual search; the other modes add the values their recipes hold (batches
#: of 12 288, 6 minibatches, 3, 5 or 10 epochs, γ 0.995, λ 1) and PPO's initial log std per mode.
RLLIB_SPACES = {
    "residual": {
        "learning_rate": (1e-6, 1e-3),
        "train_batch_size": (24576, 98304),
        "minibatches": (4, 8),
        "num_epochs": (2, 4, 8),
        "gamma": (0.99, 0.999),
        "gae_lambda": (0.95, 0.99),
        "log_std_init": (-4.0, -3.0, -2.0),
    },
    "gains": {
        "learning_rate": (1e-5, 1e-3),
        "train_batch_size": (12288, 24576, 98304),
        "minibatches": (4, 6, 8),
        "num_epochs": (3, 5, 10),
        "gamma": (0.99, 0.995, 0.999),
        "gae_lambda": (0.95, 0.99, 1.0),
        "log_std_init": PPO_SPACES["gains"]["log_std_init"],
    },
}
RLLIB_SPACES["setpoint"] = RLLIB_SPACES["gains"] | {"log_std_init": PPO_SPACES["setpoint"]["log_std_init"]}
RLLIB_SPACES["snap"] = RLLIB_SPACES["gains"] | {"log_std_init": PPO_SPACES["snap"]["log_std_init"]}


def suggest_rllib(trial, action_mode: str = "residual") -> dict:
    """The hyperparameters of one RLlib PPO trial in ``action_mode`` (module docstring,
    :data:`RLLIB_SPACES`), with ``minibatches`` (of ``train_batch_size``) and the initial log std
    (the RLModule's ``model`` entry)."""
    space = RLLIB_SPACES[action_mode]
    return {
        "learning_rate": trial.suggest_float("learning_rate", *space["learning_rate"], log=True),
        "train_batch_size": trial.suggest_categorical("train_batch_size", space["train_batch_size"]),
        "minibatches": trial.suggest_categorical("minibatches", space["minibatches"]),
        "num_epochs": trial.suggest_categorical("num_epochs", space["num_epochs"]),
        "gamma": trial.suggest_categorical("gamma", space["gamma"]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", space["gae_lambda"]),
        "clip_range": trial.suggest_categorical("clip_range", (0.05, 0.1, 0.2)),
        "log_std_init": trial.suggest_categorical("log_std_init", space["log_std_init"]),
    }


#: ρ of the PPO, SAC, MAPPO, IPPO and RLlib trials in the residual mode (an env option: the span
#: of a residual).
SB3_RESIDUAL_SCALES = (0.05, 0.1, 0.25)
#: Learners whose residual-mode trials search ρ too (ARS has its own ρ values).
RESIDUAL_SCALE_ALGORITHMS = ("ppo", "sac", "mappo", "ippo", "rllib-ppo")


def suggest_trial(trial, options: dict) -> dict:
    """The values of one trial: the learner's and, for a trial in the residual mode, the
    residual scale ρ."""
    algo = options.get("algo", "ars")
    if algo in EPISODIC_ALGORITHMS:
        params = suggest_episodic(trial, options["episodic_policy"], EPISODIC_ALGORITHMS[algo])
    elif algo == "ars":
        params = suggest(trial)
    else:
        suggester = {"ppo": suggest_ppo, "sac": suggest_sac, "mappo": suggest_marl, "ippo": suggest_marl,
                     "rllib-ppo": suggest_rllib}[algo]  # fmt: skip
        params = suggester(trial, options["action_mode"])
    if algo in RESIDUAL_SCALE_ALGORITHMS and options.get("action_mode") == "residual":
        params["residual_scale"] = trial.suggest_categorical("residual_scale", SB3_RESIDUAL_SCALES)
    return params


def _check_recipe(params: dict, space: dict, what: str) -> dict:
    """``params`` if every value lies in ``space`` (a (low, high) pair for ``learning_rate``,
    else the values a categorical takes); else ``ValueError`` naming the value."""
    for key, value in params.items():
        ranged = key == "learning_rate"
        inside = space[key][0] <= value <= space[key][1] if ranged else value in space[key]
        if not inside:
            raise ValueError(
                f"--recipe-trial: the recipe of {what} has {key} = {value!r}, outside the searched "
                f"{'range' if ranged else 'values'} {space[key]}"
            )
    return params


def _space(suggester, *args) -> dict:
    """The searched values of a suggest function, read by running it on a recording trial."""

    class Recorder:
        def __init__(self):
            self.space = {}

        def suggest_float(self, name, low, high, log=False):
            self.space[name] = (low, high)
            return low

        def suggest_categorical(self, name, choices):
            self.space[name] = tuple(choices)
            return choices[0]

    recorder = Recorder()
    suggester(recorder, *args)
    return recorder.space


def _network_name(arch) -> str | None:
    """The name in :data:`NETWORKS` of the hidden layers ``arch``, None if it has none."""
    return next((name for name, layers in NETWORKS.items() if layers == list(arch or [])), None)


def _minibatches(total: int, size: int) -> int | None:
    """How many minibatches of ``size`` make ``total`` transitions, None if they do not divide it."""
    return total // size if total % size == 0 else None


def episodic_recipe_params(policy: str, learner: str = "ppo") -> dict:
    """The episodic ``learner``'s recipe for ``policy`` as the values of a trial: its defaults
    (:func:`training.episodic.default_hyperparams`, :func:`~training.episodic.default_teams`)
    with, for PPO, the log std of the board's entry (:data:`EPISODIC_RECIPE_LOG_STD`)."""
    from .episodic import default_hyperparams, default_teams

    defaults = default_hyperparams(learner, policy)
    params = {key: defaults[key] for key in ("learning_rate", *EPISODIC_LEARNER_SPACES[learner])}
    log_std = EPISODIC_RECIPE_LOG_STD[policy] if learner == "ppo" else defaults["policy_kwargs"]["log_std_init"]
    params |= {"log_std_init": log_std, "num_teams": default_teams(learner, policy)}
    return _check_recipe(params, _space(suggest_episodic, policy, learner), f"the episodic {learner} {policy} policy")


def marl_recipe_params(env_id: str, algo: str, action_mode: str = "residual") -> dict:
    """The BenchMARL recipe of ``env_id`` for ``algo`` (``training/hyperparams/benchmarl.yml``) as a
    trial's values (outside the residual mode with the initial scale of its ``scale_mapping``);
    raises ``ValueError`` naming a value outside :data:`MARL_SPACES`."""
    from .marl import load_recipe

    recipe = load_recipe(env_id, algo=algo)
    params = {key: recipe[path.split(".")[0]][path.split(".")[1]] for key, path in MARL_KEYS.items()}
    params["network"] = _network_name(recipe["model"].get("num_cells"))
    if "initial_scale" in MARL_SPACES[action_mode]:
        mapping = recipe["algorithm"].get("scale_mapping", "")
        if not mapping.startswith(SCALE_MAPPING):
            raise ValueError(
                f"{env_id} in benchmarl.yml: scale_mapping must be {SCALE_MAPPING}<scale>, got {mapping!r}"
            )
        params["initial_scale"] = float(mapping.removeprefix(SCALE_MAPPING))
    return _check_recipe(params, _space(suggest_marl, action_mode), f"{env_id} in benchmarl.yml ({action_mode} mode)")


def rllib_recipe_params(env_id: str, action_mode: str = "residual") -> dict:
    """The RLlib PPO recipe of ``env_id`` (``training/hyperparams/rllib_ppo.yml``) as a trial's
    values; raises ``ValueError`` naming a value outside :data:`RLLIB_SPACES`."""
    from .train import load_hyperparams

    recipe = load_hyperparams("rllib_ppo", env_id)
    batch = recipe["train_batch_size"]
    params = {
        "learning_rate": float(recipe["lr"]),
        "train_batch_size": batch,
        "minibatches": _minibatches(batch, recipe["minibatch_size"]),
        "num_epochs": recipe["num_epochs"],
        "gamma": recipe["gamma"],
        "gae_lambda": recipe["lambda"],
        "clip_range": recipe["clip_param"],
        "log_std_init": (recipe.get("model") or {}).get("log_std_init"),
    }
    return _check_recipe(params, _space(suggest_rllib, action_mode), f"{env_id} in rllib_ppo.yml ({action_mode} mode)")


def sac_recipe_params(env_id: str, action_mode: str) -> dict:
    """The SAC recipe of ``env_id`` (``training/hyperparams/sac.yml``) as the values of a trial
    (SB3's defaults where the recipe has no value: ``target_entropy`` "auto", no critic warm-up;
    no ``log_std_init``: None); raises ``ValueError`` naming a value outside :data:`SAC_SPACES`."""
    from .train import load_hyperparams

    recipe = load_hyperparams("sac", env_id)
    kwargs = recipe.get("policy_kwargs") or {}
    params = {key: recipe[key] for key in ("batch_size", "train_freq", "gradient_steps", "gamma", "tau",
                                            "learning_starts")}  # fmt: skip
    params |= {
        "learning_rate": float(recipe["learning_rate"]),
        "target_entropy": recipe.get("target_entropy", "auto"),
        "log_std_init": kwargs.get("log_std_init"),
        "network": _network_name(kwargs.get("net_arch")),
        "critic_warmup": int(recipe.get("critic_warmup", 0)),
    }
    space = _space(suggest_sac, action_mode) | {"train_freq": (4,)}
    return _check_recipe(params, space, f"{env_id} in sac.yml ({action_mode} mode)")


def ppo_recipe_params(env_id: str, action_mode: str) -> dict:
    """The PPO recipe of ``env_id`` (``training/hyperparams/ppo.yml``) as the values of a trial,
    the trial that ``--recipe-trial`` runs first; raises ``ValueError`` naming a value outside
    the mode's searched space (:data:`PPO_SPACES`), which the trial could not represent."""
    from .train import load_hyperparams

    recipe = load_hyperparams("ppo", env_id)
    kwargs = recipe.get("policy_kwargs") or {}
    rollout = recipe["n_steps"] * recipe.get("num_teams", 8) * _followers(env_id)
    params = {
        "learning_rate": float(recipe["learning_rate"]),
        "n_steps": recipe["n_steps"],
        "minibatches": _minibatches(rollout, recipe["batch_size"]),
        "n_epochs": recipe["n_epochs"],
        "gamma": recipe["gamma"],
        "gae_lambda": recipe["gae_lambda"],
        "clip_range": recipe["clip_range"],
        "log_std_init": kwargs.get("log_std_init"),
        "network": _network_name(kwargs.get("net_arch")),
        "team_reward": bool(recipe.get("team_reward", False)),
        "critic_warmup": int(recipe.get("critic_warmup", 0)),
    }
    return _check_recipe(params, _space(suggest_ppo, action_mode), f"{env_id} in ppo.yml ({action_mode} mode)")


#: ρ of each learner's residual recipe (its ``--env-kwargs residual_scale``, in the comment of
#: its recipe file): 0.1, the residual entries' span, and 0.05 for RLlib PPO (its search's best).
RECIPE_RESIDUAL_SCALES = {"ppo": 0.1, "sac": 0.1, "mappo": 0.1, "ippo": 0.1, "rllib-ppo": 0.05}


def recipe_params(options: dict) -> dict:
    """The values of the trial that ``--recipe-trial`` runs first: the learner's recipe as it is."""
    algo = options["algo"]
    if algo in EPISODIC_ALGORITHMS:
        return episodic_recipe_params(options["episodic_policy"], EPISODIC_ALGORITHMS[algo])
    if algo in ("ppo", "sac"):
        params = {"ppo": ppo_recipe_params, "sac": sac_recipe_params}[algo](options["env"], options["action_mode"])
    elif algo == "rllib-ppo":
        params = rllib_recipe_params(options["env"], options["action_mode"])
    else:
        params = marl_recipe_params(options["env"], algo, options["action_mode"])
    if options["action_mode"] == "residual":
        params["residual_scale"] = RECIPE_RESIDUAL_SCALES[algo]
    return params


def sb3_settings(algo: str, env_id: str, params: dict) -> dict:
    """The ``--set`` values of a PPO or SAC trial: ``params`` over the env id's recipe, with the
    network and the initial log std merged into the recipe's ``policy_kwargs`` and PPO's
    ``minibatches`` as ``batch_size`` (transitions of a rollout / minibatches)."""
    from .train import load_hyperparams

    recipe = load_hyperparams(algo, env_id)
    settings = {
        k: v for k, v in params.items() if k not in ("network", "log_std_init", "minibatches", "residual_scale")
    }
    kwargs = dict(recipe.get("policy_kwargs") or {}) | {"net_arch": NETWORKS[params["network"]]}
    kwargs.pop("log_std_init", None)
    if params["log_std_init"] is not None:  # None: SB3's own initialisation (SAC)
        kwargs["log_std_init"] = params["log_std_init"]
    settings["policy_kwargs"] = kwargs
    if "minibatches" in params:
        followers = _followers(env_id)
        settings["batch_size"] = params["n_steps"] * recipe.get("num_teams", 8) * followers // params["minibatches"]
    return settings


def _followers(env_id: str) -> int:
    import gymnasium

    import quadform_env  # noqa: F401  (registers the ids)
    from quadform_env.task.config import build_task, explicit_layout

    return build_task(**explicit_layout(dict(gymnasium.spec(env_id).kwargs))).num_followers


def _trial_argv(options: dict, number: int) -> list[str]:
    """The options every trainer's trial takes: its seed, run folder, budget and no progress bar."""
    argv = ["--seed", str(SEED_OFFSET + number), "--run-dir", trial_folder(options, number), "--no-progress"]
    return argv + ["--max-minutes", str(options["minutes"])]


def _set_argv(settings: dict) -> list[str]:
    """``--set key=value …`` of a trial's settings (values as Python literals)."""
    return ["--set", *(f"{key}={value!r}" for key, value in settings.items())]


def _one_numba_thread() -> None:
    """The pool's worker initializer: the trials share the cores."""
    import numba

    numba.set_num_threads(1)


def run_sb3_trial(number: int, params: dict, options: dict) -> dict:
    """One short PPO or SAC run; returns its record (value: the final model's validation score)."""
    from .train import build_parser, train

    algo, env_id = options["algo"], options["env"]
    settings = sb3_settings(algo, env_id, params)
    argv = ["--algo", algo, "--env", env_id, "--threads", "1", *_trial_argv(options, number)]
    argv += ["--eval-freq", str(10**12), "--checkpoint-freq", str(10**12)]
    env_kwargs = [f"max_cycles={options['max_cycles']}"] if options.get("max_cycles") else []
    env_kwargs += _residual_kwargs(params)
    if env_kwargs:
        argv += ["--env-kwargs", *env_kwargs]
    argv += _set_argv(settings)
    args = build_parser().parse_args(argv)
    args.command_line = "python -m training.train " + shlex.join(argv)
    return _record(number, params, train(args))


def _record(number: int, params: dict, run_dir: Path, *extra: tuple[str, str]) -> dict:
    """A trial's record: its value is the score of the run's last validation (its final
    policy's; −inf if it has none), with the transitions and wall time of ``finished`` in its
    ``config.yaml`` and the ``extra`` (``finished`` key, record key) pairs."""
    history = json.loads((Path(run_dir) / "evaluations.json").read_text())
    finished = yaml_load(Path(run_dir) / "config.yaml")["finished"]
    value = history[-1]["score"] if history and history[-1]["score"] is not None else -math.inf
    record = {"number": number, "params": params, "value": value, "transitions": finished["timesteps_done"]}
    record |= {name: finished[key] for key, name in extra}
    return record | {"wall_seconds": finished["wall_seconds"], "run": str(run_dir)}


def run_episodic_trial(number: int, params: dict, options: dict) -> dict:
    """One short ``training.episodic`` PPO or SAC run; returns its record (value: the final
    decision's validation score)."""
    from .episodic import build_parser, default_hyperparams, train_episodic

    learner = EPISODIC_ALGORITHMS[options["algo"]]
    settings = {key: params[key] for key in ("learning_rate", *EPISODIC_LEARNER_SPACES[learner])}
    kwargs = default_hyperparams(learner, options["episodic_policy"])["policy_kwargs"]
    settings["policy_kwargs"] = kwargs | {"log_std_init": params["log_std_init"]}
    argv = ["--algo", learner, *shlex.split(options["episodic_options"]), *_trial_argv(options, number)]
    argv += ["--num-teams", str(params["num_teams"]), *_set_argv(settings)]
    args = build_parser().parse_args(argv)
    args.command_line = "python -m training.episodic " + shlex.join(argv)
    run_dir = train_episodic(args)
    return _record(number, params, run_dir, ("episodes_done", "episodes"))


def run_marl_trial(number: int, params: dict, options: dict) -> dict:
    """One short ``training.marl`` run (MAPPO or IPPO); returns its record (value: the final
    actor's validation score)."""
    from .marl import build_parser, train_marl

    settings = {MARL_KEYS[key]: value for key, value in params.items() if key in MARL_KEYS}
    settings["model.num_cells"] = NETWORKS[params["network"]]
    if "initial_scale" in params:
        settings["algorithm.scale_mapping"] = f"{SCALE_MAPPING}{params['initial_scale']:g}"
    argv = ["--algo", options["algo"], "--env", options["env"], *_trial_argv(options, number)]
    argv += ["--env-kwargs", *_residual_kwargs(params), *_set_argv(settings)]
    args = build_parser().parse_args(argv)
    args.argv = argv
    run_dir = train_marl(args)
    return _record(number, params, run_dir)


def run_rllib_trial(number: int, params: dict, options: dict) -> dict:
    """One short RLlib PPO run (``training.train --backend rllib``, its own local Ray); returns
    its record (value: the final model's validation score)."""
    from .train import build_parser, load_hyperparams, train

    recipe = load_hyperparams("rllib_ppo", options["env"])
    settings = {"lr": params["learning_rate"], "train_batch_size": params["train_batch_size"],
                "minibatch_size": params["train_batch_size"] // params["minibatches"],
                "num_epochs": params["num_epochs"], "gamma": params["gamma"], "lambda": params["gae_lambda"],
                "clip_param": params["clip_range"],
                "model": dict(recipe.get("model") or {}) | {"log_std_init": params["log_std_init"]}}  # fmt: skip
    argv = ["--backend", "rllib", "--env", options["env"], "--threads", "1", *_trial_argv(options, number)]
    argv += ["--timesteps", str(10**12), "--eval-freq", str(10**12), "--checkpoint-freq", str(10**12)]
    if "residual_scale" in params:
        argv += ["--env-kwargs", *_residual_kwargs(params)]
    argv += _set_argv(settings)
    args = build_parser().parse_args(argv)
    args.command_line = "python -m training.train " + shlex.join(argv)
    run_dir = train(args)
    return _record(number, params, run_dir)


def _residual_kwargs(params: dict) -> list[str]:
    """``--env-kwargs`` of a trial: its residual scale ρ, if it searches one."""
    return [f"residual_scale={params['residual_scale']}"] if "residual_scale" in params else []


def trial_folder(options: dict, number: int) -> str:
    """The run folder of trial ``number``: ``<out>/trials/t000`` …"""
    return str(Path(options["out"]) / "trials" / f"t{number:03d}")


def yaml_load(path: Path) -> dict:
    import yaml

    return yaml.safe_load(path.read_text())


def run_trial(number: int, params: dict, options: dict) -> dict:
    """One short ARS run; returns its record (value: the last W's validation score)."""
    from .ars import build_parser, train_ars

    argv = ["--seed", str(SEED_OFFSET + number), "--run-dir", trial_folder(options, number)]
    argv += ["--max-minutes", str(options["minutes"]), "--no-progress", "--disturbances", options["disturbances"]]
    argv += ["--validate-every", str(options["validate_every"]), "--validation-seeds", str(options["validation_seeds"])]
    if options.get("max_cycles"):
        argv += ["--max-cycles", str(options["max_cycles"])]
    for key, value in params.items():
        argv += [f"--{key.replace('_', '-')}", str(value)]
    args = build_parser().parse_args(argv)
    args.command_line = "python -m training.ars " + shlex.join(argv)
    run_dir = train_ars(args)
    finished = yaml_load(run_dir / "config.yaml")["finished"]
    return {
        "number": number,
        "params": params,
        "value": finished["final_validation_score"],
        "best_validation_score": finished["selected_validation_score"],
        "iterations": finished["iterations"],
        "transitions": finished["timesteps_done"],
        "run": str(run_dir),
    }


def search(trials: int, jobs: int, options: dict, seed: int = 0, startup_trials: int = 10) -> dict:
    """Run the study (module docstring); returns the summary written to ``search.json``."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=startup_trials)
    study = optuna.create_study(direction="maximize", sampler=sampler)
    algo = options.get("algo", "ars")
    runner = {"ars": run_trial, "ppo": run_sb3_trial, "sac": run_sb3_trial, "episodic-ppo": run_episodic_trial,
              "episodic-sac": run_episodic_trial, "mappo": run_marl_trial, "ippo": run_marl_trial,
              "rllib-ppo": run_rllib_trial}[algo]  # fmt: skip
    if options.get("recipe_trial"):
        study.enqueue_trial(recipe_params(options))
    records = []
    with ProcessPoolExecutor(max_workers=jobs, initializer=_one_numba_thread) as pool:
        while len(records) < trials:
            batch = [study.ask() for _ in range(min(jobs, trials - len(records)))]
            futures = [pool.submit(runner, t.number, suggest_trial(t, options), options) for t in batch]
            for trial, future in zip(batch, futures, strict=True):
                record = future.result() | {"recipe": bool(options.get("recipe_trial")) and trial.number == 0}
                study.tell(trial, record["value"])
                records.append(record)
                print(f"trial {record['number']}: {record['value']:.4f} {record['params']}", file=sys.stderr)
    best = max(records, key=lambda r: r["value"])
    sampler_text = f"TPE (seed {seed}, {startup_trials} random startup trials)"
    return {"optuna": optuna.__version__, "sampler": sampler_text, "options": options, "trials": records,
            "best": best}  # fmt: skip


def plot(summary: dict, path: Path) -> Path:
    """Each trial's value against α and ν (marker size: P)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    trials = summary["trials"]
    fig = Figure(figsize=(9.0, 3.8))
    axes = fig.subplots(1, 2, sharey=True)
    for axis, key, label in ((axes[0], "step_size", "step size α"), (axes[1], "noise", "exploration ν")):
        x = [t["params"][key] for t in trials]
        y = [t["value"] for t in trials]
        sizes = [10 + 2 * t["params"]["directions"] for t in trials]
        points = axis.scatter(x, y, s=sizes, c=[t["params"]["residual_scale"] for t in trials], cmap="viridis",
                              vmin=min(RESIDUAL_SCALES), vmax=max(RESIDUAL_SCALES))  # fmt: skip
        axis.axhline(1.0, color="black", ls="--", lw=1.0)
        axis.set_xscale("log")
        axis.xaxis.set_minor_formatter(NullFormatter())  # the minor labels overlap
        axis.set_xlabel(label)
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("validation score of the last W\n(base law = 1)")
    fig.colorbar(points, ax=axes, label="residual scale ρ")
    fig.suptitle(f"ARS search: {len(trials)} trials of {summary['options']['minutes']} min (colour: ρ, size: P)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def plot_sb3(summary: dict, path: Path) -> Path:
    """Each PPO or SAC trial's value against its learning rate and in the order of the trials."""
    from matplotlib.figure import Figure

    trials = summary["trials"]
    values = [t["value"] for t in trials]
    fig = Figure(figsize=(9.0, 3.8))
    axes = fig.subplots(1, 2, sharey=True)
    axes[0].scatter([t["params"]["learning_rate"] for t in trials], values, color="tab:blue")
    axes[0].set_xscale("log")
    axes[0].set_xlabel("learning rate")
    axes[1].plot([t["number"] for t in trials], values, "o", color="tab:blue")
    best = np.maximum.accumulate(values)
    axes[1].plot([t["number"] for t in trials], best, "-", color="tab:orange", label="best so far")
    axes[1].set_xlabel("trial")
    axes[1].legend(loc="lower right")
    for axis in axes:
        axis.axhline(1.0, color="black", ls="--", lw=1.0)
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("validation score of the final model\n(paper's law = 1)")
    options = summary["options"]
    task = options.get("env") or f"training.episodic {options['episodic_options']}".strip()
    title = f"{options['algo'].upper()} search on {task}"
    fig.suptitle(f"{title}: {len(trials)} trials of {options['minutes']} min")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m training.search", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--algo", default="ars", choices=ALGORITHMS, help="learner (default: ars)")
    parser.add_argument(
        "--env",
        default=None,
        help="PPO, SAC, MAPPO, IPPO, RLlib PPO: the env id (default: quadform/FormationRobustResidual-v0)",
    )
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--jobs", type=int, default=2, help="trials at once, each in its own process")
    parser.add_argument("--minutes", type=float, default=5.0, help="wall-clock budget of each trial")
    parser.add_argument("--startup-trials", type=int, default=10, help="TPE's random trials before it models")
    parser.add_argument("--disturbances", default=None, help="ARS: the training worlds (default: robust)")
    parser.add_argument("--validate-every", type=int, default=None, help="ARS: validations within a trial (1000)")
    parser.add_argument("--validation-seeds", type=int, default=None, help="ARS: seeds per validation world (8)")
    parser.add_argument("--max-cycles", type=int, default=None, help="episode length of the training teams")
    parser.add_argument(
        "--episodic-options",
        default=None,
        help="episodic-ppo, episodic-sac: the training.episodic options every trial flies, in one string "
        '(for example "--policy linear-snap --init random-stable")',
    )
    parser.add_argument(
        "--recipe-trial",
        action="store_true",
        help="trial 0 runs the learner's recipe as it is, so the search says whether it beats it",
    )
    parser.add_argument("--seed", type=int, default=0, help="the sampler's seed")
    parser.add_argument("--out", default=None, help="output folder (default: training/results/<algo>_search)")
    return parser


def check_options(args: argparse.Namespace) -> dict:
    """The trials' options from the command line; raises ``ValueError`` naming a bad one."""
    from quadform_env._validation import check_count

    check_count(args.trials, "--trials")
    check_count(args.jobs, "--jobs")
    check_count(args.startup_trials, "--startup-trials", minimum=0)
    if not (math.isfinite(args.minutes) and args.minutes > 0):
        raise ValueError(f"--minutes must be a finite number > 0, got {args.minutes!r}")
    if args.max_cycles is not None:
        check_count(args.max_cycles, "--max-cycles")
    options = {"algo": args.algo, "out": args.out or f"training/results/{args.algo}_search", "minutes": args.minutes,
               "max_cycles": args.max_cycles, "recipe_trial": args.recipe_trial}  # fmt: skip
    if args.recipe_trial and args.algo not in RECIPE_ALGORITHMS:
        raise ValueError(f"--recipe-trial applies to --algo {', '.join(RECIPE_ALGORITHMS)}")
    if args.algo == "ars":
        if args.env is not None:
            raise ValueError("--env does not apply to --algo ars (ARS trains in the robust task)")
        for key, default in ARS_OPTIONS.items():
            options[key] = default if getattr(args, key) is None else getattr(args, key)
        from .ars import build_parser as ars_parser
        from .ars import check_arguments

        probe = ars_parser().parse_args(["--disturbances", options["disturbances"]])
        probe.validate_every, probe.validation_seeds, probe.max_cycles = (
            options["validate_every"], options["validation_seeds"], args.max_cycles,
        )  # fmt: skip
        check_arguments(probe)
        return options
    given = [f"--{key.replace('_', '-')}" for key in ARS_OPTIONS if getattr(args, key) is not None]
    if given:
        raise ValueError(f"{', '.join(given)} only apply with --algo ars")
    if args.episodic_options is not None and args.algo not in EPISODIC_ALGORITHMS:
        raise ValueError("--episodic-options apply to --algo episodic-ppo and episodic-sac")
    if args.algo in EPISODIC_ALGORITHMS:
        options |= _episodic_options(args)
    else:
        options |= _env_options(args)
    if args.recipe_trial:
        recipe_params(options)  # a recipe outside the searched space fails here, not in trial 0
    return options


def _episodic_options(args: argparse.Namespace) -> dict:
    """The options of episodic trials: ``--episodic-options`` checked as ``training.episodic``
    checks its own, without those a search sets (:data:`EPISODIC_SEARCH_SET`)."""
    from .episodic import build_parser as episodic_parser
    from .episodic import check_arguments

    if args.env is not None or args.max_cycles is not None:
        raise ValueError(f"--env and --max-cycles do not apply to --algo {args.algo} (use --episodic-options)")
    text = args.episodic_options or ""
    words = shlex.split(text)
    taken = sorted({w.split("=")[0] for w in words} & set(EPISODIC_SEARCH_SET))
    if taken:
        raise ValueError(f"--episodic-options: the search sets {', '.join(taken)} itself")
    parser = episodic_parser()
    parser.exit_on_error = False
    try:
        probe, unknown = parser.parse_known_args(words)
    except argparse.ArgumentError as error:
        raise ValueError(f"--episodic-options: {error}") from None
    if unknown:
        raise ValueError(f"--episodic-options: unknown {' '.join(unknown)}")
    check_arguments(probe)
    return {"episodic_options": text, "episodic_policy": probe.policy,
            "action_mode": "gains" if probe.policy == "gains" else "snap"}  # fmt: skip


def _env_options(args: argparse.Namespace) -> dict:
    """The env id of PPO, SAC, MAPPO, IPPO and RLlib PPO trials, whose recipe must exist."""
    import importlib.util

    from quadform_env.registration import GYMNASIUM_IDS

    from .train import load_hyperparams

    env = args.env or "quadform/FormationRobustResidual-v0"
    if env not in GYMNASIUM_IDS:
        raise ValueError(f"--env: unknown env id {env!r}; registered: {sorted(GYMNASIUM_IDS)}")
    needs = {"mappo": ("benchmarl", "benchmarl"), "ippo": ("benchmarl", "benchmarl"), "rllib-ppo": ("ray", "rllib")}
    if args.algo in needs:
        module, extra = needs[args.algo]
        if importlib.util.find_spec(module) is None:
            raise ValueError(f"--algo {args.algo} needs the [{extra}] extra (in its own environment)")
        if args.max_cycles is not None:
            raise ValueError(f"--max-cycles does not apply to --algo {args.algo}")
    if args.algo in ("mappo", "ippo"):
        from .marl import load_recipe

        load_recipe(env)  # the recipe the trials start from must exist
    else:
        load_hyperparams("rllib_ppo" if args.algo == "rllib-ppo" else args.algo, env)
    return {"env": env, "action_mode": GYMNASIUM_IDS[env].get("action_mode", "snap")}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        options = check_options(args)
    except (TypeError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = Path(options["out"])
    out.mkdir(parents=True, exist_ok=True)
    summary = search(args.trials, args.jobs, options, args.seed, args.startup_trials)
    from quadform_env.provenance import provenance

    summary |= provenance("python -m training.search " + shlex.join(sys.argv[1:] if argv is None else argv))
    (out / "search.json").write_text(json.dumps(summary, indent=1) + "\n")
    (plot if args.algo == "ars" else plot_sb3)(summary, out / "search.png")
    from baselines.reports import text_table

    trials = sorted(summary["trials"], key=lambda r: -r["value"])
    if args.algo == "ars":
        rows = [("trial", "alpha", "nu", "P", "m", "rho", "iterations", "last W", "best W")]
        for t in trials:
            p = t["params"]
            rows.append((str(t["number"]), f"{p['step_size']:.2e}", f"{p['noise']:.3f}", str(p["directions"]),
                         str(p["seeds_per_direction"]), str(p["residual_scale"]), str(t["iterations"]),
                         f"{t['value']:.4f}", f"{t['best_validation_score']:.4f}"))  # fmt: skip
    else:
        keys = list(trials[0]["params"])
        rows = [("trial", *keys, "transitions", "score")]
        for t in trials:
            cells = [f"{t['params'][k]:.2e}" if isinstance(t["params"][k], float) and k == "learning_rate"
                     else str(t["params"][k]) for k in keys]  # fmt: skip
            rows.append((str(t["number"]), *cells, str(t["transitions"]), f"{t['value']:.4f}"))
    print(text_table(rows))
    print(f"wrote {out / 'search.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
