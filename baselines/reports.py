"""Reports as text tables and JSON files (the evaluation's and the demo's)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def text_table(rows: list[tuple[str, ...]]) -> str:
    """Rows of cells as left-aligned columns, the first row a header underlined with dashes."""
    widths = [max(len(row[column]) for row in rows) for column in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)) for row in rows]
    lines.insert(1, "  ".join("-" * width for width in widths))
    return "\n".join(lines)


def format_report(report: dict) -> str:
    """A plain-text table of an evaluation report (see :func:`baselines.scoring.report`); with
    cached analytic scores, a column "vs best here" gives each scenario's score against the best
    analytic baseline on that scenario (named)."""
    strict = report.get("against_best_analytic", {}).get("best_per_scenario")
    rows = [("scenario", "score", "cost", "ref cost", "RMSE [m]", "final [m]", "settled", "terminated")]
    if strict:
        rows[0] = rows[0][:2] + ("vs best here",) + rows[0][2:]
    for name, summary in report["scenarios"].items():
        reference = report["reference_scenarios"][name]
        versus = (f"{strict[name]['score']:.3f} ({strict[name]['best']})",) if strict else ()
        rows.append(
            (
                name,
                f"{report['score_per_scenario'][name]:.3f}",
                *versus,
                f"{summary['cost']:.3f}",
                f"{reference['cost']:.3f}",
                f"{summary['formation_rmse_m']:.4f}",
                f"{summary['final_error_m']:.4f}",
                f"{summary['settled_fraction']:.0%}",
                f"{summary['terminated_fraction']:.0%}",
            )
        )
    overall = report["score"]
    footer = (
        f"policy {report['policy']} ({report['action_mode']} actions): "
        f"score {overall:.3f} (reference feedforward law = 1.000)"
        if overall is not None
        else f"policy {report['policy']}: score undefined (zero cost)"
    )
    best = report.get("against_best_analytic", {})
    if best.get("score") is not None:
        footer += (
            f"\nagainst the best analytic baseline of the suite ({best['best']}, score {best['best_score']:.3f}): "
            f"{best['score']:.3f}"
        )
    elif "unavailable" in best:
        footer += f"\nagainst the best analytic baseline: not available ({best['unavailable']})"
    safety = _safety_table(report)
    return text_table(rows) + ("\n\n" + safety if safety else "") + "\n\n" + footer


def _safety_table(report: dict) -> str:
    """Collisions, clearance, completion and infeasible QP steps of the policy and of the reference
    law per scenario, in suites with obstacles ("" otherwise)."""
    rows = [("scenario", "policy", "unsafe", "obstacle hits", "collisions", "min clearance [m]", "completed",
             "re-formed", "infeasible QP steps")]  # fmt: skip
    for name, summary in report["scenarios"].items():
        for who, values in ((report["policy"], summary), ("reference", report["reference_scenarios"][name])):
            if "min_clearance_m" not in values:
                continue
            infeasible = values.get("infeasible_steps")
            unsafe = values.get("unsafe_while_feasible")
            qp = "-" if infeasible is None else f"{infeasible} ({unsafe} unsafe while feasible)"
            rows.append(
                (
                    name,
                    who,
                    f"{values['unsafe_fraction']:.0%}",
                    str(values["obstacle_hits"]),
                    str(values["collisions"]),
                    f"{values['min_clearance_m']:.3f}",
                    f"{values['completed_fraction']:.0%}",
                    f"{values['reformed_fraction']:.0%}",
                    qp,
                )
            )
    return text_table(rows) if len(rows) > 1 else ""


def history_entry(report: dict, timesteps: int) -> dict:
    """One line of a training run's ``evaluations.json``: the score of :func:`report` after
    ``timesteps`` follower transitions, per scenario, with the formation RMSE and the fraction
    of episodes that terminated."""
    scenarios = report["scenarios"]
    return {
        "timesteps": int(timesteps),
        "score": report["score"],
        "score_per_scenario": report["score_per_scenario"],
        "formation_rmse_m": {k: v["formation_rmse_m"] for k, v in scenarios.items()},
        "terminated_fraction": {k: v["terminated_fraction"] for k, v in scenarios.items()},
    }


def write_report(report: dict, path: str | Path) -> Path:
    """Write a report as indented JSON (numpy scalars as numbers); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2, default=_json_default) + "\n")
    return path


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
