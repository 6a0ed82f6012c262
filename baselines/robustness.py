r"""How much disturbance the laws tolerate: each preset family swept in severity.

For every family of :data:`quadform_env.disturbances.PRESETS` and every severity (1 = the
calibrated preset, 0 = the nominal world), the three consensus laws (``feedforward``, the
reference; ``joint``, the centralised oracle; ``printed``, eqs. (9)–(10) as printed) fly the
training task on the robust suite's seeds; the formation RMSE (over the episode, as in
:func:`baselines.rollout.episode_metrics`, up to the end of the episode) and the fraction of
episodes that terminate early are recorded. :func:`plot_robustness` draws them against
severity, one panel pair per family.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from quadform_env.disturbances import PRESETS, preset
from quadform_env.task.config import build_task

from .consensus import ConsensusPolicy
from .rollout import rollout_scenario
from .suites import ROBUST_SEEDS, EvalScenario

VARIANTS = ("feedforward", "joint", "printed")
SEVERITIES = (0.0, 0.5, 1.0, 2.0, 4.0)


def sweep(families=tuple(PRESETS), severities=SEVERITIES, variants=VARIANTS, seeds=ROBUST_SEEDS, progress=None) -> dict:
    """``{family: {variant: {"severity": [...], "rmse_m": [...], "terminated": [...]}}}``."""
    for family in families:
        if family not in PRESETS:
            raise ValueError(f"unknown family {family!r}; choose from {sorted(PRESETS)}")
    severities = [float(s) for s in severities]
    if not severities or any(not np.isfinite(s) or s < 0 for s in severities):
        raise ValueError(f"severities must be finite numbers >= 0, got {severities}")
    task = build_task()
    policies = {variant: ConsensusPolicy.for_task(task, variant) for variant in variants}
    result: dict = {}
    for family in families:
        result[family] = {v: {"severity": severities, "rmse_m": [], "terminated": []} for v in variants}
        for severity in severities:
            scenario = EvalScenario(f"{family}@{severity:g}", {"disturbances": preset(family, severity)}, tuple(seeds))
            for variant, policy in policies.items():
                summary = rollout_scenario(policy, scenario).summary()
                result[family][variant]["rmse_m"].append(summary["formation_rmse_m"])
                result[family][variant]["terminated"].append(summary["terminated_fraction"])
                if progress is not None:
                    progress.update(1)
    return result


def write_robustness(result: dict, out: str | Path, command: str) -> tuple[Path, Path]:
    """``robustness.json`` and ``robustness.png`` in the folder ``out``.

    The JSON holds ``command`` (the command line that ran the sweep), ``machine``, ``date``
    (UTC) and ``families``: the :func:`sweep` result."""
    from quadform_env.provenance import provenance

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = out / "robustness.json"
    data.write_text(json.dumps(provenance(command) | {"families": result}, indent=2) + "\n")
    figure = plot_robustness(result, out / "robustness.png")
    return data, figure


def plot_robustness(result: dict, path: str | Path) -> Path:
    """RMSE (log scale) and terminated fraction against severity, per family and law, from a
    :func:`sweep` result (``robustness.json``'s ``families``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    families = list(result)
    fig, axes = plt.subplots(2, len(families), figsize=(3.0 * len(families), 5.2), sharex="col", squeeze=False)
    styles = {"feedforward": ("C0", "o"), "joint": ("C2", "s"), "printed": ("C3", "^")}
    for column, family in enumerate(families):
        for variant, series in result[family].items():
            colour, marker = styles.get(variant, ("C7", "."))
            axes[0, column].plot(series["severity"], series["rmse_m"], marker=marker, color=colour, label=variant)
            axes[1, column].plot(series["severity"], series["terminated"], marker=marker, color=colour)
        axes[0, column].set_title(family)
        axes[0, column].set_yscale("log")
        axes[1, column].set_ylim(-0.05, 1.05)
        axes[1, column].set_xlabel("severity (1 = preset)")
    axes[0, 0].set_ylabel("formation RMSE [m]")
    axes[1, 0].set_ylabel("terminated fraction")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("The consensus laws under each disturbance family (training task, robust-suite seeds)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
