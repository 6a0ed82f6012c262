"""The main job: the paper's scenario under the three consensus laws, metrics and figures."""

from __future__ import annotations

import json
from pathlib import Path

from baselines.reports import text_table
from quadform_env.control.certificate import stability_certificate
from quadform_env.control.consensus import VARIANTS
from quadform_env.control.graph import Topology
from quadform_env.plots import paper_figures, plot_error_comparison
from quadform_env.provenance import provenance
from quadform_env.sim.metrics import scenario_metrics
from quadform_env.sim.scenario import paper_scenario
from quadform_env.sim.simulation import simulate_consensus

METRIC_ROWS = (
    ("status", "status", "{}"),
    ("final_error_m", "final error [m]", "{:.3e}"),
    ("settle_time_5cm_s", "below 5 cm from [s]", "{:.2f}"),
    ("settle_time_1cm_s", "below 1 cm from [s]", "{:.2f}"),
    ("final_yaw_error_rad", "final yaw error [rad]", "{:.3e}"),
    ("leader_altitude_error_m", "leader |z - h_d| [m]", "{:.3e}"),
    ("leader_yaw_error_rad", "leader |psi - psi_d| [rad]", "{:.3e}"),
    ("max_tilt_rad", "max tilt [rad]", "{:.4f}"),
    ("thrust_min_N", "thrust min [N]", "{:.3f}"),
    ("thrust_max_N", "thrust max [N]", "{:.3f}"),
)


def run_demo(
    out_dir: str | Path = "quadform_out/demo",
    topology: str = "paper",
    variants=VARIANTS,
    horizon: float | None = None,
    figures: bool = True,
    progress: bool = True,
    echo=print,
    disturbances: str | None = None,
) -> dict:
    """Fly the paper scenario with each law, print a table, write ``metrics.json`` and figures.

    ``metrics.json`` holds ``command`` (the ``quadform demo`` command line that does the same:
    :func:`demo_command`), ``machine``, ``date`` (UTC) and ``variants``: the metrics keyed by
    variant.

    Args:
        out_dir: folder for ``metrics.json``, ``scenario.json`` and the PNG figures.
        topology: a name accepted by :meth:`Topology.named` with six followers.
        variants: laws to run (default all three).
        horizon: override the 100 s horizon [s].
        figures: write Figs. 4–8 per law and ``errors.png``.
        progress: show a progress bar.
        echo: where the table goes (``print`` by default).
        disturbances: a preset of :mod:`quadform_env.disturbances` to fly the scenario in
            (the presets are calibrated for the training task; here they act at 0.01 s).

    Returns:
        The metrics, keyed by variant (``metrics.json``'s ``variants``).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    overrides = {"topology": Topology.named(topology, 6)}
    if horizon is not None:
        overrides["horizon"] = float(horizon)
    if disturbances is not None:
        from quadform_env.disturbances import preset

        overrides["disturbances"] = preset(disturbances)
    scenario = paper_scenario(**overrides)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=scenario.num_steps * len(variants), unit="step", desc="paper scenario")
    trajectories, metrics = [], {}
    for variant in variants:
        if bar is not None:
            bar.set_description(f"paper scenario: {variant}")
        trajectory = simulate_consensus(scenario, variant, progress=bar or False)
        if bar is not None:  # a run that ends early still fills its share of the bar
            bar.update(scenario.num_steps - (len(trajectory.times) - 1))
        certificate = stability_certificate(scenario.topology, scenario.gains, variant, dt=scenario.control_period)
        metrics[variant] = scenario_metrics(trajectory) | {
            "certificate": {"position": certificate.position.max_real_part, "yaw": certificate.yaw.max_real_part}
        }
        trajectories.append(trajectory)
    if bar is not None:
        bar.close()
    command = demo_command(out_dir, topology, variants, horizon, figures, disturbances)
    record = provenance(command) | {"variants": metrics}
    (out_dir / "metrics.json").write_text(json.dumps(record, indent=2) + "\n")
    (out_dir / "scenario.json").write_text(json.dumps(describe_scenario(scenario), indent=2) + "\n")
    written = []
    if figures:
        for trajectory in trajectories:
            written += paper_figures(trajectory, out_dir, trajectory.label)
        written.append(plot_error_comparison(trajectories, out_dir / "errors.png"))
    echo(format_table(metrics))
    echo(f"\nwrote {out_dir / 'metrics.json'} and {len(written)} figures to {out_dir}/")
    return metrics


def demo_command(out_dir, topology="paper", variants=VARIANTS, horizon=None, figures=True, disturbances=None) -> str:
    """The ``quadform demo`` command line that flies what :func:`run_demo` flies with these
    arguments (options at their defaults left out)."""
    parts = ["quadform demo"]
    if topology != "paper":
        parts.append(f"--topology {topology}")
    if tuple(variants) != tuple(VARIANTS):
        parts.append("--variants " + " ".join(variants))
    if horizon is not None:
        parts.append(f"--horizon {float(horizon):g}")
    if not figures:
        parts.append("--no-figures")
    if disturbances is not None:
        parts.append(f"--disturbances {disturbances}")
    parts.append(f"--out {out_dir}")
    return " ".join(parts)


def format_table(metrics: dict) -> str:
    """Metrics keyed by variant as a plain-text table."""
    variants = list(metrics)
    rows = [("", *variants)]
    for key, title, fmt in METRIC_ROWS:
        cells = []
        for variant in variants:
            value = metrics[variant][key]
            cells.append("-" if value is None else fmt.format(value) if key != "status" else _short(value))
        rows.append((title, *cells))
    for channel in ("position", "yaw"):
        rows.append((f"certificate {channel} [1/s]", *(f"{metrics[v]['certificate'][channel]:+.4f}" for v in variants)))
    return text_table(rows)


def _short(status: str) -> str:
    return status.replace("terminated at t = ", "ended ").replace(" s: ", " s, ")


def describe_scenario(scenario) -> dict:
    """JSON-ready description of a scenario (what the demo flew)."""
    topology = scenario.topology
    return {
        "name": scenario.name,
        "topology": {
            "name": topology.name,
            "edges": [[int(i), int(j)] for i, j in zip(*topology.adjacency.nonzero(), strict=True) if i < j],
            "leader_access": topology.leader_access.tolist(),
        },
        "formation_offsets_m": scenario.formation.offsets.tolist(),
        "leader": repr(scenario.leader),
        "follower_gains": {"alpha_p": scenario.gains.position, "alpha_psi": scenario.gains.yaw},
        "leader_gains": {"lambda_z": scenario.leader.gains.altitude, "lambda_psi": scenario.leader.gains.yaw},
        "initial_state": repr(scenario.initial_state),
        "control_period_s": scenario.control_period,
        "substeps": scenario.substeps,
        "horizon_s": scenario.horizon,
        "limits": repr(scenario.limits),
    }
