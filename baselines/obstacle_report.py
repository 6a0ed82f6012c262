r"""The safety table of the ``obstacles`` suite, and the figure of the paths through the gate.

Usage::

    python -m baselines.obstacle_report [--runs NAME RUN [RUN ...]] [--out docs/results/obstacles.json]
        [--figure docs/figures/gate_paths.png]

For each policy (the paper's law and the tuned law without a filter, the ``cbf``, ``cbf:tuned``
and ``apf`` laws of :mod:`baselines.safety`, and every learned entry given with ``--runs``, each
of its run folders scored as ``quadform eval --policy <run> --suite obstacles`` scores it) and each
layout of the suite, the JSON holds what the scorer reports (:mod:`baselines.rollout`):

- ``unsafe_fraction`` (episodes ended by an obstacle or a collision), obstacle hits and
  collisions, the least clearance [m] over the episodes and its mean, the completed fraction
  and the re-formed fraction (completed with the largest slot error below 0.5 m at the end;
  deadlocks behind an obstacle are not);
- for the filtered laws the follower-steps with an infeasible QP, and ``unsafe_while_feasible``
  (episodes that ended unsafe with no infeasible step: the filter's claim says 0);
- the cost ratio against the paper's law (``score``) and against the ``cbf`` law
  (``against_cbf`` = J_cbf / J per layout, geometric mean over layouts).

A learned entry's rows give the mean ± std over its seeds. With ``--select`` the JSON also holds
the grids the filters' defaults were chosen from (:func:`select`, on validation seeds). The
figure draws, seen from above, the followers' and the leader's paths through one ``gate``
episode of the suite (seed 4100) for the paper's law, the ``cbf`` law and the ``apf`` law.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "docs" / "results" / "obstacles.json"
DEFAULT_FIGURE = ROOT / "docs" / "figures" / "gate_paths.png"
#: The policies of the table, by their names in ``quadform eval --policy``.
ANALYTIC = ("feedforward", "tuned", "cbf", "cbf:tuned", "apf")
#: The ``gate`` episode of the figure (the suite's first gate seed).
FIGURE_SEED = 4100
SAFETY_KEYS = (
    "unsafe_fraction", "obstacle_hits", "collisions", "min_clearance_m", "mean_min_clearance_m", "completed_fraction",
    "reformed_fraction", "infeasible_steps", "unsafe_while_feasible", "cost",
)  # fmt: skip


def policy_rows(policy_spec: str) -> dict:
    """The report of one policy (name or run folder) on the ``obstacles`` suite: its per-layout
    safety summary and its score."""
    from .loading import resolve_policy
    from .scoring import report

    policy, name, options, team = resolve_policy(policy_spec)
    result = report(policy, name, "obstacles", options, team)
    layouts = {k: {key: v.get(key) for key in SAFETY_KEYS} for k, v in result["scenarios"].items()}
    return {"score": result["score"], "layouts": layouts, "reference": result["reference_scenarios"]}


def against(rows: dict, reference: dict) -> float:
    """J_ref / J per layout, geometric mean over the layouts."""
    ratios = [reference["layouts"][k]["cost"] / rows["layouts"][k]["cost"] for k in rows["layouts"]]
    return float(math.exp(np.mean(np.log(ratios))))


def _mean_std(values) -> dict:
    values = [float(v) for v in values if v is not None]
    if not values:
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(np.mean(values)), "std": float(np.std(values, ddof=1)) if len(values) > 1 else 0.0,
            "n": len(values)}  # fmt: skip


def build(runs: dict[str, list[str]], progress: bool = True) -> dict:
    """The table's JSON (module docstring)."""
    say = print if progress else (lambda *a, **k: None)
    policies: dict = {}
    for name in ANALYTIC:
        say(f"obstacles: {name}", file=sys.stderr)
        policies[name] = policy_rows(name)
    reference = {"layouts": {k: {"cost": v["cost"]} | {key: v.get(key) for key in SAFETY_KEYS}
                             for k, v in policies["cbf"]["reference"].items()}}  # fmt: skip
    for rows in policies.values():
        rows["against_cbf"] = against(rows, policies["cbf"])
        rows.pop("reference")
    learned: dict = {}
    for name, folders in runs.items():
        seeds = []
        for folder in folders:
            say(f"obstacles: {name} {folder}", file=sys.stderr)
            rows = policy_rows(folder)
            rows.pop("reference")
            rows["against_cbf"] = against(rows, policies["cbf"])
            rows["run"] = str(folder)
            seeds.append(rows)
        summary = {
            "seeds": seeds,
            "score": _mean_std(s["score"] for s in seeds),
            "against_cbf": _mean_std(s["against_cbf"] for s in seeds),
            "layouts": {
                layout: {key: _mean_std(s["layouts"][layout][key] for s in seeds) for key in SAFETY_KEYS}
                for layout in seeds[0]["layouts"]
            },
        }
        learned[name] = summary
    return {"reference_law_unfiltered": reference, "analytic": policies, "learned": learned}


#: The grids the filters' defaults were chosen from, on the ``obstacles-validation`` seeds.
SELECTION_GRIDS = {
    "cbf": [{"rates": (rate,) * 4} for rate in (1.5, 2.0, 2.5, 3.0)],
    "apf": [{"gain": gain, "influence": influence} for gain in (2.0, 10.0) for influence in (1.5, 2.5)],
}


def select(progress: bool = True) -> dict:
    """Each grid point of :data:`SELECTION_GRIDS` scored on ``obstacles-validation``: its unsafe
    episodes and its score against the paper's law; the chosen point has the fewest unsafe
    episodes, then the highest score."""
    from .safety import FILTERS
    from .scoring import report

    out: dict = {}
    for name, grid in SELECTION_GRIDS.items():
        rows = []
        for options in grid:
            result = report(FILTERS[name](**options), name, "obstacles-validation", {"action_mode": "snap"})
            unsafe = sum(round(s["unsafe_fraction"] * s["episodes"]) for s in result["scenarios"].values())
            rows.append({"options": {k: list(v) if isinstance(v, tuple) else v for k, v in options.items()},
                         "unsafe_episodes": unsafe, "score": result["score"]})  # fmt: skip
            if progress:
                print(f"select {name} {options}: {unsafe} unsafe, score {result['score']:.3f}", file=sys.stderr)
        best = min(rows, key=lambda r: (r["unsafe_episodes"], -(r["score"] or 0.0)))
        out[name] = {"grid": rows, "chosen": best["options"]}
    return out


def gate_paths(path: Path, seed: int = FIGURE_SEED) -> Path:
    """The figure: the paths through the gate of seed ``seed`` for the paper's law, cbf and apf."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quadform_env.envs.render import FOLLOWER_COLOURS
    from quadform_env.task.config import build_task

    from .consensus import ConsensusPolicy
    from .safety import CBFFilter, PotentialField

    fig, axes = plt.subplots(3, 1, figsize=(10.5, 8.0), sharex=True)
    for ax, (title, wrapper) in zip(
        axes,
        (("paper's law", None), ("paper's law + CBF filter", CBFFilter), ("paper's law + APF", PotentialField)),
        strict=True,
    ):
        task = build_task(obstacles="gate")
        obs = task.reset(seed=seed)
        policy = ConsensusPolicy.for_task(task) if wrapper is None else wrapper(task=task)
        o = task.team.obstacles
        active = o.active[0]
        trace, end = [task.team.state[0, :, :3].copy()], ""
        for _ in range(task.max_cycles):
            actions, _ = policy.predict(obs.reshape(-1, obs.shape[-1]))
            result = task.step(actions.reshape(1, task.num_followers, 4))
            obs = result.observations
            trace.append(task.team.state[0, :, :3].copy())
            if result.terminated[0]:
                end = f" — ended at {task.team.time[0]:.1f} s: {task.describe_termination(0)}"
                break
        trace = np.array(trace)
        for k, (c, r) in enumerate(zip(o.center[0, active], o.radius[0, active], strict=True)):
            ax.add_patch(
                plt.Circle((c[0], c[1]), r, color="#b08e6e", alpha=0.6, lw=0, label="obstacle" if k == 0 else None)
            )
        for i in range(task.num_followers):
            colour = np.array(FOLLOWER_COLOURS[i % len(FOLLOWER_COLOURS)]) / 255
            ax.plot(trace[:, i, 0], trace[:, i, 1], color=colour, lw=1.2, label=f"follower {i}")
        ax.plot(trace[:, -1, 0], trace[:, -1, 1], color="k", lw=1.6, ls="--", label="leader")
        ax.plot(trace[-1, :, 0], trace[-1, :, 1], "o", color="k", ms=3)
        ax.set_title(title + end, fontsize=10)
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
        ax.set_xlim(-3, 27)
        ax.set_ylim(-4, 4)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("x [m]")
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.suptitle(f"Through the gate (obstacles suite, gate seed {seed}; seen from above)", fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.obstacle_report",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--runs", nargs="+", action="append", default=[], metavar=("NAME", "RUN"),
                        help="a learned entry's name and its run folders (one per seed); repeat for more")  # fmt: skip
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="the JSON file")
    parser.add_argument("--figure", default=str(DEFAULT_FIGURE), help="the figure of the gate paths (.png)")
    parser.add_argument(
        "--select", action="store_true", help="also score the filters' selection grids on obstacles-validation"
    )
    parser.add_argument("--no-progress", action="store_true")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from .loading import named_runs

    try:
        runs = {name: [str(p) for p in folders] for name, folders in named_runs(args.runs, "--runs").items()}
    except ValueError as error:
        parser.error(str(error))
    from quadform_env.provenance import provenance

    command = "python -m baselines.obstacle_report" + "".join(f" --runs {n} {' '.join(f)}" for n, f in runs.items())
    command += " --select" if args.select else ""
    data = build(runs, progress=not args.no_progress)
    if args.select:
        data["selection"] = select(progress=not args.no_progress)
    data |= provenance(command)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {out}")
    print(f"wrote {gate_paths(Path(args.figure))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
