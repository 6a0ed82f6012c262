"""The leaderboard: learned policies (several seeds each) and the analytic baselines, per suite.

Usage::

    python -m training.leaderboard --entry ppo-gains training/results/ppo_gains_s0 \\
        training/results/ppo_gains_s1 training/results/ppo_gains_s2 --suites standard robust

Every run folder is scored with its *final* ``model.zip``, or for a random-search run
(:mod:`training.ars`) the ``policy.npz`` its validation on training seeds chose (never a
checkpoint picked on the evaluation seeds), exactly as ``quadform eval --policy <run folder>
--suite <suite>`` scores it, so any per-seed number is reproduced by that command. For each
entry and suite the board holds:

- ``score`` against the paper's law (= 1.0; ``feedforward`` consensus law), per seed and as
  mean ± sample standard deviation (ddof = 1) over the seeds, overall and per scenario;
- ``against_best_analytic``: the score divided by that of the suite's best analytic baseline
  (:mod:`baselines.references`), overall and per scenario;
- ``against_best_per_scenario``: per scenario, the score divided by the best analytic score
  *on that scenario* (a stricter test: the best baseline may differ from scenario to scenario);
  like the suite's, only where the cached analytic costs apply (an entry trained in the
  ``residual`` mode pays only for its residual's effort, so its costs are not comparable);
- the training budget (follower transitions, wall-clock minutes on the machine that trained
  it), the seeds and the run folders.

The board also records the ``command`` that built it, the ``machine`` that scored it and the
``date`` (UTC).

``--update`` rescores only the ``--entry`` entries of the board at ``--out`` (a retrained entry,
or a new one) and keeps every other entry as that board scored it: the same order, new entries
last, the same ``--suites`` (a different list is refused). Its ``command`` is then the one that
rebuilds the whole board from scratch, and ``provenance_note`` says which entries were rescored
and when the others were scored. Rescore the whole board instead after a change to the scoring,
the suites or the analytic cache.

The analytic baselines are listed from the cache (``baselines/analytic_scores.json``), one
deterministic score each; the ceiling (the centralised ``mpc`` oracle, :mod:`baselines.mpc`) from
the same file's ``ceiling`` section, under the board's own ``ceiling`` key with its headroom over
``tuned``: it is not a decentralised law and never the best analytic baseline. The result goes
to ``training/results/leaderboard.json``, a
Markdown table (:func:`markdown_table`) to standard output, and each entry's learning curves
against wall-clock minutes (mean ± std over its seeds, :func:`training.plots.seed_band`) to
``<entry>_learning.png`` beside the JSON file. ``zero_action`` holds the zero action of each
action mode among the entries whose zero is not an analytic baseline (:func:`zero_action_rows`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import yaml

from baselines.loading import named_runs

DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "leaderboard.json"


def mean_std(values) -> dict:
    """``{"mean", "std", "n"}`` of finite ``values`` (std with ddof = 1; 0 for one value)."""
    values = [float(v) for v in values if v is not None and math.isfinite(v)]
    if not values:
        return {"mean": None, "std": None, "n": 0}
    std = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
    return {"mean": float(np.mean(values)), "std": std, "n": len(values)}


def run_budget(run_dir: Path) -> dict:
    """The training budget recorded in a run folder's ``config.yaml``."""
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    finished = config.get("finished") or {}
    return {
        "action_mode": (config.get("env_kwargs") or {}).get("action_mode", "snap"),
        "seed": config.get("seed"),
        "env_id": config.get("env_id"),
        "algo": config.get("algo"),
        "transitions": finished.get("timesteps_done"),
        "wall_minutes": None if finished.get("wall_seconds") is None else round(finished["wall_seconds"] / 60.0, 1),
        "command": config.get("command"),
    }


def score_run(run_dir: Path, suite: str, progress: bool = False) -> dict:
    """The report of ``quadform eval --policy run_dir --suite suite``, reduced to its scores."""
    from baselines.evaluation import report
    from baselines.loading import resolve_policy

    policy, name, options, team = resolve_policy(str(run_dir))
    result = report(policy, name, suite, options, team, progress=progress)
    best = result["against_best_analytic"]
    return {
        "score": result["score"],
        "per_scenario": result["score_per_scenario"],
        "against_best_analytic": best.get("score"),
        "against_best_analytic_per_scenario": best.get("per_scenario"),
        "against_best_here": best.get("best_per_scenario"),
        "best_analytic": best.get("best"),
        "formation_rmse_m": {k: v["formation_rmse_m"] for k, v in result["scenarios"].items()},
        "terminated_fraction": {k: v["terminated_fraction"] for k, v in result["scenarios"].items()},
    }


def entry_on_suite(runs: list[dict], suite: str) -> dict:
    """Aggregate the per-seed results ``runs`` of one entry on ``suite``."""
    scenarios = list(runs[0]["per_scenario"])
    out = {
        "score": mean_std(r["score"] for r in runs),
        "per_scenario": {s: mean_std(r["per_scenario"][s] for r in runs) for s in scenarios},
        "against_best_analytic": mean_std(r["against_best_analytic"] for r in runs),
        "best_analytic": runs[0]["best_analytic"],
        "per_seed": runs,
    }
    if all(r["against_best_analytic_per_scenario"] for r in runs):
        out["against_best_analytic_per_scenario"] = {
            s: mean_std(r["against_best_analytic_per_scenario"][s] for r in runs) for s in scenarios
        }
    if all(r.get("against_best_here") for r in runs):  # only where the cached costs apply
        out["against_best_per_scenario"] = {
            s: {"best": runs[0]["against_best_here"][s]["best"]}
            | mean_std(r["against_best_here"][s]["score"] for r in runs)
            for s in scenarios
        }
    return out


def _score_task(task: tuple[str, str]) -> dict:
    """:func:`score_run` of one ``(run folder, suite)`` in a worker process."""
    folder, suite = task
    return score_run(Path(folder), suite) | {"run": folder}


def build_leaderboard(entries: dict[str, list[Path]], suites: list[str], progress: bool = False, jobs: int = 1) -> dict:
    """The leaderboard of ``entries`` (name → run folders) on ``suites``, with the analytic baselines;
    ``jobs`` > 1 scores the runs in that many worker processes (the same numbers: each run is
    scored deterministically)."""
    from baselines.references import load_analytic_scores

    cache = load_analytic_scores()
    scored: dict[tuple[str, str], dict] = {}
    if jobs > 1:
        import concurrent.futures
        import multiprocessing

        tasks = [(str(folder), suite) for folders in entries.values() for folder in folders for suite in suites]
        context = multiprocessing.get_context("spawn")  # no fork of numba's threads
        with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=context) as pool:
            for task, result in zip(tasks, pool.map(_score_task, tasks), strict=True):
                scored[task] = result
                if progress:
                    print(f"{task[1]} {task[0]}: {result['score']:.3f}", file=sys.stderr)
    board: dict = {"suites": suites, "entries": {}, "analytic": {}, "ceiling": {}}
    for name, folders in entries.items():
        budgets = [run_budget(folder) for folder in folders]
        seeds = [b["seed"] for b in budgets]
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"entry {name!r}: its runs share seeds {seeds}; each seed must be a separate run")
        modes = {b["action_mode"] for b in budgets}
        if len(modes) != 1:
            raise ValueError(f"entry {name!r}: its runs act in different action modes {sorted(modes)}")
        record = {
            "action_mode": modes.pop(),
            "runs": [str(folder) for folder in folders],
            "seeds": seeds,
            "budget": {
                "transitions": mean_std(b["transitions"] for b in budgets),
                "wall_minutes": mean_std(b["wall_minutes"] for b in budgets),
                "per_run": budgets,
            },
            "suites": {},
        }
        for suite in suites:
            runs = []
            for folder in folders:
                if (str(folder), suite) in scored:
                    runs.append(scored[str(folder), suite])
                    continue
                runs.append(score_run(folder, suite, progress) | {"run": str(folder)})
                if progress:
                    print(f"{name} {suite} {folder}: {runs[-1]['score']:.3f}", file=sys.stderr)
            record["suites"][suite] = entry_on_suite(runs, suite)
        board["entries"][name] = record
    if cache is not None:
        for suite in suites:
            if suite in cache["suites"]:
                entry = cache["suites"][suite]
                board["analytic"][suite] = {
                    "best": entry["best"],
                    "scores": {n: b["score"] for n, b in entry["baselines"].items()},
                    "per_scenario": {n: b["score_per_scenario"] for n, b in entry["baselines"].items()},
                }
        board["ceiling"] = ceiling_rows(cache, suites)
    modes = sorted({record["action_mode"] for record in board["entries"].values()} - set(ZERO_IS_ANALYTIC))
    board["zero_action"] = zero_action_rows(modes, suites, progress)
    return board


#: Action modes whose zero action is an analytic baseline already on the board: the
#: ``gains`` and ``setpoint`` modes act through the feed-forward law (``feedforward``).
ZERO_IS_ANALYTIC = {"gains": "feedforward", "setpoint": "feedforward"}


def zero_action_rows(modes: list[str], suites: list[str], progress: bool = False) -> dict:
    """``{mode: {suite: {"score", "per_scenario", "against_best_analytic"}}}``: the zero action of
    each action mode scored like an entry (deterministic, one value), so that an entry below
    doing nothing in its own mode shows. ``against_best_analytic`` is ``None`` where the mode's
    costs are not comparable (``residual``: they charge only the residual's effort)."""
    from baselines.evaluation import report
    from baselines.loading import resolve_policy

    out: dict = {}
    for mode in modes:
        policy, _, options, team = resolve_policy("zero", mode)
        for suite in suites:
            result = report(policy, f"zero ({mode})", suite, options, team)
            out.setdefault(mode, {})[suite] = {
                "score": result["score"],
                "per_scenario": result["score_per_scenario"],
                "against_best_analytic": result["against_best_analytic"].get("score"),
            }
            if progress:
                print(f"zero action ({mode}) {suite}: {result['score']:.3f}", file=sys.stderr)
    return out


def ceiling_rows(cache: dict, suites: list[str]) -> dict:
    """The cache's ceiling (centralised oracles) on ``suites``: ``{suite: {"scores", "per_scenario",
    "headroom_over_tuned", "headroom_over_tuned_per_scenario"}}`` keyed by oracle name inside each."""
    section = (cache.get("ceiling") or {}).get("suites", {})
    out = {}
    for suite in suites:
        if suite in section:
            policies = section[suite]["policies"]
            out[suite] = {
                key: {n: p[source] for n, p in policies.items()}
                for key, source in (
                    ("scores", "score"),
                    ("per_scenario", "score_per_scenario"),
                    ("headroom_over_tuned", "headroom_over_tuned"),
                    ("headroom_over_tuned_per_scenario", "headroom_over_tuned_per_scenario"),
                )
            }
    return out


def _cell(stat: dict | None) -> str:
    if not stat or stat.get("mean") is None:
        return "–"
    return f"{stat['mean']:.3f} ± {stat['std']:.3f}"


def markdown_table(board: dict) -> str:
    """Policy × suite (and each scenario of the ``robust`` suite): score against the paper law,
    in parentheses the score against the suite's best analytic baseline (suite columns) or
    against the best analytic baseline on that scenario (scenario columns); the ceiling row
    gives its headroom over ``tuned`` in parentheses."""
    columns = []
    for suite in board["suites"]:
        columns.append((suite, None))
        if suite == "robust":
            first = next(iter(board["entries"].values()), None)
            if first is not None:
                columns += [(suite, s) for s in first["suites"][suite]["per_scenario"]]
    header = ["policy", "seeds", "budget"] + [s if sc is None else sc for s, sc in columns]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    from baselines.loading import SAFETY_BASELINES

    present = {n for a in board["analytic"].values() for n in a["scores"]}
    safety = tuple(n for n in SAFETY_BASELINES if n in present)  # the suites with obstacles
    for name in ("feedforward", "tuned", "tuned:robust", "tuned-integral:robust", *safety):
        cells = [f"`{name}` (analytic)", "–", "–"]
        for suite, scenario in columns:
            a = board["analytic"].get(suite)
            if a is None or name not in a["scores"]:
                cells.append("–")
            else:
                value = a["scores"][name] if scenario is None else a["per_scenario"][name][scenario]
                cells.append(f"{value:.3f}")
        lines.append("| " + " | ".join(cells) + " |")
    ceiling = board.get("ceiling", {})
    for name in sorted({n for c in ceiling.values() for n in c["scores"]}):
        cells = [f"`{name}` (ceiling: centralised oracle)", "–", "–"]
        for suite, scenario in columns:
            c = ceiling.get(suite)
            if c is None or name not in c["scores"]:
                cells.append("–")
                continue
            value = c["scores"][name] if scenario is None else c["per_scenario"][name][scenario]
            headroom = (
                c["headroom_over_tuned"][name]
                if scenario is None
                else (c["headroom_over_tuned_per_scenario"][name] or {}).get(scenario)
            )
            cells.append(f"{value:.3f}" + ("" if headroom is None else f" ({headroom:.2f}× tuned)"))
        lines.append("| " + " | ".join(cells) + " |")
    for mode, per_suite in (board.get("zero_action") or {}).items():
        cells = [f"zero action ({mode} mode)", "–", "–"]
        for suite, scenario in columns:
            row = per_suite.get(suite)
            value = None if row is None else row["score"] if scenario is None else row["per_scenario"].get(scenario)
            cells.append("–" if value is None else f"{value:.3f}")
        lines.append("| " + " | ".join(cells) + " |")
    for name, record in board["entries"].items():
        budget = record["budget"]
        transitions = budget["transitions"]["mean"]
        minutes = budget["wall_minutes"]["mean"]
        cells = [f"**{name}**", str(len(record["seeds"])), f"{transitions / 1e6:.1f} M, {minutes:.0f} min"]
        for suite, scenario in columns:
            s = record["suites"][suite]
            if scenario is None:
                cells.append(f"{_cell(s['score'])} ({_cell(s['against_best_analytic'])})")
            else:
                per = s.get("against_best_per_scenario", {}).get(scenario)
                cells.append(f"{_cell(s['per_scenario'][scenario])} ({_cell(per)})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def board_command(entries: dict, suites: list[str], jobs: int = 1) -> str:
    """The ``python -m training.leaderboard`` command that builds a board of ``entries`` (name →
    run folders) on ``suites`` from scratch."""
    return (
        "python -m training.leaderboard "
        + " ".join(f"--entry {name} {' '.join(str(p) for p in folders)}" for name, folders in entries.items())
        + f" --suites {' '.join(suites)}"
        + (f" --jobs {jobs}" if jobs > 1 else "")
    )


def previous_board(path: Path, suites: list[str]) -> dict:
    """The board at ``path`` that ``--update`` changes; ``ValueError`` if there is none or it was
    scored on other suites than ``suites``."""
    if not path.is_file():
        raise ValueError(f"--update: there is no board at {path} to update; build one without --update")
    board = json.loads(path.read_text())
    if list(board.get("suites", [])) != list(suites):
        raise ValueError(
            f"--update: the board at {path} holds the suites {board.get('suites')}, not {suites}; pass "
            f"--suites {' '.join(board.get('suites', []))} or rebuild the whole board"
        )
    return board


def merged_board(previous: dict, update: dict, jobs: int = 1) -> dict:
    """``previous`` with the entries of ``update`` (a board of the rescored entries) in place of
    its own of the same names, new names last: its analytic rows, ceiling and date from
    ``update``, its zero-action rows those of ``update`` over ``previous``'s, its ``command`` the
    one that rebuilds the merged board, and a ``provenance_note`` naming what was rescored."""
    entries = dict(previous["entries"])
    entries.update(update["entries"])
    rescored = list(update["entries"])
    kept = [name for name in previous["entries"] if name not in update["entries"]]
    board = dict(update) | {"entries": entries}
    board["zero_action"] = dict(previous.get("zero_action") or {}) | dict(update.get("zero_action") or {})
    runs = {name: record["runs"] for name, record in entries.items()}
    board["command"] = board_command(runs, update["suites"], jobs)
    note = f"the entries {', '.join(rescored)} were rescored with --update on {update['date']}"
    if kept:
        note += f"; the others ({', '.join(kept)}) come from the board of {previous['date']}"
        if previous.get("provenance_note"):
            note += f" ({previous['provenance_note']})"
    board["provenance_note"] = note
    return board


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m training.leaderboard", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--entry", nargs="+", action="append", required=True, metavar=("NAME", "RUN"),
        help="an entry's name and its run folders (one per seed); repeat for more entries",
    )  # fmt: skip
    parser.add_argument(
        "--suites", nargs="+", default=["standard", "robust"], choices=["standard", "quick", "robust", "obstacles"]
    )
    parser.add_argument("--out", default=str(DEFAULT_OUT), help=f"the JSON file (default {DEFAULT_OUT.name})")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes that score the runs (1)")
    parser.add_argument(
        "--update", action="store_true", help="rescore only these entries of the board at --out; keep the others"
    )
    parser.add_argument("--no-progress", action="store_true")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        entries = named_runs(args.entry, "--entry")
    except ValueError as error:
        parser.error(str(error))
    out = Path(args.out)
    if out.suffix != ".json":
        parser.error(f"--out must be a .json file, got {out}")
    if args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    previous = None
    if args.update:
        try:
            previous = previous_board(out, args.suites)
        except ValueError as error:
            parser.error(str(error))
    board = build_leaderboard(entries, args.suites, progress=not args.no_progress, jobs=args.jobs)
    command = board_command(entries, args.suites, args.jobs)
    from quadform_env.provenance import provenance

    board |= provenance(command)  # the machine and the date beside the command
    if previous is not None:
        board = merged_board(previous, board, args.jobs)
    out.parent.mkdir(parents=True, exist_ok=True)
    from .plots import seed_band

    for name, folders in entries.items():
        if len(folders) > 1:
            config = yaml.safe_load((folders[0] / "config.yaml").read_text())
            suite = config.get("eval", {}).get("suite", "quick")  # runs before the validation suites used quick
            reference = {"reference": f"consensus law (feedforward) = 1 ({suite} suite)"}
            if config.get("decision") == "episode":
                from baselines.suites import validation_suite

                suite = validation_suite({**(config.get("env_kwargs") or {}), **(config.get("task_options") or {})})
                label = "1 − J / J_ref" if config.get("reward") == "ratio" else "ln(J_ref / J)"
                reference = {
                    "reference": f"consensus law (feedforward) = 1, {suite} suite",
                    "return_label": f"{label} per episode\n(training)",
                }
            if config.get("base"):  # random search validates against its base law, or from scratch the paper's
                against = config.get("validation_reference", config["base"])
                reference = {"reference": f"{against} = 1, validation seeds"}
            figure = seed_band(
                folders, out.parent / f"{name}_learning.png", f"{name}: {len(folders)} seeds", x="wall", **reference
            )
            board["entries"][name]["learning_curve"] = figure.name  # beside the JSON file
    out.write_text(json.dumps(board, indent=1) + "\n")
    print(markdown_table(board))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
