"""The main job, ``quadform demo``, on a short horizon."""

import json

import pytest

from quadform_env.cli import main

KEYS = {
    "status",
    "final_error_m",
    "settle_time_5cm_s",
    "settle_time_1cm_s",
    "final_yaw_error_rad",
    "leader_altitude_error_m",
    "leader_yaw_error_rad",
    "max_tilt_rad",
    "thrust_min_N",
    "thrust_max_N",
    "certificate",
}


def test_demo_writes_metrics_and_figures(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--horizon", "12", "--no-progress"]) == 0
    record = json.loads((tmp_path / "metrics.json").read_text())
    assert record["command"] == f"quadform demo --horizon 12 --out {tmp_path}"
    assert "cores" in record["machine"] and record["date"].endswith("Z")
    metrics = record["variants"]
    assert set(metrics) == {"feedforward", "joint", "printed"}
    for variant, values in metrics.items():
        assert KEYS <= set(values), variant
    assert metrics["printed"]["status"].startswith("terminated")
    assert metrics["printed"]["certificate"]["position"] == pytest.approx(0.0436, abs=5e-4)
    assert metrics["feedforward"]["certificate"]["position"] < 0
    assert metrics["feedforward"]["final_error_m"] < 1.0  # 3.08 m at t = 0, still converging at 12 s
    figures = sorted(p.name for p in tmp_path.glob("*.png"))
    assert "errors.png" in figures and "feedforward_fig4_paths.png" in figures
    assert len(figures) == 16
    for name in figures:
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = capsys.readouterr().out
    assert "below 5 cm from [s]" in out and "certificate position" in out


def test_demo_other_topology_and_bad_option(tmp_path, capsys):
    assert (
        main(
            [
                "demo",
                "--out",
                str(tmp_path),
                "--topology",
                "complete",
                "--horizon",
                "2",
                "--no-figures",
                "--no-progress",
                "--variants",
                "feedforward",
            ]
        )
        == 0
    )
    record = json.loads((tmp_path / "metrics.json").read_text())
    assert set(record["variants"]) == {"feedforward"}
    assert record["command"] == (
        f"quadform demo --topology complete --variants feedforward --horizon 2 --no-figures --out {tmp_path}"
    )
    with pytest.raises(SystemExit):
        main(["demo", "--topology", "torus"])


def test_certificate_command(capsys):
    assert main(["certificate", "--topology", "path", "--followers", "5"]) == 0
    out = capsys.readouterr().out
    assert "printed" in out and "UNSTABLE" in out
