"""Command-line argument types and the options of ``quadform train``, shared by the command
line and ``python -m training.train``.

Standard library only, below every layer that imports it: the command line builds its parser
without importing ``training``, and ``training`` reads its options from here, not from the
command line's module.
"""

from __future__ import annotations

import argparse

#: Algorithms ``quadform train`` trains (``training.train.ALGORITHMS``, checked by a test).
TRAIN_ALGORITHMS = ("ppo", "sac")


def _integer_at_least(minimum: int):
    """An argparse type: an integer >= ``minimum``, or an error that says so."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}")
        return value

    return parse


#: argparse types of counts and seeds.
nonnegative_int = _integer_at_least(0)
positive_int = _integer_at_least(1)


def whole_number(text: str) -> int:
    """A count that may be written as a float (``2e6``), but must be a whole number >= 1."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1 such as 2e6, got {text!r}") from None
    if not (value >= 1 and value != float("inf") and value == int(value)):
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1 such as 2e6, got {text!r}")
    return int(value)


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def add_train_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``quadform train`` (shared with ``python -m training.train``)."""
    parser.add_argument(
        "--backend", default="sb3", choices=["sb3", "rllib"], help="training library: SB3 or Ray RLlib (default: sb3)"
    )
    parser.add_argument("--algo", default="ppo", choices=TRAIN_ALGORITHMS, help="algorithm (default: %(default)s)")
    parser.add_argument("--env", default="quadform/Formation-v0", help="registered env id (default: %(default)s)")
    parser.add_argument(
        "--timesteps", type=whole_number, default=None, help="follower transitions, >= 1 (default: from YAML)"
    )
    parser.add_argument(
        "--max-minutes",
        type=positive_float,
        default=None,
        help="wall-clock budget [min]: training stops at whichever comes first, the budget or --timesteps",
    )
    parser.add_argument(
        "--seed", type=nonnegative_int, default=0, help="seed of the model and of the teams (default: 0)"
    )
    parser.add_argument(
        "--num-teams", type=positive_int, default=None, help="teams stepped together, >= 1 (default: from YAML)"
    )
    parser.add_argument("--hyperparams", default=None, help="YAML file keyed by env id (default: packaged)")
    parser.add_argument("--set", nargs="*", metavar="KEY=VALUE", help="override hyperparameters")
    parser.add_argument("--env-kwargs", nargs="*", metavar="KEY=VALUE", help="environment options")
    parser.add_argument("--run-dir", default=None, help="output folder (default: runs/<algo>_<env>_s<seed>_<time>)")
    parser.add_argument(
        "--eval-freq", type=positive_int, default=200_000, help="timesteps between scores vs the baseline"
    )
    parser.add_argument(
        "--eval-suite",
        default=None,
        choices=["validation", "robust-validation", "obstacles-validation"],
        help="suite of those scores, on validation seeds (never evaluation seeds: it picks best_model.zip); "
        "default: obstacles-validation for an env with obstacles, robust-validation for one with disturbances, "
        "else validation",
    )
    parser.add_argument("--checkpoint-freq", type=positive_int, default=500_000, help="timesteps between checkpoints")
    parser.add_argument(
        "--threads", type=positive_int, default=1, help="torch threads, >= 1 (default 1: the env uses the other core)"
    )
    parser.add_argument("--device", default="cpu", help="torch device of the policy, e.g. cpu or cuda (default: cpu)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    rllib = parser.add_argument_group("--backend rllib (Ray RLlib, one machine or a cluster; default: from YAML)")
    rllib.add_argument("--num-env-runners", type=positive_int, default=None, help="env runner actors (>= 1)")
    rllib.add_argument("--envs-per-runner", type=positive_int, default=None, help="teams each env runner steps at once")
    rllib.add_argument(
        "--num-learners", type=nonnegative_int, default=None, help="learner actors (0: learn in the driver)"
    )
    rllib.add_argument("--address", default=None, help="join a running Ray cluster: HEAD_IP:PORT or auto")
    rllib.add_argument("--sampler", default=None, choices=["batched", "pettingzoo"], help="env runner kind")
    rllib.add_argument("--resume", default=None, metavar="PATH", help="continue from an RLlib checkpoint or run")
    return parser
