"""The long fuzz script's JSON summary (``python -m quadform_env.benchmarks.fuzz --out``)."""

from __future__ import annotations

import json

import pytest

from quadform_env.benchmarks import fuzz


def test_the_fuzz_writes_its_counts_and_provenance(tmp_path, capsys):
    out = tmp_path / "fuzz.json"
    status = fuzz.main(["--minutes", "0.002", "--seed", "3", "--out", str(out)])
    summary = json.loads(out.read_text())
    assert status == (
        0 if summary["nonfinite"] == summary["beyond_float32"] == summary["unexpected_errors"] == 0 else 1
    )
    assert summary["command"] == f"python -m quadform_env.benchmarks.fuzz --minutes 0.002 --seed 3 --out {out}"
    assert "cores" in summary["machine"] and summary["date"].endswith("Z") and summary["seed"] == 3
    assert summary["configurations"] >= 1 and summary["values_checked"] > 0 and summary["minutes"] >= 0.002
    # every termination is named by its reason, never by its numeric code
    assert all(not reason.isdigit() for reason in summary["terminations"])
    assert f"wrote {out}" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--out", "fuzz.txt"], "--out must name a .json file"),
        (["--minutes", "0"], "--minutes must be a positive number"),
        (["--minutes", "nan"], "--minutes must be a positive number"),
    ],
)
def test_bad_options_are_refused_before_fuzzing(argv, message, capsys):
    with pytest.raises(SystemExit) as raised:
        fuzz.main(argv)
    assert raised.value.code == 2 and message in capsys.readouterr().err


def test_a_termination_code_is_counted_by_its_reason():
    assert fuzz._reason(130) == "non-finite state, non-finite or overflowing output"
    assert fuzz._reason("tilt limit") == "tilt limit"
