"""``quadform train --backend rllib``: PPO with one shared policy on Ray RLlib, on one machine or a cluster.

Usage::

    quadform train --backend rllib --env quadform/Formation-v0 --num-env-runners 2 --envs-per-runner 64
    quadform train --backend rllib --address auto          # join the cluster this node belongs to
    quadform train --backend rllib --resume runs/<run>     # continue from a run's final checkpoint

Hyperparameters come from ``training/hyperparams/rllib_ppo.yml`` keyed by env id (override with
``--hyperparams FILE`` and ``--set key=value``; ``--num-env-runners``, ``--envs-per-runner``,
``--num-learners`` override the file). The run folder is laid out as the SB3 path's:
``config.yaml`` (resolved), ``progress.csv`` (one row per training iteration, SB3's column
names), TensorBoard events (if tensorboard is installed), ``evaluations.json`` (the score
against the consensus law during training), ``learning_curve.png``, ``checkpoints/`` (every
``--checkpoint-freq`` timesteps), ``best_checkpoint/`` (best score), ``checkpoint/`` (the
final one) and ``policy_export.npz``, the final actor as plain arrays (:mod:`training.rllib.export`),
which the main environment scores without Ray. Checkpoints are RLlib checkpoints (pickles: load
them only from sources you trust); ``quadform eval --policy <run or checkpoint>`` scores them.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import math
import shutil
import socket
import time
from pathlib import Path

import yaml

from baselines.reports import history_entry

from .policy import POLICY_FILE, RLlibPolicy, checkpoint_folder

CSV_COLUMNS = (
    "time/iterations",
    "time/total_timesteps",
    "time/env_steps",
    "time/time_elapsed",
    "time/fps",
    "time/sample_s",
    "time/learn_s",
    "rollout/ep_rew_mean",
    "rollout/ep_len_mean",
    "train/policy_loss",
    "train/value_loss",
    "train/entropy",
    "train/approx_kl",
    "train/explained_variance",
    "eval/score",
)
#: RLlib learner metrics behind the ``train/*`` columns.
LEARNER_COLUMNS = {
    "train/policy_loss": "policy_loss",
    "train/value_loss": "vf_loss",
    "train/entropy": "entropy",
    "train/approx_kl": "mean_kl_loss",
    "train/explained_variance": "vf_explained_var",
}


def check_counts(num_env_runners: int, envs_per_runner: int, num_learners: int) -> None:
    """Clear errors for counts RLlib would accept silently or fail on late."""
    if num_env_runners < 1:
        raise ValueError(
            f"--num-env-runners must be >= 1 (each env runner is a Ray actor that samples), got {num_env_runners}"
        )
    if envs_per_runner < 1:
        raise ValueError(f"--envs-per-runner must be >= 1 (teams per env runner), got {envs_per_runner}")
    if num_learners < 0:
        raise ValueError(f"--num-learners must be >= 0 (0: learn in the driver process), got {num_learners}")


def check_address(address: str | None, timeout: float = 3.0) -> None:
    """Fail early, with the address in the message, if no Ray cluster listens at ``address``
    (``host:port`` of the head node's GCS, or ``ray://host:port``); ``auto`` is left to Ray."""
    if address is None or address == "auto":
        return
    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"--address must be 'auto', 'HOST:PORT' or 'ray://HOST:PORT', got {address!r}")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except OSError as error:
        raise ValueError(
            f"--address {address}: no Ray cluster listens there ({error}); start a head node with "
            "`ray start --head --port=PORT` and pass HEAD_IP:PORT"
        ) from None


def init_ray(address: str | None, num_cpus: int | None = None, object_store_memory: int | None = None) -> None:
    """Connect to the cluster at ``address``, or start a local Ray instance (no dashboard)."""
    import ray

    check_address(address)
    if ray.is_initialized():
        return
    if address is not None:
        extra = {}
        host = address.removeprefix("ray://").rpartition(":")[0]
        if host.startswith("127.") and host != "127.0.0.1" and not address.startswith("ray://"):
            # a head on another loopback address (Ray rewrites only 127.0.0.1 and localhost to
            # this machine's network address): the driver joins as a node of that address
            extra["_node_ip_address"] = host
        try:
            ray.init(address=address, log_to_driver=False, **extra)
        except ConnectionError as error:
            raise ValueError(f"--address {address}: cannot join a Ray cluster ({error})") from None
        return
    ray.init(
        _node_ip_address="127.0.0.1",  # a one-machine instance listens on loopback only
        num_cpus=num_cpus,
        object_store_memory=object_store_memory,
        include_dashboard=False,
        log_to_driver=False,
        configure_logging=False,
    )


def _resolved(args, hyperparams: dict, key: str, default):
    value = getattr(args, key)
    return int(hyperparams.get(key, default) if value is None else value)


def _plain(value):
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def versions() -> dict:
    import ray

    from training.train import versions as sb3_versions

    return sb3_versions() | {"ray": ray.__version__}


def write_policy_file(checkpoint: Path, env_id: str, options: dict) -> None:
    """Make an RLlib checkpoint self-describing: the env id and options it was trained on."""
    payload = {"backend": "rllib", "env_id": env_id, "env_kwargs": {k: _plain(v) for k, v in options.items()}}
    (checkpoint / POLICY_FILE).write_text(json.dumps(payload, indent=2) + "\n")


def save_checkpoint(algo, path: Path, env_id: str, options: dict) -> Path:
    if path.exists():
        shutil.rmtree(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    algo.save_to_path(str(path.resolve()))  # RLlib's file system layer needs absolute paths
    write_policy_file(path, env_id, options)
    return path


def _learner_stats(result: dict, module_id: str) -> dict:
    stats = result.get("learners", {}).get(module_id, {})
    return {column: stats.get(key) for column, key in LEARNER_COLUMNS.items()}


def train_rllib(args) -> Path:
    """Run one RLlib training (``args`` from :func:`training.train.build_parser`); returns the run folder."""
    import gymnasium
    import torch

    import quadform_env
    from baselines.evaluation import report
    from baselines.suites import validation_suite
    from quadform_env.task.config import build_task, explicit_layout
    from training.plots import learning_curve
    from training.train import command_line, load_hyperparams, parse_assignments

    from .config import build_config, check_hyperparams
    from .envs import SHARED_MODULE

    if args.algo != "ppo":
        raise ValueError(f"--backend rllib trains PPO only, got --algo {args.algo}")
    if args.num_teams is not None:
        raise ValueError("--num-teams is for --backend sb3; with --backend rllib use --envs-per-runner")
    if args.env not in gymnasium.registry or not args.env.startswith("quadform/"):
        raise ValueError(f"unknown env id {args.env!r}; registered: {sorted(quadform_env.registration.GYMNASIUM_IDS)}")
    hyperparams = load_hyperparams("rllib_ppo", args.env, args.hyperparams) | parse_assignments(args.set or [])
    if args.sampler is not None:
        hyperparams["sampler"] = args.sampler
    check_hyperparams(hyperparams)
    num_env_runners = _resolved(args, hyperparams, "num_env_runners", 1)
    envs_per_runner = _resolved(args, hyperparams, "envs_per_runner", 16)
    num_learners = _resolved(args, hyperparams, "num_learners", 0)
    check_counts(num_env_runners, envs_per_runner, num_learners)
    resume = None
    if args.resume is not None:
        resume = checkpoint_folder(args.resume)
        if resume is None:
            raise ValueError(f"--resume {args.resume}: not an RLlib checkpoint nor a run folder with checkpoint/")
    options = explicit_layout(dict(gymnasium.spec(args.env).kwargs) | parse_assignments(args.env_kwargs or []))
    args.eval_suite = args.eval_suite or validation_suite(options)
    timesteps = int(float(args.timesteps or hyperparams.get("n_timesteps", 1e6)))
    torch.set_num_threads(args.threads)
    init_ray(args.address, num_cpus=None if args.address else num_env_runners + max(num_learners, 0) + 1)

    import ray

    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(args.run_dir or f"runs/rllib_ppo_{args.env.split('/')[-1]}_s{args.seed}_{stamp}")
    run_dir.mkdir(parents=True, exist_ok=True)
    algo = None
    try:
        config = build_config(
            options,
            hyperparams,
            num_env_runners=num_env_runners,
            envs_per_runner=envs_per_runner,
            num_learners=num_learners,
            seed=args.seed,
        )
        algo = config.build_algo()
        if resume is not None:
            algo.restore_from_path(str(resume.resolve()))
        num_followers = build_task(**options).num_followers
        nodes = set(
            algo.env_runner_group.foreach_env_runner(
                lambda runner: ray.get_runtime_context().get_node_id(), local_env_runner=False
            )
        )
        resolved = {
            "algo": "ppo",
            "backend": "rllib",
            "env_id": args.env,
            "env_kwargs": {k: _plain(v) for k, v in options.items()},
            "policy_sharing": "follower",
            "sampler": hyperparams.get("sampler", "batched"),
            "num_env_runners": num_env_runners,
            "envs_per_runner": envs_per_runner,
            "num_learners": num_learners,
            "address": args.address,
            "env_runner_nodes": len(nodes),
            "num_followers": int(num_followers),
            "timesteps": timesteps,
            "max_minutes": args.max_minutes,
            "seed": args.seed,
            "resumed_from": None if resume is None else str(resume),
            "hyperparams": hyperparams,
            "eval": {"suite": args.eval_suite, "freq": args.eval_freq},
            "command": command_line(args),
            "versions": versions(),
            "started": stamp,
        }
        (run_dir / "config.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False))
        loop = _TrainingLoop(algo, args, run_dir, options, num_followers, timesteps)
        loop.evaluate(loop.timesteps, report)
        start = time.monotonic()
        stopped_by_budget = loop.run(report, SHARED_MODULE)
        elapsed = time.monotonic() - start
        if loop.timesteps > loop.last_eval:  # stopped by the budget between two scores
            loop.evaluate(loop.timesteps, report)
        save_checkpoint(algo, run_dir / "checkpoint", args.env, options)
        from .export import export_policy

        export_policy(RLlibPolicy.from_algorithm(algo, options), run_dir)  # scored without Ray too
        resolved["finished"] = {
            "wall_seconds": round(elapsed, 1),
            "timesteps_done": int(loop.timesteps),
            "iterations": int(loop.iterations),
            "stopped_by_budget": bool(stopped_by_budget),
            "timesteps_per_second": round(loop.timesteps_this_run / max(elapsed, 1e-9), 1),
        }
        (run_dir / "config.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False))
        loop.close()
    finally:
        if algo is not None:
            algo.stop()
        ray.shutdown()
    learning_curve(run_dir)
    print(f"trained {loop.timesteps} timesteps in {elapsed / 60:.1f} min; run folder: {run_dir}")
    if loop.history and loop.history[-1]["score"] is not None:
        print(f"last score against the consensus law: {loop.history[-1]['score']:.3f} (baseline = 1.000)")
    return run_dir


class _TrainingLoop:
    """Iterations of ``algo.train()`` with the SB3 path's progress bar, CSV, checkpoints and scores."""

    def __init__(self, algo, args, run_dir: Path, options: dict, num_followers: int, timesteps: int) -> None:
        import importlib.util

        self.algo, self.args, self.run_dir = algo, args, run_dir
        self.options, self.num_followers, self.total = options, int(num_followers), int(timesteps)
        self.timesteps = self._lifetime_agent_steps({})
        self.start_timesteps = self.timesteps
        self.iterations = 0
        self.best = -float("inf")
        self.history: list[dict] = []
        self.last_eval = self.timesteps
        self._last_checkpoint = self.timesteps
        self._start = time.monotonic()
        self._csv_handle = (run_dir / "progress.csv").open("w", newline="")
        self._csv = csv.DictWriter(self._csv_handle, fieldnames=CSV_COLUMNS)
        self._csv.writeheader()
        self._tb = None
        if importlib.util.find_spec("tensorboard") is not None:
            from torch.utils.tensorboard import SummaryWriter

            self._tb = SummaryWriter(str(run_dir))
        self._bar = None
        if not args.no_progress:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=self.total, initial=min(self.timesteps, self.total), unit="step", desc="training")

    @property
    def timesteps_this_run(self) -> int:
        return self.timesteps - self.start_timesteps

    def _lifetime_agent_steps(self, result: dict) -> int:
        """Follower transitions so far: env (team) steps × N, every follower acts every step."""
        from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME

        steps = result.get(ENV_RUNNER_RESULTS, {}).get(NUM_ENV_STEPS_SAMPLED_LIFETIME)
        if steps is None:
            steps = self.algo.metrics.peek((ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME), default=0)
        return int(steps) * self.num_followers

    def run(self, report, module_id: str) -> bool:
        """Train until the timesteps are done or the budget is spent; returns whether the budget stopped it."""
        budget = None if self.args.max_minutes is None else 60.0 * self.args.max_minutes
        while self.timesteps < self.total:
            if budget is not None and time.monotonic() - self._start > budget:
                return True
            before, tick = self.timesteps, time.monotonic()
            result = self.algo.train()
            self.iterations += 1
            self.timesteps = self._lifetime_agent_steps(result)
            runners = result.get("env_runners", {})
            row = {
                "time/iterations": int(result.get("training_iteration", self.iterations)),
                "time/total_timesteps": self.timesteps,
                "time/env_steps": self.timesteps // self.num_followers,
                "time/time_elapsed": round(time.monotonic() - self._start, 2),
                "time/fps": round((self.timesteps - before) / max(time.monotonic() - tick, 1e-9), 1),
                "time/sample_s": _timer(result, "env_runner_sampling_timer"),
                "time/learn_s": _timer(result, "learner_update_timer"),
                "rollout/ep_rew_mean": _per_follower(runners.get("episode_return_mean"), self.num_followers),
                "rollout/ep_len_mean": _finite(runners.get("episode_len_mean")),
                **_learner_stats(result, module_id),
            }
            if self.timesteps - self.last_eval >= self.args.eval_freq or self.timesteps >= self.total:
                row["eval/score"] = self.evaluate(self.timesteps, report)
            if self.timesteps - self._last_checkpoint >= self.args.checkpoint_freq:
                self._last_checkpoint = self.timesteps
                save_checkpoint(
                    self.algo, self.run_dir / "checkpoints" / f"step_{self.timesteps:010d}", self.args.env, self.options
                )
            self._write(row)
            if self._bar is not None:
                self._bar.update(max(0, min(self.timesteps, self.total) - min(before, self.total)))
        return False

    def evaluate(self, timesteps: int, report) -> float | None:
        """Score the current policy against the consensus law; keep the best checkpoint."""
        self.last_eval = timesteps
        policy = RLlibPolicy.from_algorithm(self.algo, self.options)
        result = report(policy, "current", self.args.eval_suite, self.options)
        self.history.append(history_entry(result, timesteps))
        (self.run_dir / "evaluations.json").write_text(json.dumps(self.history, indent=2) + "\n")
        score = result["score"]
        if score is not None and score > self.best and timesteps > 0:
            self.best = score
            save_checkpoint(self.algo, self.run_dir / "best_checkpoint", self.args.env, self.options)
        return score

    def _write(self, row: dict) -> None:
        self._csv.writerow({k: ("" if row.get(k) is None else row[k]) for k in CSV_COLUMNS})
        self._csv_handle.flush()
        if self._tb is not None:
            step = int(row["time/total_timesteps"])
            for key, value in row.items():
                if isinstance(value, (int, float)) and key != "time/total_timesteps":
                    self._tb.add_scalar(key, value, step)

    def close(self) -> None:
        self._csv_handle.close()
        if self._tb is not None:
            self._tb.close()
        if self._bar is not None:
            self._bar.close()


def _per_follower(episode_return, num_followers: int):
    """RLlib's episode return sums the followers' rewards; SB3's column is per follower
    (``None`` when no episode ended in the iteration, where RLlib reports NaN)."""
    if episode_return is None or not math.isfinite(float(episode_return)):
        return None
    return float(episode_return) / num_followers


def _timer(result: dict, name: str):
    """Seconds of one of RLlib's iteration timers (its mean over recent iterations)."""
    value = result.get("timers", {}).get(name)
    return None if value is None else round(float(value), 4)


def _finite(value):
    return None if value is None or not math.isfinite(float(value)) else value
