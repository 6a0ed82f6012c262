"""The ``quadform`` command line.

Building the parser imports nothing beyond the standard library: each subcommand imports
what it needs when it runs, and only ``quadform train`` imports the ``training`` package.
User errors print one line on stderr and exit with status 2 (``QUADFORM_DEBUG=1`` shows
the traceback instead).

``--out`` follows one rule in every command: a path that ends in the command's file suffix
(``.json`` for ``eval`` and ``bench``, ``.gif``/``.mp4`` for ``video``) is the file written;
any other path is a folder, created if needed, in which the command writes its files under
fixed names (``demo`` and ``robustness`` write several files, so their ``--out`` is always a
folder). The path is checked before any work starts.
"""

from __future__ import annotations

import argparse
import os
import sys

from quadform_env.arguments import (
    TRAIN_ALGORITHMS,  # noqa: F401 (part of the CLI's constants)
    add_train_arguments,
    nonnegative_int,
    positive_float,
    positive_int,
)

#: The consensus-law variants (``quadform_env.control.consensus.VARIANTS``, checked by a test).
VARIANTS = ("feedforward", "joint", "printed")
TOPOLOGIES = ("paper", "ring", "path", "star", "complete", "directed_path", "random", "geometric")
#: ``quadform robustness --families`` and ``demo --disturbances`` (quadform_env.disturbances.PRESETS).
DISTURBANCE_FAMILIES = ("wind", "mismatch", "rotors", "noise", "links", "combined")
DISTURBANCE_PRESETS = DISTURBANCE_FAMILIES + ("robust",)
BUILTIN_POLICIES = (
    "feedforward, joint, printed, integral, tuned, tuned:robust, tuned-integral:robust, zero, random, mpc (the "
    "centralised ceiling), cbf, cbf:tuned, apf (collision avoidance, worlds with obstacles) or PATH (a trained run "
    "folder or model.zip)"
)
NORMALIZATION_HELP = (
    "observation statistics of an SB3 model: a vecnormalize.pkl, or none (default: the run folder's "
    "vecnormalize.pkl; a warning when there is none)"
)
#: ``quadform warmup --worlds`` (quadform_env.warmup.WORLDS + EXTRA_WORLDS) and its forms and dtypes.
WARMUP_WORLDS = ("nominal",) + DISTURBANCE_PRESETS
WARMUP_EXTRA_WORLDS = ("large-teams",)
WARMUP_FORMS = ("serial", "threaded")
WARMUP_OBSERVATIONS = ("float32", "float64")
#: ``quadform video --scenario``: the evaluation suite's scenarios.
VIDEO_SCENARIOS = ("train", "circle", "paper", "forest", "gate", "crossing")
#: ``quadform bench --sections`` (quadform_env.benchmarks.suite.SECTIONS, checked by a test).
BENCH_SECTIONS = (
    "physics", "pettingzoo", "vecenv", "large_n", "disturbances", "safety", "cold_start", "render", "peers",
)  # fmt: skip
VIDEO_FPS_TARGET = 30.0  # the default frame skip keeps a video at or below this rate


class UserError(Exception):
    """A mistake in the command line's input, reported in one line."""


OUT_RULE = "a path ending in {suffixes} is the file written, any other path a folder for it"


def _writable_folder(folder, option: str = "--out"):
    """Create ``folder`` (and its parents) or raise :class:`UserError`; it must be writable."""
    from pathlib import Path

    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise UserError(f"{option} {folder} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(f"cannot create the {option} folder {folder}: {error.strerror or error}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UserError(f"{option} folder {folder} is not writable")
    return folder


def output_file(out, default_name: str, suffixes: tuple[str, ...], option: str = "--out"):
    """The file a single-file command writes for ``out`` (see the module docstring), its
    folder created and checked now, before the work."""
    from pathlib import Path

    path = Path(out)
    suffix = path.suffix.lower()
    if suffix in suffixes:
        if path.is_dir():
            raise UserError(f"{option} {path} is a folder; a path ending in {suffix} names the file to write")
        _writable_folder(path.parent, option)
        return path
    if suffix and not path.is_dir():
        raise UserError(
            f"{option} must end in {' or '.join(suffixes)} (the file to write) or name a folder, got {out!r}"
        )
    return _writable_folder(path, option) / default_name


def output_folder(out, option: str = "--out"):
    """The folder of a command that writes several files, created and checked now."""
    from pathlib import Path

    path = Path(out)
    if path.suffix.lower() in (".json", ".png", ".gif", ".mp4", ".csv") and not path.is_dir():
        raise UserError(f"{option} names a folder for this command (it writes several files), got {out!r}")
    return _writable_folder(path, option)


class _Parser(argparse.ArgumentParser):
    """argparse with errors in one line (``quadform demo: error: …``) and no usage dump."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _demo(args) -> int:
    out = output_folder(args.out)
    from quadform_env.demo import run_demo

    run_demo(
        out_dir=out,
        topology=args.topology,
        variants=tuple(args.variants),
        horizon=args.horizon,
        figures=not args.no_figures,
        progress=not args.no_progress,
        disturbances=args.disturbances,
    )
    return 0


def _certificate(args) -> int:
    from quadform_env.control.certificate import check_spectrum_size, stability_certificate
    from quadform_env.control.graph import Topology

    check_spectrum_size(args.followers)  # before the graph is built
    topology = Topology.named(args.topology, args.followers, seed=args.seed)
    lam = None
    delay = args.delay_steps
    print(f"{topology!r}, dt = {args.dt} s" + (f", link data {delay} steps old" if delay else ""))
    for variant in VARIANTS:
        if delay and variant == "joint":
            print(f"  {variant:<12} centralised: no link delay")
            continue
        certificate = stability_certificate(topology, variant=variant, dt=args.dt, delay_steps=delay)
        lam = certificate.spectrum.real
        print(f"  {variant:<12} {certificate.verdict}")
    if not delay:  # the integral law's certificate has no delay model
        from quadform_env.control.integral import IntegralGains, integral_certificate

        print(f"  {'integral':<12} {integral_certificate(topology, IntegralGains(), args.dt).verdict}")
    print(f"  eigenvalues of K^-1 (L + H): min {lam.min():.4f}, max {lam.max():.4f}")
    return 0


def _train(args) -> int:
    try:
        from training.train import train
    except ImportError as error:
        found = getattr(sys.modules.get("training"), "__path__", None)
        if not found:
            raise
        raise UserError(
            f"cannot import quadform's training package ({error}): the 'training' at {', '.join(found)} shadows it; "
            "run from another folder"
        ) from error
    import shlex

    args.command_line = "quadform " + shlex.join(getattr(args, "argv", None) or sys.argv[1:])
    train(args)
    return 0


def _policy(args):
    """``(policy, name, env_options, team_policy)`` of ``--policy`` (and ``--action-mode``).

    RLlib checkpoints are loaded by the training layer: it is registered only when one is asked
    for, so that no other command imports ``training``. Without Ray, a run folder that holds its
    exported actor (``policy_export.npz``) is scored from that export."""
    import importlib.util
    from pathlib import Path

    from baselines.exported import has_export
    from baselines.loading import BUILTIN_POLICIES, is_rllib_checkpoint, resolve_policy

    if args.policy not in BUILTIN_POLICIES and not Path(args.policy).exists():
        raise ValueError(
            f"--policy must be one of {', '.join(BUILTIN_POLICIES)} or the path of a trained model, got {args.policy!r}"
        )
    ray = importlib.util.find_spec("ray") is not None
    if is_rllib_checkpoint(args.policy) and (ray or not has_export(args.policy)):
        from training.rllib.policy import register

        register()
    normalization = getattr(args, "normalization", None)
    if normalization is not None and args.policy in BUILTIN_POLICIES:
        raise UserError(f"--normalization applies to trained models, not to the built-in policy {args.policy!r}")
    return resolve_policy(args.policy, getattr(args, "action_mode", "snap"), normalization)


def _builtin_policy_names() -> tuple:
    from baselines.loading import BUILTIN_POLICIES

    return tuple(BUILTIN_POLICIES)


def _eval(args) -> int:
    from pathlib import Path

    stem = Path(args.policy).stem or args.policy
    out = output_file(args.out or "quadform_out", f"eval_{stem}.json", (".json",))
    from baselines.evaluation import format_report, report, write_report

    policy, name, env_options, team = _policy(args)
    if getattr(args, "filter", None):
        from baselines.loading import filtered

        policy, name, env_options, team = filtered(args.filter, policy, name, env_options, team)
    period = getattr(args, "action_period", None)
    if period is not None:
        trained = env_options.get("action_period", 1)
        if args.policy not in _builtin_policy_names() and period != trained:
            raise UserError(
                f"--action-period applies to built-in policies; {args.policy} was trained deciding every "
                f"{trained} control step(s) and is scored so"
            )
        env_options = dict(env_options, action_period=period)
    result = report(policy, name, args.suite, env_options, team, progress=not args.no_progress)
    print(format_report(result))
    from quadform_env.provenance import provenance

    command = f"quadform eval --policy {args.policy} --suite {args.suite}"
    if args.action_mode != "snap":
        command += f" --action-mode {args.action_mode}"
    if period is not None:
        command += f" --action-period {period}"
    if getattr(args, "normalization", None) is not None:
        command += f" --normalization {args.normalization}"
    if getattr(args, "filter", None):
        command += f" --filter {args.filter}"
    write_report(result | provenance(command + (f" --out {args.out}" if args.out else "")), out)
    print(f"wrote {out}")
    return 0


def _tune(args) -> int:
    import math
    from pathlib import Path

    from baselines.tuning import tune, write_tuning

    try:
        import cma  # noqa: F401
    except ImportError as error:
        raise UserError("quadform tune needs the cma package: pip install 'quadform-env[tune]'") from error
    result = tune(args.suite, budget_s=args.budget, seed=args.seed, progress=not args.no_progress, law=args.law)
    command = f"quadform tune --suite {args.suite} --law {args.law} --budget {args.budget:g} --seed {args.seed}"
    command += f" --out {args.out}"
    out = write_tuning(result, Path(args.out), command)
    print(
        f"suite {args.suite}: alpha_p = {[round(v, 5) for v in result.alpha_p]}, "
        f"alpha_psi = {[round(v, 5) for v in result.alpha_psi]}; tuning score {math.exp(-result.objective):.4f} "
        f"after {result.evaluations} evaluations in {result.wall_s:.0f} s (certificate max Re "
        f"{result.max_real_part:+.4f} 1/s)"
    )
    print(f"wrote {out}")
    return 0


def _references(args) -> int:
    from baselines.references import (
        ANALYTIC_SCORES_PATH,
        compute_analytic_scores,
        compute_ceiling_scores,
        kept_ceiling,
        load_analytic_scores,
        merge_ceiling,
        write_analytic_scores,
    )
    from quadform_env.provenance import provenance

    path = args.out or ANALYTIC_SCORES_PATH
    old = load_analytic_scores(path)
    if args.replan_s is not None and not args.ceiling:
        raise UserError("--replan-s applies to --ceiling only")
    command = (
        "quadform references"
        + (" --ceiling" if args.ceiling else "")
        + " --suites "
        + " ".join(args.suites)
        + (f" --replan-s {args.replan_s:g}" if args.replan_s is not None else "")
        + (f" --out {args.out}" if args.out else "")
    )
    if args.ceiling:
        if old is None:
            raise UserError(f"--ceiling adds to the analytic scores, and {path} has none: run `quadform references`")
        ceiling = compute_ceiling_scores(args.suites, old, progress=not args.no_progress, replan_s=args.replan_s)
        for suite_name, entry in ceiling.items():
            entry.update(provenance(command))  # each suite of the ceiling names the run that scored it
            for name, c in entry["policies"].items():
                headroom = c["headroom_over_tuned"]
                over = "–" if headroom is None else f"{headroom:.3f}"
                print(f"{suite_name:<9} {name} (ceiling) {c['score']:.3f}; over tuned {over}; {c['wall_s']:.0f} s")
        data = merge_ceiling(load_analytic_scores(path), ceiling)  # read again: another suite may have landed
    else:
        data = kept_ceiling(old, compute_analytic_scores(args.suites, progress=not args.no_progress))
        for suite_name, entry in data["suites"].items():
            cells = ", ".join(f"{name} {b['score']:.3f}" for name, b in entry["baselines"].items())
            print(f"{suite_name:<9} {cells}; best: {entry['best']}")
        data |= provenance(command)
    out = write_analytic_scores(data, path)
    print(f"wrote {out}")
    return 0


def _video(args) -> int:
    import math
    from pathlib import Path

    stem = Path(args.policy).stem or args.policy
    out = output_file(args.out, f"video_{stem}_{args.scenario}.gif", (".gif", ".mp4"))
    if out.suffix.lower() == ".mp4":
        from quadform_env.envs.video import require_mp4

        require_mp4()  # before any simulation
    width, height = _size(args.size)

    from baselines.evaluation import policy_options
    from quadform_env.control.leader import Circle
    from quadform_env.envs import FormationParallelEnv
    from quadform_env.envs.video import record_episode

    scenario = {
        "train": {},
        "circle": {"leader_reference": Circle(radius=5.0, period=60.0)},
        "paper": {"scenario": "paper"},
    } | {layout: {"obstacles": layout} for layout in ("forest", "gate", "crossing")}
    policy, name, env_options, team = _policy(args)
    if args.filter:
        from baselines.loading import filtered

        policy, name, env_options, team = filtered(args.filter, policy, name, env_options, team)
    env = FormationParallelEnv(**(policy_options(env_options) | scenario[args.scenario]))
    env.configure_rendering(size=(width, height))
    rate = env.metadata["render_fps"]
    frame_skip = args.frame_skip or max(1, math.ceil(rate / VIDEO_FPS_TARGET))
    max_steps = None
    if args.seconds is not None:
        max_steps = max(1, round(args.seconds / env.task.scenario.control_period))
    result = record_episode(
        env,
        policy,
        out,
        seed=args.seed,
        frame_skip=frame_skip,
        fps=args.fps,
        team_policy=team,
        max_steps=max_steps,
        progress=not args.no_progress,
    )
    env.close()
    fps = args.fps or rate / frame_skip
    print(
        f"wrote {result['path']}: {result['frames']} frames at {fps:.4g} frames/s (every {frame_skip} of "
        f"{result['steps']} control steps, {result['seconds']:.2f} s simulated; end: {result['end']}); policy {name}"
    )
    return 0


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise UserError(f"--size must look like 640x480, got {text!r}") from None
    return width, height


def _robustness(args) -> int:
    from pathlib import Path

    from baselines.robustness import SEVERITIES, VARIANTS, sweep, write_robustness
    from quadform_env.disturbances import PRESETS

    families = tuple(args.families or PRESETS)
    severities = tuple(args.severities or SEVERITIES)
    out = output_folder(Path(args.out))
    bar = None
    if not args.no_progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(families) * len(severities) * len(VARIANTS), desc="robustness", unit="run")
    try:
        result = sweep(families, severities, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    command = "quadform robustness"
    if args.families:
        command += " --families " + " ".join(families)
    if args.severities:
        command += " --severities " + " ".join(f"{s:g}" for s in severities)
    data, figure = write_robustness(result, out, command + f" --out {args.out}")
    for family, laws in result.items():
        cells = ", ".join(
            f"{s:g}: {r:.3f} m"
            for s, r in zip(laws["feedforward"]["severity"], laws["feedforward"]["rmse_m"], strict=True)
        )
        print(f"{family:<9} feedforward RMSE  {cells}")
    print(f"wrote {data} and {figure}")
    return 0


def _bench(args) -> int:
    out = output_file(args.out, "bench.json", (".json",))
    from quadform_env.benchmarks.suite import run

    run(quick=args.quick, out=out, progress=_stderr_line, sections=args.sections)
    return 0


def _warmup(args) -> int:
    import time

    from quadform_env import warmup

    items = warmup.plan(
        args.worlds, args.forms, args.observations, physics=not args.no_physics, safety=not args.no_safety
    )
    if args.plan:
        print(f"quadform warmup would compile {len(items)} kernels:")
        for item in items:
            print(f"  {item.label}")
        print(f"cache: {warmup.where()}")
        return 0
    if not warmup.compiled():
        raise UserError(warmup.NOT_COMPILED)
    _stderr_line(
        f"quadform warmup: {len(items)} kernels, up to 60 s each on 2 cores when it compiles (minutes in all from an "
        f"empty cache), under a second each from the cache; cache: {warmup.where()}"
    )
    bar = None
    if not args.no_progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(items), desc="warmup", unit="kernel")

    def starting(item) -> None:
        if bar is not None:
            bar.set_postfix_str(item.label)

    def advance(outcome) -> None:
        if bar is not None:
            bar.update(1)

    start = time.perf_counter()
    try:
        outcomes = warmup.warm_up(items, on_item=advance, on_start=starting)
    finally:
        if bar is not None:
            bar.close()
    for line in warmup.summary(outcomes, time.perf_counter() - start):
        print(line)
    return 0


def _version() -> str:
    from quadform_env import __version__

    return __version__


def _stderr_line(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="quadform",
        description="Formation control of quadrotors: the paper's scenario, stability certificates, training, "
        "scoring, videos and benchmarks.",
    )
    parser.add_argument("--version", action="version", version=f"quadform {_version()}", help="print the version")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo = commands.add_parser("demo", help="the paper's scenario under the three consensus laws")
    demo.add_argument("--out", default="quadform_out/demo", help="output folder (default: %(default)s)")
    demo.add_argument("--topology", default="paper", choices=TOPOLOGIES, help="follower graph (six followers)")
    demo.add_argument(
        "--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS, help="laws to fly (default: all three)"
    )
    demo.add_argument("--horizon", type=positive_float, default=None, help="episode length [s] (default 100)")
    demo.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    demo.add_argument("--no-progress", action="store_true", help="no progress bar")
    demo.add_argument(
        "--disturbances", default=None, choices=DISTURBANCE_PRESETS, help="fly in a robust-world preset (default: none)"
    )
    demo.set_defaults(func=_demo)

    cert = commands.add_parser("certificate", help="closed-loop error modes of the laws on a topology")
    cert.add_argument("--topology", default="paper", choices=TOPOLOGIES, help="follower graph (default: %(default)s)")
    cert.add_argument(
        "--followers",
        type=positive_int,
        default=6,
        help="number of followers of a named graph (default: 6; paper: 6 only)",
    )
    cert.add_argument("--seed", type=nonnegative_int, default=0, help="seed of random topologies (default: 0)")
    cert.add_argument("--dt", type=positive_float, default=0.01, help="control period [s]")
    cert.add_argument(
        "--delay-steps", type=nonnegative_int, default=0, help="age of every link's data [control steps] (default: 0)"
    )
    cert.set_defaults(func=_certificate)

    train = commands.add_parser(
        "train",
        help="train PPO or SAC with one policy shared by all followers (SB3; Ray RLlib: --backend rllib)",
        description="Train PPO or SAC on a formation env id with one policy shared by all followers; "
        "hyperparameters from the packaged YAML files keyed by env id.",
    )
    add_train_arguments(train)
    train.set_defaults(func=_train)

    evaluate = commands.add_parser(
        "eval",
        help="score a policy against the consensus law",
        description="Score a policy against the reference consensus law on a fixed suite of scenarios and seeds. "
        "PATH is a trained run folder, a model.zip or an RLlib checkpoint folder; SB3 model files and RLlib "
        "checkpoints are pickles: load them only from sources you trust.",
    )
    evaluate.add_argument("--policy", required=True, help=BUILTIN_POLICIES)
    evaluate.add_argument(
        "--suite",
        default="standard",
        choices=["standard", "quick", "robust", "obstacles", "validation", "robust-validation", "obstacles-validation"],
        help="standard: the training task on 20 seeds, 10 circling-leader seeds, the paper; quick: 6 + 2, no paper; "
        "robust: the training task nominal and under each disturbance preset, 10 seeds each; obstacles: the forest, "
        "gate and crossing layouts, 10 seeds each; validation, robust-validation, obstacles-validation: the same "
        "on training seeds 900 ... (what training selects by)",
    )
    evaluate.add_argument(
        "--filter",
        choices=["cbf", "apf"],
        default=None,
        help="wrap the policy in a collision-avoidance filter (suites with obstacles): the CBF-QP safety filter or "
        "the potential field; the policy's snap or residual command is the nominal one",
    )
    evaluate.add_argument(
        "--action-mode",
        default="snap",
        choices=["snap", "residual", "gains", "setpoint"],
        help="env action mode for built-in policies (a run folder knows its own)",
    )
    evaluate.add_argument(
        "--action-period",
        type=positive_int,
        default=None,
        metavar="K",
        help="built-in policies decide every K control steps, each decision held (the env option "
        "action_period; a run folder knows its own); the cost still counts every control step",
    )
    evaluate.add_argument(
        "--out",
        default=None,
        help="the JSON report: a path ending in .json is the file, any other path a folder for "
        "eval_<policy>.json (default: quadform_out/eval_<policy>.json); checked before the scoring",
    )
    evaluate.add_argument("--normalization", default=None, metavar="PATH|none", help=NORMALIZATION_HELP)
    evaluate.add_argument("--no-progress", action="store_true", help="no progress bar")
    evaluate.set_defaults(func=_eval)

    tune_parser = commands.add_parser(
        "tune",
        help="tune the consensus law's gains for a suite's cost (CMA-ES, certified stable)",
        description="Optimise the feedforward law's six gains for a suite's cost with CMA-ES on tuning seeds "
        "(disjoint from the evaluation seeds); candidates the stability certificate rejects are not flown. "
        "Writes the gains as JSON (load them with --policy tuned / tuned:robust once shipped under "
        "baselines/tuned/). Needs the tune extra: pip install 'quadform-env[tune]'.",
    )
    tune_parser.add_argument("--suite", default="standard", choices=["standard", "quick", "robust"], help="suite")
    tune_parser.add_argument("--out", required=True, help="JSON file of the gains")
    tune_parser.add_argument(
        "--budget", type=positive_float, default=600.0, help="wall-clock budget [s] (default: %(default)s)"
    )
    tune_parser.add_argument("--seed", type=int, default=1, help="CMA-ES seed (default: %(default)s)")
    tune_parser.add_argument(
        "--law",
        default="feedforward",
        choices=["feedforward", "integral"],
        help="law whose gains are tuned: the feedforward law (6 gains) or the integral law (7) (default: %(default)s)",
    )
    tune_parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    tune_parser.set_defaults(func=_tune)

    refs = commands.add_parser(
        "references",
        help="score the analytic baselines on suites and cache the numbers quadform eval compares with",
        description="Evaluate feedforward, integral, tuned and tuned:robust (snap actions) on each suite and write "
        "their scores and the reference costs to baselines/analytic_scores.json, from which quadform eval reports "
        "every policy's score against the best analytic baseline of the suite. Rerun after changing the law, the "
        "suites, the tuned gains or the physics.",
    )
    refs.add_argument(
        "--suites",
        nargs="+",
        default=["quick", "standard", "robust", "obstacles"],
        choices=["quick", "standard", "robust", "obstacles"],
        help="suites to score the baselines on (default: all four; on obstacles also the cbf, cbf:tuned and apf laws)",
    )
    refs.add_argument("--out", default=None, help="JSON file (default: baselines/analytic_scores.json)")
    refs.add_argument(
        "--ceiling",
        action="store_true",
        help="score the centralised mpc oracle instead and add it to the file's ceiling section (never a baseline; "
        "slow: minutes per suite)",
    )
    refs.add_argument(
        "--replan-s",
        type=positive_float,
        default=None,
        help="with --ceiling: the oracle's time between re-plans [s] (default: every control step)",
    )
    refs.add_argument("--no-progress", action="store_true", help="no progress bar")
    refs.set_defaults(func=_references)

    robustness = commands.add_parser(
        "robustness",
        help="sweep each disturbance family's severity for the three laws: JSON and a figure",
        description="Fly the three consensus laws on the training task under each disturbance family at several "
        "severities (1 = the calibrated preset) and record the formation RMSE and the fraction of episodes that end "
        "early; writes robustness.json and robustness.png to --out.",
    )
    robustness.add_argument("--out", default="quadform_out/robustness", help="output folder (default: %(default)s)")
    robustness.add_argument(
        "--families", nargs="+", default=None, choices=DISTURBANCE_FAMILIES, help="families to sweep (default: all)"
    )
    robustness.add_argument(
        "--severities", nargs="+", type=float, default=None, help="severities (default: 0 0.5 1 2 4)"
    )
    robustness.add_argument("--no-progress", action="store_true", help="no progress bar")
    robustness.set_defaults(func=_robustness)

    video = commands.add_parser(
        "video",
        help="fly a policy through a scenario and write a GIF or MP4",
        description="Fly one episode under a policy and stream it to a video file, frame by frame (no frame is "
        "held in memory). .gif needs nothing more; .mp4 needs the video extra: pip install 'quadform-env[video]'.",
    )
    video.add_argument("--policy", required=True, help=BUILTIN_POLICIES)
    video.add_argument(
        "--scenario",
        default="train",
        choices=VIDEO_SCENARIOS,
        help="train: the training task; circle: its leader flying a 5 m circle in 60 s; paper: section V, 100 s; "
        "forest, gate, crossing: the obstacle layouts, 45 s (default: %(default)s)",
    )
    video.add_argument(
        "--out",
        required=True,
        help="the video: a path ending in .gif or .mp4 is the file, any other path a folder for "
        "video_<policy>_<scenario>.gif",
    )
    video.add_argument("--normalization", default=None, metavar="PATH|none", help=NORMALIZATION_HELP)
    video.add_argument(
        "--filter", choices=["cbf", "apf"], default=None, help="fly the policy through a collision-avoidance filter"
    )
    video.add_argument("--seed", type=int, default=0, help="reset seed (default: 0)")
    video.add_argument(
        "--frame-skip",
        type=positive_int,
        default=None,
        help=f"write one frame every K control steps (default: the smallest K with at most {VIDEO_FPS_TARGET:g} "
        "frames/s of real time: 4 on the paper's 100 Hz, 1 on the training task's 20 Hz)",
    )
    video.add_argument("--fps", type=positive_float, default=None, help="frames/s of the file (default: real time)")
    video.add_argument(
        "--seconds", type=positive_float, default=None, help="simulated time to record [s] (default: the episode)"
    )
    video.add_argument("--size", default="640x480", help="frame size WIDTHxHEIGHT in pixels (default: %(default)s)")
    video.add_argument(
        "--action-mode",
        default="snap",
        choices=["snap", "residual", "gains", "setpoint"],
        help="env action mode for built-in policies (a run folder knows its own)",
    )
    video.add_argument("--no-progress", action="store_true", help="no progress bar")
    video.set_defaults(func=_video)

    bench = commands.add_parser("bench", help="throughput of physics, envs, renderer and peers (MPE2, VMAS)")
    bench.add_argument("--quick", action="store_true", help="fewer sizes, shorter rounds (under a minute)")
    bench.add_argument(
        "--sections",
        nargs="+",
        choices=BENCH_SECTIONS,
        default=list(BENCH_SECTIONS),
        help="sections to run (default: all): physics, pettingzoo, vecenv, large_n, disturbances, safety (the CBF "
        "and APF filters' overhead among obstacles), cold_start, render, peers",
    )
    bench.add_argument(
        "--out",
        default="quadform_out/bench",
        help="a path ending in .json is the file written, any other path a folder for bench.json (default: "
        "%(default)s); checked before the bench runs",
    )
    bench.set_defaults(func=_bench)

    warm = commands.add_parser(
        "warmup",
        help="compile every kernel ahead of time, so that no first step waits on numba",
        description="Compile the environments' step, serial and threaded, with float32 and float64 observations "
        "(the nominal world's, and the one every world of built-in effects shares: each disturbance preset, the "
        "robust mixture), and the RK4 kernels of quadform_env.physics, into numba's on-disk cache "
        "(NUMBA_CACHE_DIR when set, else next to the sources). Each kernel takes up to 60 s on 2 cores the first "
        "time (minutes in all); a second run finds them all in the cache.",
    )
    warm.add_argument(
        "--worlds",
        nargs="+",
        default=["nominal", "robust"],
        choices=WARMUP_WORLDS + WARMUP_EXTRA_WORLDS,
        help="worlds to compile the step of (default: nominal and robust, whose step every world of built-in "
        "effects runs; large-teams: the step of teams of more than 256 agents)",
    )
    warm.add_argument(
        "--forms", nargs="+", default=list(WARMUP_FORMS), choices=WARMUP_FORMS, help="forms of the step (default: both)"
    )
    warm.add_argument(
        "--observations",
        nargs="+",
        default=list(WARMUP_OBSERVATIONS),
        choices=WARMUP_OBSERVATIONS,
        help="observation dtypes (default: both; the adapters return float32, the task float64)",
    )
    warm.add_argument(
        "--no-physics", action="store_true", help="skip the standalone RK4 kernels of quadform_env.physics"
    )
    warm.add_argument(
        "--no-safety", action="store_true", help="skip the kernels of the obstacles and the CBF safety filter"
    )
    warm.add_argument("--plan", action="store_true", help="list what would be compiled, and compile nothing")
    warm.add_argument("--no-progress", action="store_true", help="no progress bar")
    warm.set_defaults(func=_warmup)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f"quadform {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as error:
        from quadform_env.extras import BrokenExtra, MissingExtra

        user_errors = (UserError, ValueError, TypeError, KeyError, OSError, RuntimeError, MissingExtra, BrokenExtra)
        if os.environ.get("QUADFORM_DEBUG") or not isinstance(error, user_errors):
            raise
        message = str(error) if not isinstance(error, KeyError) else f"missing key {error}"
        print(f"quadform {args.command}: error: {' '.join(message.split())}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
