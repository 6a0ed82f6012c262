"""Tables and figures of the docs, generated from the JSON files the project's commands write.

Any Markdown file (``README.md``, ``docs/**/*.md``) may hold blocks::

    <!-- generated: NAME -->
    ...written by this script...
    <!-- end generated -->

each marker on a line of its own. ``python docs/generate.py`` rewrites every block from its
source (:data:`BLOCKS`: NAME → the JSON files and the function that renders them);
``python docs/generate.py --check`` rewrites nothing and exits with status 1, naming each block
that differs from what its JSON gives. An unknown NAME, an opening marker without its end or a
JSON without its provenance (``command``, ``machine``, ``date`` at its top level) is an error
(status 2). Every table ends with a line naming the command, the machine and the date that
produced its JSON.

``--figures`` redraws the figures that come from committed JSON (``docs/figures/board.png``,
``speed.png``, ``robustness.png``); ``--paper`` reruns ``quadform demo`` (about 1.5 min) and
copies its ``metrics.json`` to ``docs/results/demo_metrics.json`` and its figures to
``docs/figures/paper_*.png``; ``--episode`` records ``docs/figures/episode.gif`` with
``quadform video``. The Sphinx build (``docs/conf.py``) runs the check and fails on a stale
block.

Run from anywhere; paths are relative to the repository root.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
FIGURES = ROOT / "docs" / "figures"

OPEN = re.compile(r"^<!-- generated: (?P<name>[A-Za-z0-9_.-]+) -->$")
CLOSE = "<!-- end generated -->"
#: Anything that looks like a marker but is not one of the two forms above (a typo must not
#: leave a table unchecked).
MARKER_LIKE = re.compile(r"^\s*<!--\s*(generated\b|end generated\b)")


class GenerateError(Exception):
    """A malformed block, an unknown name or a source without what its table needs."""


# ----------------------------------------------------------------------------------- sources


def load(relative: str) -> dict:
    """The JSON file at ``relative`` (to the repository root), with its provenance checked."""
    path = ROOT / relative
    if not path.is_file():
        raise GenerateError(f"{relative}: no such file (the source of a generated block)")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise GenerateError(f"{relative}: not valid JSON ({error})") from None
    missing = [key for key in ("command", "machine", "date") if not data.get(key)]
    if missing:
        raise GenerateError(f"{relative}: no {', '.join(missing)} at its top level (the provenance of its tables)")
    return data


def provenance_line(relative: str, data: dict) -> str:
    """``Produced by `command`; machine: …; date: …; source: `file`.``, with the note on how the
    provenance was recovered where the file carries one."""
    line = (
        f"Produced by `{compact_command(data['command'])}`; machine: {data['machine']}; "
        f"date: {_date(data['date'])}; source: `{relative}`."
    )
    if data.get("provenance_note"):
        note = data["provenance_note"]
        line += f" Provenance: {note[0].upper() + note[1:]}."
    return line


def compact_command(command: str) -> str:
    """``command`` with runs of arguments that differ only in a trailing number written as a
    shell brace expansion (``…_s0 …_s1 …_s2`` → ``…_s{0,1,2}``), which the shell expands back."""
    words, out, k = command.split(" "), [], 0
    while k < len(words):
        match = re.fullmatch(r"(.*?)(\d+)", words[k])
        run = [words[k]]
        if match:
            stem = match[1]
            while k + len(run) < len(words) and re.fullmatch(re.escape(stem) + r"\d+", words[k + len(run)]):
                run.append(words[k + len(run)])
        if len(run) > 1 and match[1] and not re.search(r"[{},\s]", match[1]):
            out.append(match[1] + "{" + ",".join(w[len(match[1]) :] for w in run) + "}")
        else:
            out.extend(run)
        k += len(run)
    return " ".join(out)


def _date(stamp: str) -> str:
    """``2026-12-23T20:01:51Z`` → ``2026-12-23 20:01 UTC``; a bare date stays as it is."""
    match = re.fullmatch(r"(\d{4}-\d{2}-\d{2})T(\d{2}:\d{2})(:\d{2})?Z", stamp)
    return f"{match[1]} {match[2]} UTC" if match else stamp


# -------------------------------------------------------------------------------- formatting


def _cell(text) -> str:
    """A Markdown table cell: pipes escaped."""
    return str(text).replace("|", "\\|")


def table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def fixed(value, digits: int = 3) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def mean_std(stat: dict | None, digits: int = 3) -> str:
    """``mean ± std`` of a ``{"mean", "std", "n"}`` record; ``–`` where there is none."""
    if not stat or stat.get("mean") is None:
        return "–"
    return f"{stat['mean']:.{digits}f} ± {stat['std']:.{digits}f}"


def rate(value) -> str:
    """A rate with an SI prefix: 2.37 M, 519, 8.5 k."""
    if value is None:
        return "–"
    for factor, prefix in ((1e9, " G"), (1e6, " M"), (1e3, " k")):
        if abs(value) >= factor:
            return f"{value / factor:.3g}{prefix}"
    return f"{value:.3g}"


def percent(value, digits: int = 0) -> str:
    return "–" if value is None else f"{100 * value:.{digits}f} %"


def ratio(row: dict) -> str:
    """``26.7× (15.9–36.0×)``: a peer ratio's median and range over the rounds."""
    return f"{row['ratio']:.1f}× ({row['ratio_min']:.1f}–{row['ratio_max']:.1f}×)"


# ---------------------------------------------------------------------------- the paper demo

DEMO = "docs/results/demo_metrics.json"
#: Rows of the paper scenario's table: metrics.json key, label, format.
PAPER_ROWS = (
    ("status", "status", None),
    ("final_error_m", "final formation error [m]", "{:.3e}"),
    ("settle_time_5cm_s", "below 5 cm from [s]", "{:.2f}"),
    ("settle_time_1cm_s", "below 1 cm from [s]", "{:.2f}"),
    ("final_yaw_error_rad", "final yaw error [rad]", "{:.3e}"),
    ("leader_altitude_error_m", "leader |z − h_d| [m]", "{:.3e}"),
    ("leader_yaw_error_rad", "leader |ψ − ψ_d| [rad]", "{:.3e}"),
    ("max_tilt_rad", "max tilt [rad]", "{:.4f}"),
    ("thrust_min_N", "thrust min [N]", "{:.3f}"),
    ("thrust_max_N", "thrust max [N]", "{:.3f}"),
)


def _status(status: str) -> str:
    return status.replace("terminated at t = ", "ended at ").replace(" s: ", " s: ")


def paper_metrics() -> str:
    data = load(DEMO)
    variants = data["variants"]
    rows = []
    for key, label, fmt in PAPER_ROWS:
        cells = []
        for metrics in variants.values():
            value = metrics[key]
            cells.append("–" if value is None else _status(value) if fmt is None else fmt.format(value))
        rows.append([label, *cells])
    for channel in ("position", "yaw"):
        rows.append(
            [f"certificate, {channel} [1/s]", *(f"{m['certificate'][channel]:+.4f}" for m in variants.values())]
        )
    header = ["", *(f"`{name}`" for name in variants)]
    return table(header, rows) + "\n\n" + provenance_line(DEMO, data)


def paper_summary() -> str:
    data = load(DEMO)
    variants = data["variants"]
    sentences = []
    stable = [name for name, m in variants.items() if m["status"] == "ok"]
    for name in stable:
        m = variants[name]
        sentences.append(
            f"`{name}`: formation error {m['final_error_m']:.1e} m at the end, below 5 cm from "
            f"{m['settle_time_5cm_s']:.1f} s and below 1 cm from {m['settle_time_1cm_s']:.1f} s "
            f"(certificate {m['certificate']['position']:+.3f} 1/s)."
        )
    for name, m in variants.items():
        if name not in stable:
            sentences.append(
                f"`{name}`: {_status(m['status'])} (certificate {m['certificate']['position']:+.4f} 1/s: unstable)."
            )
    return "\n".join(f"- {s}" for s in sentences) + "\n\n" + provenance_line(DEMO, data)


# ------------------------------------------------------------------------ analytic baselines

ANALYTIC = "baselines/analytic_scores.json"


def analytic_scores() -> str:
    data = load(ANALYTIC)
    rows = []
    for suite, entry in data["suites"].items():
        best = entry["baselines"][entry["best"]]["score"]
        for name, baseline in entry["baselines"].items():
            score = f"**{baseline['score']:.3f}**" if name == entry["best"] else f"{baseline['score']:.3f}"
            against = "1.000 (best)" if name == entry["best"] else f"{baseline['score'] / best:.3f}"
            rows.append([suite, f"`{name}`", score, against])
    header = ["suite", "policy", "score against the paper's law", "against the suite's best analytic baseline"]
    note = f"Action mode `{data['action_mode']}`; the best baseline of each suite in bold."
    return table(header, rows) + "\n\n" + note + " " + provenance_line(ANALYTIC, data)


def analytic_worlds() -> str:
    data = load(ANALYTIC)
    entry = data["suites"]["robust"]
    worlds = list(entry["reference_cost"])
    rows = []
    for name, baseline in entry["baselines"].items():
        per = baseline["score_per_scenario"]
        best_here = {w: max(b["score_per_scenario"][w] for b in entry["baselines"].values()) for w in worlds}
        rows.append([f"`{name}`", *(_bold_if(per[w], per[w] == best_here[w]) for w in worlds)])
    note = "Score against the paper's law per world of the `robust` suite; the best baseline of each world in bold."
    return table(["policy", *(f"`{w}`" for w in worlds)], rows) + "\n\n" + note + " " + provenance_line(ANALYTIC, data)


def _bold_if(value: float, bold: bool, digits: int = 3) -> str:
    return f"**{value:.{digits}f}**" if bold else f"{value:.{digits}f}"


def builtin_scores() -> str:
    rows, sources = [], []
    for name, label in BUILTIN_POLICIES:
        relative = f"docs/results/eval_{name}.json"
        data = load(relative)
        scenarios = list(data["score_per_scenario"])
        terminated = " / ".join(percent(data["scenarios"][s]["terminated_fraction"]) for s in scenarios)
        rows.append(
            [f"`{name}` ({label})", fixed(data["score"]), *(fixed(data["score_per_scenario"][s]) for s in scenarios)]
            + [terminated]
        )
        sources.append((relative, data))
    suites = {data["suite"] for _, data in sources}
    if len(suites) != 1:
        raise GenerateError(f"builtin-scores: the eval reports are of different suites {sorted(suites)}")
    header = ["policy", "score", *scenarios, f"terminated ({' / '.join(scenarios)})"]
    lines = [provenance_line(relative, data) for relative, data in sources]
    return table(header, rows) + "\n\n" + "\n".join(f"- {line}" for line in lines)


#: The built-in policies of ``builtin-scores``, each scored by ``quadform eval``.
BUILTIN_POLICIES = (
    ("feedforward", "reference"),
    ("joint", "centralised oracle"),
    ("printed", "eqs. 9–10 as printed"),
    ("zero", "zero snap"),
    ("random", "uniform actions"),
)


# ------------------------------------------------------------------------------ leaderboard

TORCHRL_ROUTE = "docs/results/torchrl_route.json"


def torchrl_route() -> str:
    """The TorchRL routes side by side (``python -m quadform_env.benchmarks.torchrl_route``): env-
    and agent-steps/s and µs per call of each route and batch, then the native env's ratios to the
    wrapper routes and to the task step alone."""
    data = load(TORCHRL_ROUTE)
    followers = data["followers"]
    rows = []
    for row in data["rows"]:
        rate = row["env_steps_per_s"]
        rows.append(
            [
                f"`{row['route']}`",
                str(row["teams"]),
                f"{rate:.4g}",
                f"{followers * rate:.4g}",
                f"{1e6 * row['teams'] / rate:.1f}",
            ]
        )
    native = {r["teams"]: r["env_steps_per_s"] for r in data["rows"] if r["route"] == "native"}
    task = {r["teams"]: r["env_steps_per_s"] for r in data["rows"] if r["route"] == "task"}
    wrappers = [r for r in data["rows"] if r["route"].startswith("wrapper")]
    lines = []
    for row in wrappers:
        if row["teams"] in native:
            ratio = native[row["teams"]] / row["env_steps_per_s"]
            lines.append(f"{ratio:.1f}× `{row['route']}` at {row['teams']} team(s)")
    text = table(["route", "teams", "env-steps/s", "agent-steps/s", "µs per call"], rows)
    if lines:
        text += "\n\nThe native env's speed: " + "; ".join(lines)
        if native:
            largest = max(native)
            slowest = min(r["env_steps_per_s"] for r in wrappers)
            text += f"; at {largest} teams {native[largest] / slowest:.0f}× the slowest wrapper route"
        text += "."
    if task:
        shares = [f"{task[b] / native[b]:.2f}× at {b}" for b in sorted(task) if b in native]
        text += " Its time per step over the task step's alone (TorchRL's own machinery): " + ", ".join(shares) + "."
    versions = data["versions"]
    text += (
        f" torch {versions['torch']}, torchrl {versions['torchrl']}, {versions['torch_threads']} torch thread; "
        "zero actions with auto-reset on the training task."
    )
    return text + "\n\n" + provenance_line(TORCHRL_ROUTE, data)


#: The shipped tuned gains, by the name of the baseline that flies them.
TUNED = {
    "tuned": "baselines/tuned/standard.json",
    "tuned:robust": "baselines/tuned/robust.json",
    "tuned-integral:robust": "baselines/tuned/robust_integral.json",
}


def _gains(values: list[float]) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"


def tuned_gains() -> str:
    """The gains of each shipped tuned baseline, with its search: candidates, wall time, the
    tuning score and the certificate's largest real part."""
    rows, lines = [], []
    for name, relative in TUNED.items():
        data = load(relative)
        rows.append(
            [
                f"`{name}` ({data['law']} law, `{data['suite']}` suite)",
                f"α_p = {_gains(data['alpha_p'])}, α_ψ = {_gains(data['alpha_psi'])}",
                f"{_spaced(data['evaluations'])} candidates in {data['wall_s'] / 60:.0f} min",
                f"{math.exp(-data['objective']):.3f}",
                f"{data['certificate_max_real_part']:+.3f}",
            ]
        )
        lines.append(provenance_line(relative, data))
    header = ["baseline", "gains", "search", "tuning score", "certificate max Re [1/s]"]
    note = (
        "The tuning score is the geometric mean over the suite's scenarios of J_ref/J on the tuning seeds; the "
        "certificate's largest real part is at the suite's control periods."
    )
    return table(header, rows) + "\n\n" + note + " " + " ".join(lines)


BOARD = "training/results/leaderboard.json"
#: The analytic baselines that the zero action of an action mode equals, where one does: the
#: ``gains`` and ``setpoint`` modes act through the feed-forward law, and pay the whole command.
ZERO_ACTION_OF = {"feedforward": "the zero action of the `gains` and `setpoint` modes"}


@dataclass
class BoardRow:
    name: str
    analytic: bool
    against: dict  # suite -> {"mean", "std", "n"} against the suite's best analytic baseline
    score: dict  # suite -> {"mean", "std", "n"} against the paper's law
    seeds: int | None = None
    budget: str = "–"

    @property
    def standing(self) -> float | None:
        """Geometric mean over the suites of the mean score against each suite's best analytic
        baseline; ``None`` when a suite has none (the residual mode's costs are not comparable)."""
        values = [self.against[s]["mean"] if self.against.get(s) else None for s in self.against]
        if not values or any(v is None or v <= 0 for v in values):
            return None
        return math.exp(sum(math.log(v) for v in values) / len(values))

    @property
    def is_zero_action(self) -> bool:
        return self.name in ZERO_ACTION_OF or self.name.startswith("zero action")

    def label(self) -> str:
        if not self.analytic:
            return f"**{self.name}**"
        if self.name.startswith("zero action"):
            return self.name
        extra = ZERO_ACTION_OF.get(self.name)
        return f"`{self.name}` (analytic{'; ' + extra if extra else ''})"


def board_rows(data: dict) -> list[BoardRow]:
    """Every entry and every analytic baseline of the board, best first (by
    :attr:`BoardRow.standing`); rows without a standing follow, in the board's order."""
    suites = data["suites"]
    rows = []
    for name in next(iter(data["analytic"].values()))["scores"]:
        against, score = {}, {}
        for suite in suites:
            entry = data["analytic"][suite]
            value = entry["scores"][name]
            score[suite] = {"mean": value, "std": 0.0, "n": 1}
            against[suite] = {"mean": value / entry["scores"][entry["best"]], "std": 0.0, "n": 1}
        rows.append(BoardRow(name, True, against, score))
    for mode, per_suite in (data.get("zero_action") or {}).items():
        rows.append(
            BoardRow(
                f"zero action ({mode} mode)",
                True,
                {s: {"mean": per_suite[s]["against_best_analytic"], "std": 0.0, "n": 1} for s in suites},
                {s: {"mean": per_suite[s]["score"], "std": 0.0, "n": 1} for s in suites},
            )
        )
    for name, record in data["entries"].items():
        budget = record["budget"]
        rows.append(
            BoardRow(
                name,
                False,
                {s: record["suites"][s]["against_best_analytic"] for s in suites},
                {s: record["suites"][s]["score"] for s in suites},
                seeds=len(record["seeds"]),
                budget=f"{budget['transitions']['mean'] / 1e6:.1f} M, {budget['wall_minutes']['mean']:.0f} min",
            )
        )
    ranked = sorted((r for r in rows if r.standing is not None), key=lambda r: -r.standing)
    return ranked + [r for r in rows if r.standing is None]


def _suite_cell(row: BoardRow, suite: str) -> str:
    if row.analytic:
        against = row.against[suite]["mean"]
        return f"{'–' if against is None else f'{against:.3f}'} ({row.score[suite]['mean']:.3f})"
    return f"{mean_std(row.against[suite])} ({mean_std(row.score[suite])})"


def board() -> str:
    data = load(BOARD)
    suites = data["suites"]
    rows = board_rows(data)
    header = ["rank", "policy", "seeds", "budget", *(f"`{s}`" for s in suites)]
    body = []
    for k, row in enumerate(rows, start=1):
        rank = str(k) if row.standing is not None else "–"
        seeds = "–" if row.seeds is None else str(row.seeds)
        body.append([rank, row.label(), seeds, row.budget, *(_suite_cell(row, s) for s in suites)])
    best = ", ".join(f"`{data['analytic'][s]['best']}` on `{s}`" for s in suites)
    note = (
        "Each suite's cell: the score against the suite's best analytic baseline "
        f"({best}), in parentheses against the paper's law; learned entries as mean ± std over their seeds. "
        "Ranked by the geometric mean of the first number over the suites; entries without it (the `residual` "
        "mode, whose costs charge only the residual's effort) are not ranked. Budget: follower transitions and "
        "wall-clock minutes per run."
    )
    return table(header, body) + "\n\n" + note + "\n\n" + board_worlds(data) + "\n\n" + provenance_line(BOARD, data)


def board_worlds(data: dict, suite: str = "robust") -> str:
    """Per world of ``suite``: each learned entry's score against the best analytic baseline on
    that world (mean ± std over seeds), and each analytic baseline's."""
    if suite not in data["suites"]:
        return ""
    analytic = data["analytic"][suite]
    worlds = list(next(iter(analytic["per_scenario"].values())))
    best_here = {w: max(analytic["per_scenario"].values(), key=lambda p: p[w])[w] for w in worlds}
    names_here = {w: max(analytic["per_scenario"], key=lambda n: analytic["per_scenario"][n][w]) for w in worlds}
    rows = []
    for name, per in analytic["per_scenario"].items():
        rows.append([f"`{name}` (analytic)", *(f"{per[w] / best_here[w]:.3f}" for w in worlds)])
    for name, record in data["entries"].items():
        per = record["suites"][suite].get("against_best_per_scenario") or {}
        rows.append([f"**{name}**", *(mean_std(per.get(w)) for w in worlds)])
    best = ", ".join(f"`{w}`: `{names_here[w]}`" for w in worlds)
    note = f"Per world of the `{suite}` suite, the score against the best analytic baseline on that world ({best})."
    return table(["policy", *(f"`{w}`" for w in worlds)], rows) + "\n\n" + note


def board_summary(top: int = 3) -> str:
    data = load(BOARD)
    suites = data["suites"]
    rows = board_rows(data)
    learned = [r for r in rows if not r.analytic and r.standing is not None][:top]
    shown = [r for r in rows if (r.analytic and r.standing is not None) or r in learned]
    body = [
        [str(rows.index(r) + 1), r.label(), *(_suite_cell(r, s) for s in suites)]
        for r in sorted(shown, key=lambda r: rows.index(r))
    ]
    ceiling_suites = _ceiling_suites()
    if all(s in ceiling_suites for s in suites):
        analytic = load(ANALYTIC)["suites"]
        cells = []
        for s in suites:
            c = ceiling_suites[s]["policies"]["mpc"]
            best = analytic[s]["baselines"][analytic[s]["best"]]["score"]
            cells.append(f"{c['score'] / best:.3f} ({c['score']:.3f})")
        body.insert(0, ["–", "`mpc` (ceiling: centralised oracle, not ranked)", *cells])
    note = (
        f"The top {len(learned)} learned entries of {len(data['entries'])}, the analytic baselines and the `mpc` "
        "ceiling; each cell the score against the suite's best analytic baseline, in parentheses against the "
        "paper's law."
    )
    header = ["rank", "policy", *(f"`{s}`" for s in suites)]
    tail = (
        " " + _ceiling_provenance({s: ceiling_suites[s] for s in suites})
        if all(s in ceiling_suites for s in suites)
        else ""
    )
    return table(header, body) + "\n\n" + note + " " + provenance_line(BOARD, data) + tail


def _ceiling_suites() -> dict:
    """The ``ceiling`` section's suites of the analytic scores (``{}`` where there is none)."""
    return (load(ANALYTIC).get("ceiling") or {}).get("suites", {})


def _ceiling_provenance(suites: dict) -> str:
    """One line for the ceiling's runs: each suite's command and date, the machine(s), the source."""
    runs, machines, notes = [], [], []
    for suite, entry in suites.items():
        missing = [key for key in ("command", "machine", "date") if not entry.get(key)]
        if missing:
            raise GenerateError(f"{ANALYTIC}: the ceiling of suite {suite!r} has no {', '.join(missing)}")
        runs.append(f"`{compact_command(entry['command'])}` ({_date(entry['date'])})")
        machines += [entry["machine"]] if entry["machine"] not in machines else []
        notes += ["recovered"] if entry.get("provenance_note") else []
    line = f"Ceiling produced by {', '.join(runs)}; machine: {'; '.join(machines)}; source: `{ANALYTIC}` (`ceiling`)."
    if notes:
        line += " Provenance: the dates are those of the commits that wrote each suite's ceiling."
    return line


def ceiling() -> str:
    """The ``mpc`` ceiling per suite: its score against the paper's law and against the suite's
    best analytic baseline, its headroom over ``tuned`` and over the best learned entry, and its
    collisions, per scenario."""
    analytic = load(ANALYTIC)
    board_data = load(BOARD)
    suites = _ceiling_suites()
    if not suites:
        raise GenerateError(f"{ANALYTIC}: no ceiling section (run `quadform references --ceiling`)")
    rows = []
    for suite, entry in suites.items():
        cached = analytic["suites"][suite]
        best = cached["best"]
        best_score = cached["baselines"][best]["score"]
        learned = [
            (name, record["suites"][suite]["score"]["mean"])
            for name, record in board_data["entries"].items()
            if suite in board_data["suites"] and record["suites"].get(suite, {}).get("score")
        ]
        top_learned = max(learned, key=lambda kv: kv[1]) if learned else None
        for name, c in entry["policies"].items():
            collisions = sum(c["collisions"].values())
            episodes_with = ", ".join(f"{w} {n}" for w, n in c["collisions"].items() if n) or "none"
            rows.append(
                [
                    f"`{suite}`",
                    f"`{name}`",
                    f"{c['score']:.3f}",
                    f"{c['score'] / best_score:.3f} (`{best}`)",
                    fixed(c["headroom_over_tuned"]),
                    "–" if top_learned is None else f"{c['score'] / top_learned[1]:.3f} (`{top_learned[0]}`)",
                    f"{collisions} ({episodes_with})",
                ]
            )
    header = ["suite", "oracle", "score", "× best analytic", "× `tuned`", "× best learned", "collisions"]
    note = (
        "The centralised oracle's score against the paper's law, and its ratio to the suite's best analytic "
        "baseline, to `tuned` and to the learned entry with the highest mean score on the board (where the board "
        "scores that suite); collisions: episodes that ended in one, by scenario. It reads the whole true state and "
        "plans with the nominal model, so it is no bound where the model is wrong (see the text)."
    )
    sources = provenance_line(ANALYTIC, analytic) + " " + provenance_line(BOARD, board_data)
    return table(header, rows) + "\n\n" + note + " " + _ceiling_provenance(suites) + " " + sources


def ceiling_worlds(suite: str = "robust") -> str:
    """The ceiling's score per scenario of ``suite`` and its headroom over ``tuned`` there."""
    entry = _ceiling_suites().get(suite)
    if entry is None:
        raise GenerateError(f"{ANALYTIC}: no ceiling for suite {suite!r}")
    rows = []
    for name, c in entry["policies"].items():
        over = c["headroom_over_tuned_per_scenario"] or {}
        rows.append([f"`{name}`", *(f"{v:.3f} ({fixed(over.get(w))}×)" for w, v in c["score_per_scenario"].items())])
    worlds = list(next(iter(entry["policies"].values()))["score_per_scenario"])
    note = (
        f"Per scenario of `{suite}`: the score against the paper's law, in parentheses the ratio to `tuned` (whose "
        "scores are the analytic scores')."
    )
    sources = _ceiling_provenance({suite: entry}) + " " + provenance_line(ANALYTIC, load(ANALYTIC))
    return table(["oracle", *(f"`{w}`" for w in worlds)], rows) + "\n\n" + note + " " + sources


def ars_seeds(entry: str = "ars-residual", suite: str = "robust") -> str:
    data = load(BOARD)
    record = data["entries"][entry]["suites"][suite]
    seeds = data["entries"][entry]["seeds"]
    per_seed = record["per_seed"]
    worlds = list(per_seed[0]["against_best_analytic_per_scenario"])
    rows = [[f"`{w}`", *(f"{r['against_best_analytic_per_scenario'][w]:.4f}" for r in per_seed)] for w in worlds]
    note = (
        f"`{entry}` on the `{suite}` suite, per world and seed: the score against the suite's best analytic baseline "
        f"(`{record['best_analytic']}`) on that world."
    )
    return table(["world", *(f"seed {s}" for s in seeds)], rows) + "\n\n" + note + " " + provenance_line(BOARD, data)


# --------------------------------------------------------------------------------- searches


#: The hidden layers of training.search's network names.
NETWORK_SIZES = {"tiny": "32-32", "small": "64-64", "medium": "128-128", "large": "256-256"}


def _net(params: dict) -> str:
    return NETWORK_SIZES.get(params["network"], params["network"])


def _transitions(value: float) -> str:
    return f"{value / 1e6:.1f} M" if value >= 1e6 else f"{value / 1e3:.0f} k"


def _search(relative: str, columns: list[tuple[str, Callable[[dict], str]]]) -> str:
    data = load(relative)
    trials = sorted(data["trials"], key=lambda t: -t["value"])
    rows = [[f"{t['number']}{' (recipe)' if t.get('recipe') else ''}", *(fn(t) for _, fn in columns)] for t in trials]
    note = f"{len(trials)} trials, best first; sampler: {data['sampler']}."
    return table(["trial", *(c for c, _ in columns)], rows) + "\n\n" + note + " " + provenance_line(relative, data)


def _p(key: str, fmt: str = "{}") -> Callable[[dict], str]:
    return lambda t: fmt.format(t["params"][key])


def _entropy(t: dict) -> str:
    value = t["params"]["target_entropy"]
    return value if isinstance(value, str) else f"{value:g}".replace("-", "−")


def ppo_search() -> str:
    return _search(
        "training/results/ppo_search/search.json",
        [
            ("lr", _p("learning_rate", "{:.1e}")),
            ("n_steps", _p("n_steps")),
            ("minibatches", _p("minibatches")),
            ("epochs", _p("n_epochs")),
            ("γ", _p("gamma", "{:g}")),
            ("λ", _p("gae_lambda", "{:g}")),
            ("clip", _p("clip_range", "{:g}")),
            ("log σ₀", lambda t: f"{t['params']['log_std_init']:g}".replace("-", "−")),
            ("net", lambda t: _net(t["params"])),
            ("team reward", lambda t: "yes" if t["params"]["team_reward"] else "no"),
            ("warm-up", _p("critic_warmup")),
            ("ρ", _p("residual_scale", "{:g}")),
            ("transitions", lambda t: _transitions(t["transitions"])),
            ("score", lambda t: f"{t['value']:.3f}"),
        ],
    )


def sac_search() -> str:
    return _search(
        "training/results/sac_search/search.json",
        [
            ("lr", _p("learning_rate", "{:.1e}")),
            ("batch", _p("batch_size")),
            ("grad steps", _p("gradient_steps")),
            ("γ", _p("gamma", "{:g}")),
            ("τ", _p("tau", "{:g}")),
            ("starts", _p("learning_starts")),
            ("H target", _entropy),
            ("log σ₀", lambda t: f"{t['params']['log_std_init']:g}".replace("-", "−")),
            ("net", lambda t: _net(t["params"])),
            ("warm-up", _p("critic_warmup")),
            ("ρ", _p("residual_scale", "{:g}")),
            ("transitions", lambda t: _transitions(t["transitions"])),
            ("score", lambda t: f"{t['value']:.3f}"),
        ],
    )


def ars_search() -> str:
    return _search(
        "training/results/ars_search/search.json",
        [
            ("α", _p("step_size", "{:.2e}")),
            ("ν", _p("noise", "{:.3f}")),
            ("P", _p("directions")),
            ("m", _p("seeds_per_direction")),
            ("ρ", _p("residual_scale", "{:g}")),
            ("iterations", lambda t: str(t["iterations"])),
            ("last W", lambda t: f"{t['value']:.4f}"),
            ("best W", lambda t: f"{t['best_validation_score']:.4f}"),
        ],
    )


#: The recipe searches, one per action mode and learner: (mode, learner, search folder).
RECIPE_SEARCHES = (
    ("gains", "PPO", "ppo_gains_search"),
    ("gains", "SAC", "sac_gains_search"),
    ("gains", "episodic PPO", "ppo_episodic_gains_search"),
    ("gains", "episodic SAC", "sac_episodic_gains_search"),
    ("gains", "MAPPO", "mappo_gains_search"),
    ("gains", "IPPO", "ippo_gains_search"),
    ("gains", "RLlib PPO", "rllib_ppo_gains_search"),
    ("setpoint", "PPO", "ppo_setpoint_search"),
    ("setpoint", "SAC", "sac_setpoint_search"),
    ("setpoint", "MAPPO", "mappo_setpoint_search"),
    ("setpoint", "IPPO", "ippo_setpoint_search"),
    ("setpoint", "RLlib PPO", "rllib_ppo_setpoint_search"),
    ("residual", "PPO", "ppo_search"),
    ("residual", "SAC", "sac_residual_search"),
    ("residual", "ARS", "ars_search"),
    ("residual", "MAPPO", "mappo_residual_search"),
    ("residual", "IPPO", "ippo_residual_search"),
    ("residual", "RLlib PPO", "rllib_ppo_residual_search"),
    ("snap", "PPO", "ppo_snap_search"),
    ("snap", "SAC", "sac_snap_search"),
    ("snap", "MAPPO", "mappo_snap_search"),
    ("snap", "IPPO", "ippo_snap_search"),
    ("snap", "RLlib PPO", "rllib_ppo_snap_search"),
    ("snap", "episodic PPO (linear law)", "ppo_episodic_linear_search"),
    ("snap", "episodic PPO (integral law, robust)", "ppo_episodic_integral_search"),
    ("snap", "episodic SAC (linear law)", "sac_episodic_linear_search"),
    ("snap", "episodic SAC (integral law, robust)", "sac_episodic_integral_search"),
)
#: Searches with a table of their own (ppo-search, sac-search, ars-search).
OWN_TABLES = ("ppo_search", "sac_search", "ars_search")
#: A search's best trial replaces the recipe only if it beats the recipe's own trial by this
#: much (one training seed per trial: smaller gaps are within the trials' seed-to-seed spread).
ADOPT_MARGIN = 0.02


def _search_path(folder: str) -> str:
    return f"training/results/{folder}/search.json"


def search_decision(data: dict) -> tuple[dict | None, dict]:
    """The recipe's own trial of a search (None where it ran none) and the trial whose values
    are the recipe now: the best trial if it beats the recipe's trial by :data:`ADOPT_MARGIN`
    (or if there is no recipe trial), else the recipe's trial."""
    recipe = next((t for t in data["trials"] if t.get("recipe")), None)
    best = data["best"]
    if recipe is None or best["value"] - recipe["value"] >= ADOPT_MARGIN:
        return recipe, best
    return recipe, recipe


def _outcome(recipe: dict | None, decided: dict, best: dict) -> str:
    if recipe is None:
        return f"trial {decided['number']} is the recipe"
    if decided is not recipe:
        return f"trial {decided['number']} is the recipe (+{decided['value'] - recipe['value']:.3f})"
    gain = best["value"] - recipe["value"]
    return "the recipe stands" + ("" if best["number"] == recipe["number"] else f" (best trial {gain:+.3f})")


def _task(options: dict) -> str:
    if options.get("algo", "ars") == "ars":
        return f"`training.ars --disturbances {options['disturbances']}`"
    if options.get("episodic_options") is not None:
        return f"`training.episodic {options['episodic_options']}`".replace(" `", "`")
    return f"`{options['env']}`"


def recipe_searches() -> str:
    rows, sources = [], []
    for mode, learner, folder in RECIPE_SEARCHES:
        data = load(_search_path(folder))
        recipe, decided = search_decision(data)
        outcome = _outcome(recipe, decided, data["best"])
        options = data["options"]
        rows.append([mode, learner, _task(options), f"{len(data['trials'])} × {options['minutes']:g} min",
                     "–" if recipe is None else f"{recipe['value']:.3f}",
                     f"{data['best']['value']:.3f} (trial {data['best']['number']})", outcome])  # fmt: skip
        sources.append(f"- {learner}, {mode}: {provenance_line(_search_path(folder), data)}")
    header = ["action mode", "learner", "task", "trials", "the recipe's trial", "best trial", "outcome"]
    note = (
        f"Each value is a trial's final validation score on training seeds 900–999 (against the paper's law; "
        f"ARS: against its base law), one training seed per trial. A best trial becomes the recipe when it beats "
        f"the recipe's own trial by at least {ADOPT_MARGIN}; the residual PPO and ARS searches ran no recipe "
        f"trial. Sources:"
    )
    return table(header, rows) + "\n\n" + note + "\n\n" + "\n".join(sources)


#: The gains-mode recipe trials whose deterministic actions the guide tabulates (learner, run):
#: ``python -m training.actions <run> --out training/results/gains_actions/<file>.json``.
GAINS_ACTIONS = (
    ("PPO", "ppo_gains_search/trials/t000", "ppo"),
    ("MAPPO", "mappo_gains_search/trials/t000", "mappo"),
    ("IPPO", "ippo_gains_search/trials/t000", "ippo"),
    ("RLlib PPO", "rllib_ppo_gains_search/trials/t000", "rllib_ppo"),
)


def gains_actions() -> str:
    """The mean (and std) of each gains-mode recipe trial's deterministic action per gain, next
    to its validation score and the tuned gains in the same box."""
    rows, sources = [], []
    for learner, run, name in GAINS_ACTIONS:
        relative = f"training/results/gains_actions/{name}.json"
        data = load(relative)
        if data["run"] != f"training/results/{run}":
            raise GenerateError(f"{relative}: it holds the actions of {data['run']}, not training/results/{run}")
        search = load(_search_path(run.split("/")[0]))
        value = next(t["value"] for t in search["trials"] if t["run"] == data["run"])
        cells = [f"{m:+.2f} ({s:.2f})".replace("-", "−") for m, s in zip(data["mean"], data["std"], strict=True)]
        rows.append([learner, f"{value:.3f}", *cells])
        sources.append(f"- {learner}: {provenance_line(relative, data)}")
    header = ["learner (recipe trial)", "validation score", *(f"a[{k}]" for k in range(len(rows[0]) - 2))]
    note = (
        "Each cell the mean of the deterministic action over every follower and control step of the `validation` "
        "suite, in parentheses its standard deviation; actions in the box's units ([−1, 1] per gain). Sources:"
    )
    return table(header, rows) + "\n\n" + note + "\n\n" + "\n".join(sources)


def _cell_of(key: str, value) -> str:
    if value is None:  # SAC's log_std_init: SB3's random initialisation of the log-std layer
        return "SB3's"
    if key == "learning_rate":
        return f"{value:.1e}"
    if key == "network":
        return NETWORK_SIZES.get(value, value)
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:g}".replace("-", "−") if isinstance(value, float) else str(value)


def search_trials(folder: str) -> Callable[[], str]:
    """The trials of one recipe search, best first, the recipe's trial marked."""

    def block() -> str:
        relative = _search_path(folder)
        keys = list(load(relative)["trials"][0]["params"])
        columns = [(key, lambda t, key=key: _cell_of(key, t["params"][key])) for key in keys]
        columns += [("transitions", lambda t: _transitions(t["transitions"])), ("score", lambda t: f"{t['value']:.3f}")]
        return _search(relative, columns)

    return block


# ------------------------------------------------------------------------------- robustness

ROBUSTNESS = "docs/figures/robustness.json"


def robustness() -> str:
    data = load(ROBUSTNESS)
    families = data["families"]
    severities = next(iter(next(iter(families.values())).values()))["severity"]
    rows = []
    for family, laws in families.items():
        for law, series in laws.items():
            if series["severity"] != severities:
                raise GenerateError(f"{ROBUSTNESS}: {family}/{law} has other severities than the first family")
            cells = [f"{r:.3f} ({percent(t)})" for r, t in zip(series["rmse_m"], series["terminated"], strict=True)]
            rows.append([f"`{family}`", f"`{law}`", *cells])
    header = ["family", "law", *(f"severity {s:g}" for s in severities)]
    note = "Formation RMSE [m] and, in parentheses, the fraction of episodes that ended early."
    return table(header, rows) + "\n\n" + note + " " + provenance_line(ROBUSTNESS, data)


# ------------------------------------------------------------------------------------ bench

BENCH = "docs/results/bench.json"


def bench() -> str:
    data = load(BENCH)
    parts = [_bench_physics(data), _bench_envs(data), _bench_peers(data), _bench_robust(data), _bench_rest(data)]
    return "\n\n".join(p for p in parts if p) + "\n\n" + provenance_line(BENCH, data)


def _bench_physics(data: dict) -> str:
    peak = data.get("peak")
    header = ["quadrotors", "kernel (float64)", "kernel (float32)", "numpy"]
    if peak:
        header += ["GFLOP/s (float64)", "of peak (float64)", "of peak (float32)"]
    rows = []
    for count, row in data["physics"].items():
        cells = [_spaced(int(count)), rate(row.get("kernel")), rate(row.get("kernel_float32"))]
        cells.append(rate(row.get("numpy")))
        if peak:
            cells += [f"{row['flop_rate'] / 1e9:.3g}", percent(row["of_peak"]), percent(row["of_peak_float32"])]
        rows.append(cells)
    text = "Physics: agent-substeps/s of the RK4 step (the inner loop in every stage).\n\n" + table(header, rows)
    if peak:
        text += (
            f"\n\nMachine peak of a vectorised FMA loop: {peak['serial'] / 1e9:.3g} GFLOP/s on one thread, "
            f"{peak['threaded'] / 1e9:.3g} on {peak['threads']} (float32: {peak['serial_float32'] / 1e9:.3g} and "
            f"{peak['threaded_float32'] / 1e9:.3g}); {peak['flops_per_agent_substep']} flops per agent-substep in "
            f"float64, {peak['flops_per_agent_substep_float32']} in float32."
        )
        turn = peak.get("in_turn")
        if turn:
            text += (
                f" Timed in turn with the FMA loop ({turn['rounds']} rounds), the float64 kernel at "
                f"{_spaced(turn['quadrotors'])} quadrotors runs at {percent(turn['of_peak'])} of the peak "
                f"({percent(turn['of_peak_min'])}–{percent(turn['of_peak_max'])} over the rounds)."
            )
    return text


def _bench_envs(data: dict) -> str:
    pz = data["pettingzoo"]
    text = (
        f"PettingZoo `formation_v0`, the paper's team ({pz['followers']} followers): "
        f"{rate(pz['env_steps_per_s'])} env-steps/s, {rate(pz['agent_steps_per_s'])} agent-steps/s "
        f"({pz['us_per_step']:.1f} µs per step).\n\n"
    )
    rows = [[b, str(row["agents"]), rate(row["agent_steps_per_s"])] for b, row in data["vecenv"].items()]
    text += "SB3 `FormationVecEnv` (one sub-env per follower) against the number of teams B:\n\n"
    text += table(["B", "followers", "agent-steps/s"], rows)
    large = data.get("large_n") or {}
    if large:
        rows = [
            [f"`{name}`", _spaced(row["followers"]), _spaced(row["edges"]), f"{row['steps_per_s']:.3g}"]
            + [rate(row["agent_steps_per_s"])]
            for name, row in large.items()
        ]
        text += "\n\nOne team of many followers:\n\n"
        text += table(["graph", "followers", "directed links", "steps/s", "agent-steps/s"], rows)
    return text


def _bench_peers(data: dict) -> str:
    peers = data.get("peers") or {}
    mpe, vmas = peers.get("mpe2_simple_spread"), peers.get("vmas_simple_spread")
    lines = []
    if vmas:
        rows = [
            [b, rate(row["ours_agent_steps_per_s"]), rate(row["agent_steps_per_s"]), ratio(row)]
            for b, row in vmas.items()
        ]
        lines.append(
            "VMAS `simple_spread` (7 agents per env) against the VecEnv at the same B, timed in turn "
            "(agent-steps/s, medians over the rounds; the ratio's median and range):\n\n"
            + table(["B", "quadform", "VMAS", "quadform / VMAS"], rows)
        )
    if mpe:
        lines.append(
            f"MPE2 `{mpe['env']}` ({mpe['agents']} agents), timed in turn with `formation_v0` "
            f"({mpe['rounds']} rounds): "
            f"{rate(mpe['agent_steps_per_s'])} agent-steps/s against {rate(mpe['ours_agent_steps_per_s'])}; "
            f"`formation_v0` is {ratio(mpe)} faster per agent-step."
        )
    missing = [label for label, row in (("MPE2", mpe), ("VMAS", vmas)) if not row]
    for peer, error in (peers.get("import_errors") or {}).items():
        lines.append(f"{peer}: {error}")
    if missing:
        lines.append(f"{' and '.join(missing)}: not installed when this JSON was written (no comparison).")
    return "\n\n".join(lines)


def _bench_robust(data: dict) -> str:
    rows_in = data.get("disturbances") or {}
    if not rows_in:
        return ""
    worlds = list(next(iter(rows_in.values())))

    def cell(world: str, r: dict) -> str:
        spread = "" if world == "nominal" else f", {100 * r['overhead_q1']:+.0f} … {100 * r['overhead_q3']:+.0f} %"
        return f"{rate(r['agent_steps_per_s'])} ({100 * r['overhead']:+.0f} %{spread})"

    rows = [[b, *(cell(w, r) for w, r in row.items())] for b, row in rows_in.items()]
    return (
        "The training task (residual actions) in the nominal world and under each disturbance preset: "
        "agent-steps/s and, in parentheses, the time overhead over nominal (timed in turn in short slices: the "
        "median of the rounds' ratios, and their quartiles).\n\n" + table(["B", *(f"`{w}`" for w in worlds)], rows)
    )


def _bench_rest(data: dict) -> str:
    lines = []
    cold = data.get("cold_start")
    if cold:
        line = (
            f"Cold start (a fresh process, empty compilation cache): import {cold['import_s']:.2f} s; first reset and "
            f"step {cold['first_step_s']:.1f} s ({cold['first_step_cpu_s']:.1f} s of CPU)"
        )
        if "threaded_first_step_s" in cold:
            line += (
                f"; a VecEnv of {cold['threaded_teams']} teams, which compiles the threaded step: "
                f"{cold['threaded_first_step_s']:.1f} s"
            )
        if "robust_first_step_s" in cold:
            line += (
                f"; the `robust` world (the step every world of built-in effects shares): "
                f"{cold['robust_first_step_s']:.1f} s with the compile worker, "
                f"{cold['robust_alone_first_step_s']:.1f} s without (`QUADFORM_COMPILE_WORKER=0`)"
            )
        lines.append(line + ".")
    render = data.get("render")
    if render:
        width, height = render["size"]
        encoders = ", ".join(
            f"{name.upper()} {render[f'{name}_frames_per_s']:.0f}"
            for name in ("gif", "mp4")
            if render.get(f"{name}_frames_per_s")
        )
        lines.append(
            f"Rendering, the paper's team at {width}×{height} (`rgb_array`, headless): {render['frames_per_s']:.0f} "
            f"frames/s; `env.step` + `env.render()` {render['env_step_render_per_s']:.0f}/s; streaming to file "
            f"{encoders or '–'} frames/s."
        )
    return "\n\n".join(lines)


def bench_summary() -> str:
    data = load(BENCH)
    peers = data.get("peers") or {}
    mpe, vmas = peers.get("mpe2_simple_spread"), peers.get("vmas_simple_spread")
    rows = []
    if mpe:
        rows.append(
            [
                "PettingZoo, the paper's team",
                "1",
                rate(mpe["ours_agent_steps_per_s"]),
                f"MPE2 `{mpe['env']}`",
                rate(mpe["agent_steps_per_s"]),
                ratio(mpe),
            ]
        )
    else:
        pz = data["pettingzoo"]
        rows.append(["PettingZoo, the paper's team", "1", rate(pz["agent_steps_per_s"]), "MPE2", "–", "–"])
    if vmas:
        for b, row in vmas.items():
            rows.append(
                [
                    "SB3 VecEnv",
                    b,
                    rate(row["ours_agent_steps_per_s"]),
                    "VMAS `simple_spread`",
                    rate(row["agent_steps_per_s"]),
                    ratio(row),
                ]
            )
    else:
        for b, row in data["vecenv"].items():
            rows.append(["SB3 VecEnv", b, rate(row["agent_steps_per_s"]), "VMAS", "–", "–"])
    header = ["quadform", "B", "agent-steps/s", "peer", "agent-steps/s", "quadform / peer"]
    missing = [label for label, row in (("MPE2", mpe), ("VMAS", vmas)) if not row]
    note = "Peers timed in turn with our env, round by round; a ratio is the median of the rounds' (range)."
    if missing:
        note += f" {' and '.join(missing)} not installed for this run: no ratio."
    return table(header, rows) + "\n\n" + note + " " + provenance_line(BENCH, data)


# ------------------------------------------------------------------------------------- fuzz

FUZZ = "docs/results/fuzz.json"


#: How many termination reasons (or combinations of them) the fuzz block names; the rest are summed.
FUZZ_REASONS_SHOWN = 6


def fuzz() -> str:
    data = load(FUZZ)
    refused = sum(data["refused_at_construction"].values())
    kinds = ", ".join(f"{n} {kind}" for kind, n in data["refused_at_construction"].items())
    rows = [
        [
            f"{data['minutes']:.1f}",
            _spaced(data["agent_steps"]),
            f"{_spaced(data['configurations'])} ({refused} refused at construction{': ' + kinds if kinds else ''})",
            _spaced(data["values_checked"]),
            str(data["nonfinite"]),
            str(data["beyond_float32"]),
            str(data["unexpected_errors"]),
        ]
    ]
    header = ["minutes", "agent-steps", "configurations", "values checked", "non-finite", "beyond float32"]
    text = table(header + ["unexpected errors"], rows)
    terminations = sorted(data["terminations"].items(), key=lambda kv: -kv[1])
    if terminations:
        shown, rest = terminations[:FUZZ_REASONS_SHOWN], terminations[FUZZ_REASONS_SHOWN:]
        text += "\n\nTeam episodes that ended early, by reason (the most frequent): " + "; ".join(
            f"{reason} {_spaced(n)}" for reason, n in shown
        )
        if rest:
            count = sum(n for _, n in rest)
            text += f"; {len(rest)} other combinations of reasons {_spaced(count)}"
        text += "."
    return text + "\n\n" + provenance_line(FUZZ, data)


def _spaced(n: int) -> str:
    return f"{n:,}".replace(",", " ")


# ---------------------------------------------------------------------------------- blocks

#: NAME → (its JSON sources, relative to the repository root; the renderer).
# -------------------------------------------------------------------------------- obstacles
OBSTACLES = "docs/results/obstacles.json"
BENCH_SAFETY = "docs/results/bench_safety.json"
#: The policies of the obstacles tables, as the report names them.
OBSTACLE_POLICIES = {
    "feedforward": "the paper's law",
    "tuned": "`tuned`",
    "cbf": "`cbf` (paper's law + CBF filter)",
    "cbf:tuned": "`cbf:tuned`",
    "apf": "`apf` (paper's law + APF)",
}


def _value(stat):
    """A number, or a {mean, std} dict's mean (learned entries)."""
    return stat["mean"] if isinstance(stat, dict) else stat


def _unsafe_cell(layout: dict) -> str:
    unsafe = _value(layout["unsafe_fraction"])
    return percent(unsafe)


def _qp_cell(layout: dict) -> str:
    infeasible = layout.get("infeasible_steps")
    if _value(infeasible) is None:
        return "–"
    if isinstance(infeasible, dict):
        return f"{infeasible['mean']:.0f} ± {infeasible['std']:.0f} ({_value(layout['unsafe_while_feasible']):.0f})"
    return f"{infeasible} ({layout['unsafe_while_feasible']})"


def obstacles_safety() -> str:
    data = load(OBSTACLES)
    rows = []
    policies = [(OBSTACLE_POLICIES[k], v) for k, v in data["analytic"].items()]
    policies += [(f"`{name}` (learned, {len(v['seeds'])} seeds)", v) for name, v in data["learned"].items()]
    for label, entry in policies:
        for layout, values in entry["layouts"].items():
            rows.append(
                [
                    label,
                    f"`{layout}`",
                    _unsafe_cell(values),
                    fixed(_value(values["obstacle_hits"]), 1) if isinstance(values["obstacle_hits"], dict)
                    else str(values["obstacle_hits"]),
                    fixed(_value(values["collisions"]), 1) if isinstance(values["collisions"], dict)
                    else str(values["collisions"]),
                    fixed(_value(values["min_clearance_m"]), 3),
                    percent(_value(values["completed_fraction"])),
                    percent(_value(values["reformed_fraction"])),
                    _qp_cell(values),
                ]
            )  # fmt: skip
    header = ["policy", "layout", "unsafe", "obstacle hits", "collisions", "least clearance [m]", "completed",
              "re-formed", "infeasible QP steps (unsafe while feasible)"]  # fmt: skip
    note = (
        "10 episodes per layout; unsafe: episodes ended by an obstacle or a collision; least clearance: the smallest "
        "surface distance of any follower to any obstacle over the episodes (negative: inside); re-formed: completed "
        "with the largest slot error below 0.5 m at the end (a follower left in a deadlock is not); infeasible QP "
        "steps: "
        "follower-steps where the filter's QP had no solution, and in brackets the unsafe episodes that had none. "
        "Learned rows: means over the seeds."
    )
    return table(header, rows) + "\n\n" + note + " " + provenance_line(OBSTACLES, data)


def obstacles_learned() -> str:
    data = load(OBSTACLES)
    best = max(data["analytic"], key=lambda k: data["analytic"][k]["score"])
    rows = []
    for name, entry in data["analytic"].items():
        rows.append([OBSTACLE_POLICIES[name], fixed(entry["score"]), fixed(entry["against_cbf"]),
                     fixed(entry["score"] / data["analytic"][best]["score"])])  # fmt: skip
    for name, entry in data["learned"].items():
        seeds = ", ".join(fixed(s["score"]) for s in entry["seeds"])
        against_best = [s["score"] / data["analytic"][best]["score"] for s in entry["seeds"]]
        rows.append(
            [
                f"`{name}` (learned; seeds {seeds})",
                mean_std(entry["score"]),
                mean_std(entry["against_cbf"]),
                f"{np.mean(against_best):.3f} ± {np.std(against_best, ddof=1):.3f}" if len(against_best) > 1
                else fixed(against_best[0]),
            ]
        )  # fmt: skip
    header = ["policy", "score against the paper's law", "cost ratio against `cbf`",
              f"against the best analytic law (`{best}`)"]  # fmt: skip
    note = "Scores are cost ratios J_ref / J (geometric mean over the three layouts); higher is better."
    return table(header, rows) + "\n\n" + note + " " + provenance_line(OBSTACLES, data)


def obstacles_summary() -> str:
    data = load(OBSTACLES)
    rows = []
    for name, entry in list(data["analytic"].items()) + list(data["learned"].items()):
        label = OBSTACLE_POLICIES.get(name, f"`{name}` (learned)")
        layouts = entry["layouts"].values()
        unsafe = np.mean([_value(v["unsafe_fraction"]) for v in layouts])
        score = entry["score"]
        rows.append([label, percent(unsafe), mean_std(score) if isinstance(score, dict) else fixed(score)])
    header = ["policy (`obstacles` suite)", "unsafe episodes", "score against the paper's law"]
    return table(header, rows) + "\n\n" + provenance_line(OBSTACLES, data)


def bench_safety() -> str:
    data = load(BENCH_SAFETY)
    rows = []
    for b, row in data["safety"].items():
        if b == "qp":
            continue
        rows.append([b, *(f"{rate(row[k]['agent_steps_per_s'])} ({row[k]['overhead_over_law']:+.0%})"
                          for k in ("free", "law", "cbf", "apf"))])  # fmt: skip
    qp = data["safety"]["qp"]
    header = ["teams B", "free space, the law", "`gate`, the law", "`gate`, law + CBF filter", "`gate`, law + APF"]
    note = (
        f"Agent-steps/s of the paper's law computed from the observations and a control step (the free world with "
        f"the gate world's leader path), and in brackets the overhead over the unfiltered law in the gate world. "
        f"One follower's QP: {qp['compiled_us']:.2f} µs with the compiled solver, {qp['clarabel_us']:.0f} µs with "
        f"Clarabel ({qp['followers']} followers at the gate, "
        f"{qp['filtered_fraction']:.0%} of them filtered)."
    )
    return table(header, rows) + "\n\n" + note + " " + provenance_line(BENCH_SAFETY, data)


ROBUST_BREAKDOWN = "docs/results/robust_breakdown.json"
ROBUST_PARTS = {
    "nominal": "the nominal world's step",
    "form": "the step of every world of effects, no effect on",
    "plant": "+ the plant's RK4 where a team's world has a force, plant or actuator effect",
    "links": "+ the sensor and link path where it has a sensor or link effect",
    "full": "+ the effects' stages: the `robust` step",
}


def robust_breakdown() -> str:
    """The compiled call of the ``robust`` step with its parts on in turn (``python -m
    quadform_env.benchmarks.robust_breakdown``): µs per call and the ratio to nominal, per B."""
    data = load(ROBUST_BREAKDOWN)
    sizes = [key for key in data if key.isdigit()]
    header = ["compiled call", *(f"B = {b}" for b in sizes)]
    rows = [
        [label, *(f"{data[b][part]['us_per_call']:.1f} µs ({data[b][part]['share']:.2f}×)" for b in sizes)]
        for part, label in ROBUST_PARTS.items()
    ]
    drawn = ", ".join(
        f"B = {b}: {percent(data[b]['drawn_plant'])} and {percent(data[b]['drawn_links'])}" for b in sizes
    )
    note = (
        "Each row adds a part to the row above it; in parentheses the ratio to the nominal step in the same "
        f"rounds (medians of {data[sizes[0]]['rounds']} rounds, the order reversed every other round). The teams "
        f"whose drawn world integrates the plant, and whose world observes through sensors and links: {drawn}."
    )
    return table(header, rows) + "\n\n" + note + " " + provenance_line(ROBUST_BREAKDOWN, data)


BLOCKS: dict[str, tuple[tuple[str, ...], Callable[[], str]]] = {
    "paper-metrics": ((DEMO,), paper_metrics),
    "paper-summary": ((DEMO,), paper_summary),
    "analytic-scores": ((ANALYTIC,), analytic_scores),
    "analytic-worlds": ((ANALYTIC,), analytic_worlds),
    "builtin-scores": (tuple(f"docs/results/eval_{n}.json" for n, _ in BUILTIN_POLICIES), builtin_scores),
    "board": ((BOARD,), board),
    "board-summary": ((BOARD,), board_summary),
    "ars-seeds": ((BOARD,), ars_seeds),
    "ppo-search": (("training/results/ppo_search/search.json",), ppo_search),
    "sac-search": (("training/results/sac_search/search.json",), sac_search),
    "ars-search": (("training/results/ars_search/search.json",), ars_search),
    "recipe-searches": (tuple(_search_path(f) for _, _, f in RECIPE_SEARCHES), recipe_searches),
    "gains-actions": (tuple(f"training/results/gains_actions/{n}.json" for _, _, n in GAINS_ACTIONS), gains_actions),
    **{f"search-{f}": ((_search_path(f),), search_trials(f)) for _, _, f in RECIPE_SEARCHES if f not in OWN_TABLES},
    "robustness": ((ROBUSTNESS,), robustness),
    "bench": ((BENCH,), bench),
    "bench-summary": ((BENCH,), bench_summary),
    "fuzz": ((FUZZ,), fuzz),
    "ceiling": ((ANALYTIC, BOARD), ceiling),
    "tuned-gains": (tuple(TUNED.values()), tuned_gains),
    "torchrl-route": ((TORCHRL_ROUTE,), torchrl_route),
    "ceiling-worlds": ((ANALYTIC,), ceiling_worlds),
    "obstacles-safety": ((OBSTACLES,), obstacles_safety),
    "obstacles-learned": ((OBSTACLES,), obstacles_learned),
    "obstacles-summary": ((OBSTACLES,), obstacles_summary),
    "bench-safety": ((BENCH_SAFETY,), bench_safety),
    "robust-breakdown": ((ROBUST_BREAKDOWN,), robust_breakdown),
}


@dataclass
class Block:
    path: Path
    name: str
    start: int  # index of the opening marker's line
    end: int  # index of the closing marker's line
    body: str  # the lines between, joined with newlines and ending with one


def markdown_files(root: Path = ROOT) -> list[Path]:
    """README.md and every Markdown file under docs/ (the build folder left out)."""
    docs = [p for p in sorted((root / "docs").rglob("*.md")) if "_build" not in p.relative_to(root).parts]
    return [root / "README.md", *docs]


def find_blocks(path: Path, text: str) -> list[Block]:
    """The generated blocks of a Markdown file; raises :class:`GenerateError` on a malformed
    marker, an opening without its end, a nested block or an unknown name."""
    lines = text.split("\n")
    blocks, k = [], 0
    while k < len(lines):
        line = lines[k]
        opening = OPEN.match(line)
        if opening is None:
            if line == CLOSE:
                raise GenerateError(f"{_rel(path)}:{k + 1}: '{CLOSE}' without an opening marker")
            if MARKER_LIKE.match(line):
                raise GenerateError(f"{_rel(path)}:{k + 1}: malformed marker {line.strip()!r}")
            k += 1
            continue
        name = opening["name"]
        if name not in BLOCKS:
            raise GenerateError(f"{_rel(path)}:{k + 1}: unknown generated block {name!r} (known: {', '.join(BLOCKS)})")
        end = k + 1
        while end < len(lines) and lines[end] != CLOSE:
            if OPEN.match(lines[end]):
                raise GenerateError(f"{_rel(path)}:{end + 1}: block {name!r} (line {k + 1}) is not closed")
            end += 1
        if end == len(lines):
            raise GenerateError(f"{_rel(path)}:{k + 1}: block {name!r} has no '{CLOSE}'")
        body = "\n".join(lines[k + 1 : end])
        blocks.append(Block(path, name, k, end, body + "\n" if end > k + 1 else ""))
        k = end + 1
    return blocks


def rendered_body(name: str, cache: dict | None = None) -> str:
    """What block ``name`` holds between its markers: a blank line, the rendered content, a
    blank line."""
    if cache is not None and name in cache:
        return cache[name]
    try:
        content = BLOCKS[name][1]().strip("\n")
    except (KeyError, IndexError, TypeError, StopIteration) as error:
        sources = ", ".join(BLOCKS[name][0])
        problem = f"{type(error).__name__}: {error}"
        raise GenerateError(f"block {name!r}: {sources} lacks what the table needs ({problem})") from None
    body = "\n" + content + "\n\n"
    if cache is not None:
        cache[name] = body
    return body


def update_text(path: Path, text: str, cache: dict | None = None) -> tuple[str, list[Block]]:
    """``text`` with every block rendered, and the blocks that were stale."""
    lines = text.split("\n")
    stale = []
    for block in reversed(find_blocks(path, text)):
        body = rendered_body(block.name, cache)
        if block.body != body:
            stale.append(block)
            lines[block.start + 1 : block.end] = body[:-1].split("\n")
    return "\n".join(lines), list(reversed(stale))


def stale_blocks(files: list[Path] | None = None) -> list[Block]:
    """Every block of ``files`` (default: :func:`markdown_files`) that differs from its JSON."""
    cache: dict = {}
    stale = []
    for path in files or markdown_files():
        if path.is_file():
            stale += update_text(path, path.read_text(), cache)[1]
    return stale


def describe(block: Block) -> str:
    sources = ", ".join(BLOCKS[block.name][0])
    return f"{_rel(block.path)}:{block.start + 1}: block {block.name!r} differs from {sources}"


def _rel(path: Path) -> str:
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)


# ---------------------------------------------------------------------------------- figures


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "svg.hashsalt": "quadform", "path.simplify": True})
    return plt


def _save(fig, path: Path) -> Path:
    """PNG at a fixed size and dpi, without the Matplotlib version in its metadata."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, metadata={"Software": None})
    return path


def board_figure(path: Path = FIGURES / "board.png") -> Path:
    """The whole board: per suite, each row's score against the suite's best analytic baseline
    (learned entries: mean ± std over their seeds as error bars), analytic baselines and the
    rows equal to an action mode's zero action marked apart, and the ``mpc`` ceiling as a dotted
    line; residual-mode entries, which have no such score, are listed under the axes."""
    plt = _pyplot()
    data = load(BOARD)
    suites = data["suites"]
    rows = [r for r in board_rows(data) if r.standing is not None]
    unranked = [r.name for r in board_rows(data) if r.standing is None]
    fig, axes = plt.subplots(1, len(suites), figsize=(9.0, 0.42 * len(rows) + 1.6), sharey=True, squeeze=False)
    y = list(range(len(rows)))[::-1]
    colours = {"learned": "C0", "analytic": "C7", "zero": "C1"}
    for ax, suite in zip(axes[0], suites, strict=True):
        for yk, row in zip(y, rows, strict=True):
            kind = "zero" if row.is_zero_action else "analytic" if row.analytic else "learned"
            stat = row.against[suite]
            hatch = "//" if row.analytic else None
            ax.barh(yk, stat["mean"], color=colours[kind], edgecolor="0.25", lw=0.5, height=0.65, hatch=hatch)
            if not row.analytic:
                ax.errorbar(stat["mean"], yk, xerr=stat["std"], color="black", capsize=3, lw=1)
            ax.text(stat["mean"] + stat["std"] + 0.015, yk, f"{stat['mean']:.3f}", va="center", fontsize=7)
        ax.axvline(1.0, color="black", lw=0.8, ls="--")
        right = 1.18
        ceiling = _ceiling_suites().get(suite)
        if ceiling is not None:
            analytic = load(ANALYTIC)["suites"][suite]
            level = ceiling["policies"]["mpc"]["score"] / analytic["baselines"][analytic["best"]]["score"]
            ax.axvline(level, color="C3", lw=1.2, ls=":")
            ax.text(level, y[0] + 0.6, f"mpc ceiling {level:.3f} ", color="C3", fontsize=7, va="bottom", ha="right")
            right = max(right, 1.1 * level)
        ax.set_title(f"{suite} suite (best analytic: {data['analytic'][suite]['best']})", fontsize=9)
        ax.set_xlabel("score against the suite's best analytic baseline")
        ax.set_xlim(0, right)
        ax.set_ylim(-0.6, y[0] + 1.4)
    axes[0, 0].set_yticks(y, [r.name for r in rows])
    handles = [plt.Rectangle((0, 0), 1, 1, facecolor=colours["learned"], edgecolor="0.25", lw=0.5)]
    handles += [
        plt.Rectangle((0, 0), 1, 1, facecolor=colours[k], edgecolor="0.25", lw=0.5, hatch="//")
        for k in ("analytic", "zero")
    ]
    labels = ["learned (mean ± std over seeds)", "analytic baseline", "an action mode's zero action"]
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    title = "Leaderboard, ranked by the geometric mean over the suites"
    if unranked:
        title += f"\n(not ranked, residual-mode costs: {', '.join(unranked)})"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    out = _save(fig, path)
    plt.close(fig)
    return out


def speed_figure(path: Path = FIGURES / "speed.png") -> Path:
    """Agent-steps/s against the batch size B, log-log, from ``bench.json``: the SB3 VecEnv
    (its own section, and timed in turn with VMAS where VMAS ran), VMAS ``simple_spread``, and at
    B = 1 the PettingZoo env and MPE2 ``simple_spread``; a peer missing from the JSON is named in
    the title."""
    plt = _pyplot()
    data = load(BENCH)
    peers = data.get("peers") or {}
    mpe, vmas = peers.get("mpe2_simple_spread"), peers.get("vmas_simple_spread")
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    vec = data["vecenv"]
    ax.plot([int(b) for b in vec], [r["agent_steps_per_s"] for r in vec.values()], "o-", color="C0",
            label="quadform SB3 VecEnv")  # fmt: skip
    if vmas:
        bs = [int(b) for b in vmas]
        ax.plot(bs, [r["ours_agent_steps_per_s"] for r in vmas.values()], "o--", color="C0", alpha=0.6,
                label="quadform VecEnv, timed in turn with VMAS")  # fmt: skip
        ax.plot(bs, [r["agent_steps_per_s"] for r in vmas.values()], "s-", color="C3", label="VMAS simple_spread")
    pz = data["pettingzoo"]
    ax.plot([1], [pz["agent_steps_per_s"]], "D", color="C2", label="quadform PettingZoo (paper team)")
    if mpe:
        ax.plot([1], [mpe["agent_steps_per_s"]], "^", color="C1", label=f"MPE2 {mpe['env']}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("batch size B (teams; VMAS: environments)")
    ax.set_ylabel("agent-steps/s")
    missing = [label for label, row in (("MPE2", mpe), ("VMAS", vmas)) if not row]
    title = "Speed against the batch size"
    if missing:
        title += f" ({' and '.join(missing)} not in this bench run)"
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.text(0.01, 0.01, f"{data['command']}; {data['machine']}; {_date(data['date'])}", fontsize=6, color="0.4")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    out = _save(fig, path)
    plt.close(fig)
    return out


def robustness_figure(path: Path = FIGURES / "robustness.png") -> Path:
    sys.path.insert(0, str(ROOT))
    from baselines.robustness import plot_robustness

    return plot_robustness(load(ROBUSTNESS)["families"], path)


#: The paper scenario's figures as ``quadform demo`` names them, and their names in the docs.
PAPER_FIGURES = {
    "feedforward_fig4_paths.png": "paper_paths.png",
    "feedforward_fig5_velocity.png": "paper_velocity.png",
    "feedforward_fig6_acceleration.png": "paper_acceleration.png",
    "feedforward_fig7_jerk.png": "paper_jerk.png",
    "feedforward_fig8_yaw.png": "paper_yaw.png",
    "printed_fig4_paths.png": "paper_printed_paths.png",
    "errors.png": "paper_errors.png",
}
PAPER_OUT = "quadform_out/demo"  # relative, so that the command metrics.json records names no machine's path


def run_paper() -> None:
    """``quadform demo --no-progress --out quadform_out/demo`` from the repository root; its
    ``metrics.json`` becomes ``docs/results/demo_metrics.json``, its figures ``docs/figures/paper_*.png``."""
    subprocess.run(
        [sys.executable, "-m", "quadform_env.cli", "demo", "--no-progress", "--out", PAPER_OUT], cwd=ROOT, check=True
    )
    copy_paper(ROOT / PAPER_OUT)


def copy_paper(out: Path) -> None:
    """The results and figures of a ``quadform demo`` run in ``out`` into the docs."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(out / "metrics.json", ROOT / DEMO)
    for source, target in PAPER_FIGURES.items():
        shutil.copyfile(out / source, FIGURES / target)


EPISODE = FIGURES / "episode.gif"
EPISODE_MAX_BYTES = 2_000_000


def run_episode() -> Path:
    """``quadform video`` of the reference law on the paper's scenario (:data:`EPISODE_OPTIONS`:
    its first 30 s, the formation converging, at twice real time and 400×300 pixels), written to
    ``docs/figures/episode.gif`` (checked to stay under 2 MB)."""
    with tempfile.TemporaryDirectory() as folder:
        gif = Path(folder) / "episode.gif"
        subprocess.run(
            [sys.executable, "-m", "quadform_env.cli", "video", *EPISODE_OPTIONS, "--out", str(gif)],
            cwd=ROOT,
            check=True,
        )
        size = gif.stat().st_size
        if size > EPISODE_MAX_BYTES:
            raise GenerateError(f"episode.gif is {size / 1e6:.1f} MB, over {EPISODE_MAX_BYTES / 1e6:.0f} MB")
        shutil.copyfile(gif, EPISODE)
    return EPISODE


#: ``quadform video`` options of the front page's episode.
EPISODE_OPTIONS = (
    "--policy", "feedforward", "--scenario", "paper", "--seconds", "30", "--frame-skip", "20", "--fps", "10",
    "--size", "400x300", "--no-progress",
)  # fmt: skip


def figures() -> list[Path]:
    """Redraw the figures that come from committed JSON."""
    return [board_figure(), speed_figure(), robustness_figure()]


# ------------------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python docs/generate.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--check", action="store_true", help="rewrite nothing; exit 1 naming each stale block")
    parser.add_argument("--figures", action="store_true", help="also redraw board.png, speed.png, robustness.png")
    parser.add_argument("--paper", action="store_true", help="first rerun quadform demo (results and paper figures)")
    parser.add_argument("--episode", action="store_true", help="also record docs/figures/episode.gif")
    parser.add_argument("--list", action="store_true", help="print each block's name and sources, and exit")
    args = parser.parse_args(argv)
    if args.check and (args.figures or args.paper or args.episode):
        parser.error("--check writes nothing: it cannot be combined with --figures, --paper or --episode")
    if args.list:
        for name, (sources, _) in BLOCKS.items():
            print(f"{name}: {', '.join(sources)}")
        return 0
    try:
        if args.paper:
            run_paper()
        if args.check:
            stale = stale_blocks()
            for block in stale:
                print(describe(block), file=sys.stderr)
            if stale:
                print(f"{len(stale)} stale block(s): run python docs/generate.py", file=sys.stderr)
                return 1
            return 0
        cache: dict = {}
        for path in markdown_files():
            if not path.is_file():
                continue
            text, stale = update_text(path, path.read_text(), cache)
            if stale:
                path.write_text(text)
                for block in stale:
                    print(f"rewrote {_rel(path)}: {block.name}")
        if args.figures:
            for figure in figures():
                print(f"drew {_rel(figure)}")
        if args.episode:
            print(f"recorded {_rel(run_episode())}")
    except GenerateError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
