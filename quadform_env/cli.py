"""The ``quadform`` command line."""

from __future__ import annotations

import argparse
import sys


def _demo(args) -> int:
    from quadform_env.demo import run_demo

    run_demo(
        out_dir=args.out,
        topology=args.topology,
        variants=tuple(args.variants),
        horizon=args.horizon,
        figures=not args.no_figures,
        progress=not args.no_progress,
    )
    return 0


def _certificate(args) -> int:
    from quadform_env.control.certificate import stability_certificate
    from quadform_env.control.consensus import VARIANTS
    from quadform_env.control.graph import Topology

    topology = Topology.named(args.topology, args.followers, seed=args.seed)
    lam = None
    print(f"{topology!r}, dt = {args.dt} s")
    for variant in VARIANTS:
        certificate = stability_certificate(topology, variant=variant, dt=args.dt)
        lam = certificate.spectrum.real
        print(f"  {variant:<12} {certificate.verdict}")
    print(f"  eigenvalues of K^-1 (L + H): min {lam.min():.4f}, max {lam.max():.4f}")
    return 0


def _train(args) -> int:
    from training.train import train

    train(args)
    return 0


def _eval(args) -> int:
    from pathlib import Path

    from baselines.evaluation import format_report, report, resolve_policy, write_report

    policy, name, env_options, team = resolve_policy(args.policy, args.action_mode)
    result = report(policy, name, args.suite, env_options, team, progress=not args.no_progress)
    print(format_report(result))
    out = Path(args.out) if args.out else Path("quadform_out") / f"eval_{Path(name).stem or name}.json"
    write_report(result, out)
    print(f"wrote {out}")
    return 0


def _bench(args) -> int:
    from pathlib import Path

    from quadform_env.benchmarks.suite import run

    run(quick=args.quick, out=Path(args.out))
    return 0


def build_parser() -> argparse.ArgumentParser:
    from quadform_env.control.consensus import VARIANTS

    topologies = ["paper", "ring", "path", "star", "complete", "directed_path", "random", "geometric"]
    parser = argparse.ArgumentParser(prog="quadform", description="Formation control of quadrotors.")
    commands = parser.add_subparsers(dest="command", required=True)

    demo = commands.add_parser("demo", help="the paper's scenario under the three consensus laws")
    demo.add_argument("--out", default="quadform_out/demo", help="output folder (default: %(default)s)")
    demo.add_argument("--topology", default="paper", choices=topologies, help="follower graph (six followers)")
    demo.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    demo.add_argument("--horizon", type=float, default=None, help="episode length [s] (default 100)")
    demo.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    demo.add_argument("--no-progress", action="store_true", help="no progress bar")
    demo.set_defaults(func=_demo)

    cert = commands.add_parser("certificate", help="closed-loop error modes of the laws on a topology")
    cert.add_argument("--topology", default="paper", choices=topologies)
    cert.add_argument("--followers", type=int, default=6)
    cert.add_argument("--seed", type=int, default=0, help="seed of random topologies")
    cert.add_argument("--dt", type=float, default=0.01, help="control period [s]")
    cert.set_defaults(func=_certificate)

    from training.train import build_parser as train_parser

    train = commands.add_parser(
        "train", help="train PPO or SAC with one policy shared by all followers (SB3; Ray RLlib: --backend rllib)"
    )
    train_parser(train)
    train.set_defaults(func=_train)

    evaluate = commands.add_parser(
        "eval",
        help="score a policy against the consensus law",
        description="Score a policy against the reference consensus law on a fixed suite of scenarios and seeds. "
        "PATH is a trained run folder, a model.zip or an RLlib checkpoint folder; SB3 model files and RLlib "
        "checkpoints are pickles: load them only from sources you trust.",
    )
    evaluate.add_argument("--policy", required=True, help="feedforward, joint, printed, zero, random or PATH")
    evaluate.add_argument("--suite", default="standard", choices=["standard", "quick"])
    evaluate.add_argument(
        "--action-mode",
        default="snap",
        choices=["snap", "residual"],
        help="env action mode for built-in policies (a run folder knows its own)",
    )
    evaluate.add_argument("--out", default=None, help="JSON report (default: quadform_out/eval_<policy>.json)")
    evaluate.add_argument("--no-progress", action="store_true")
    evaluate.set_defaults(func=_eval)

    bench = commands.add_parser("bench", help="throughput of physics, envs and peers (MPE2, VMAS) in one run")
    bench.add_argument("--quick", action="store_true", help="fewer sizes, shorter rounds (under a minute)")
    bench.add_argument("--out", default="quadform_out/bench", help="folder for bench.json (default: %(default)s)")
    bench.set_defaults(func=_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, TypeError, OSError) as error:
        print(f"quadform {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
