"""The command line: help on every option, lazy imports, one-line errors, video, bench progress."""

import argparse
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from quadform_env import cli


def _subparsers(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


def test_every_option_of_every_subcommand_has_help():
    parser = cli.build_parser()
    missing = []
    commands = dict(_subparsers(parser))
    assert set(commands) == {
        "demo",
        "certificate",
        "train",
        "eval",
        "video",
        "bench",
        "robustness",
        "tune",
        "references",
        "warmup",
    }
    for name, sub in [("quadform", parser), *commands.items()]:
        for action in sub._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            if not (action.help and action.help.strip()) or action.help == argparse.SUPPRESS:
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
    assert not missing, f"options without help: {missing}"


def test_the_cli_copies_of_library_constants_are_current():
    from quadform_env.control.consensus import VARIANTS
    from training.train import ALGORITHMS

    assert cli.VARIANTS == tuple(VARIANTS)
    assert cli.TRAIN_ALGORITHMS == tuple(ALGORITHMS)


def test_building_the_parser_imports_neither_training_nor_the_heavy_stack():
    code = (
        "import sys; from quadform_env.cli import build_parser; build_parser().parse_args(['eval', '--policy', 'z']);"
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'training', 'torch', 'stable_baselines3', 'numba',"
        " 'baselines', 'scipy', 'gymnasium', 'pettingzoo'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["eval"], "the following arguments are required: --policy"),
        (["video", "--policy", "nope", "--out", "x.gif"], "--policy must be one of"),
        (["video", "--policy", "zero", "--out", "x.avi"], "--out must end in .gif or .mp4"),
        (["video", "--policy", "zero", "--out", "x.gif", "--frame-skip", "0"], "expected an integer >= 1"),
        (["video", "--policy", "zero", "--out", "x.gif", "--size", "big"], "--size must look like 640x480"),
        (["certificate", "--followers", "5"], "the paper topology has 6 followers, not 5"),
        (["warmup", "--worlds", "moon"], "argument --worlds: invalid choice: 'moon'"),
        (["warmup", "--forms"], "argument --forms: expected at least one argument"),
    ],
)
def test_user_errors_are_one_line_on_stderr(argv, message, tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "quadform_env.cli", *argv], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr, run.stderr
    assert lines[0].startswith("quadform") and message in lines[0]


def test_warmup_without_numba_is_a_one_line_error(tmp_path):
    env = dict(os.environ, QUADFORM_DISABLE_NUMBA="1")
    run = subprocess.run(
        [sys.executable, "-m", "quadform_env.cli", "warmup", "--no-progress"],
        capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.splitlines() == [
        "quadform warmup: error: numba is not available (not installed, or QUADFORM_DISABLE_NUMBA is set): "
        "nothing to compile"
    ]


def test_mp4_without_the_video_extra_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails as if not installed
    code = cli.main(["video", "--policy", "zero", "--out", str(tmp_path / "ep.mp4")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "writing MP4 needs imageio_ffmpeg: pip install 'quadform-env[video]'" in err
    assert not (tmp_path / "ep.mp4").exists()


def test_video_command_writes_the_episode(tmp_path, capsys):
    out = tmp_path / "ep.gif"
    code = cli.main(
        ["video", "--policy", "feedforward", "--scenario", "train", "--seconds", "1", "--size", "160x120"]
        + ["--out", str(out), "--no-progress"]
    )
    assert code == 0
    printed = capsys.readouterr().out
    # the training task runs at 20 Hz: frame skip 1, the reset frame and 20 steps
    assert "21 frames at 20 frames/s" in printed and "20 control steps" in printed
    with Image.open(out) as gif:
        assert gif.n_frames == 21 and gif.size == (160, 120)
        gif.seek(20)
        last = np.asarray(gif.convert("RGB"))
        gif.seek(0)
        first = np.asarray(gif.convert("RGB"))
    assert not np.array_equal(first, last)
    # with a frame skip, the episode's last state is written too: steps 0, 3, …, 18 and 20
    skipped = tmp_path / "skip.gif"
    assert cli.main(["video", "--policy", "zero", "--seconds", "1", "--frame-skip", "3", "--out", str(skipped)]) == 0
    assert "8 frames at 6.667 frames/s" in capsys.readouterr().out
    with Image.open(skipped) as gif:
        assert gif.n_frames == 8


def test_bench_reports_each_section_before_it_runs(monkeypatch):
    from quadform_env.benchmarks import suite

    ran = []

    def stub(name, value):
        def run(*args, **kwargs):
            ran.append(name)
            return value

        return run

    render = {"size": [640, 480], "followers": 6, "frames_per_s": 1.0, "env_step_render_per_s": 1.0}
    render |= {"gif_frames_per_s": 1.0, "mp4_frames_per_s": None, "frame_mb": 0.9}
    monkeypatch.setattr(suite, "bench_physics", stub("physics", {"1": {"kernel": 1.0, "kernel_float32": 1.5}}))

    def peak(rows):
        rows["1"] |= {"flop_rate": 2.0e9, "of_peak": 0.25, "flop_rate_float32": 2.5e9, "of_peak_float32": 0.16}
        return {
            "threads": 2,
            **{"flops_per_agent_substep": 1292, "serial": 8.0e9, "threaded": 1.6e10},
            **{"flops_per_agent_substep_float32": 1112, "serial_float32": 1.6e10, "threaded_float32": 3.2e10},
        }

    monkeypatch.setattr(suite, "bench_peak", peak)
    turn = {"quadrotors": 10_000, "rounds": 3, "of_peak": 0.31, "of_peak_min": 0.27, "of_peak_max": 0.36}
    monkeypatch.setattr(suite, "bench_peak_in_turn", stub("peak_in_turn", turn))
    monkeypatch.setattr(
        suite, "bench_pettingzoo", stub("pettingzoo", {"env_steps_per_s": 1, "agent_steps_per_s": 6, "us_per_step": 1})
    )
    monkeypatch.setattr(suite, "bench_vecenv", stub("vecenv", {"1": {"agents": 6, "agent_steps_per_s": 6.0}}))
    large = {"ring": {"followers": 1, "edges": 2, "steps_per_s": 1.0, "agent_steps_per_s": 1.0}}
    monkeypatch.setattr(suite, "bench_large_n", stub("large_n", large))
    nominal = {"steps_per_s": 1.0, "agent_steps_per_s": 6.0, "overhead": 0.0}
    monkeypatch.setattr(suite, "bench_disturbances", stub("disturbances", {"16": {"nominal": nominal}}))
    law = {"agent_steps_per_s": 6.0, "overhead_over_law": 0.0}
    qp = {"followers": 6, "filtered_fraction": 0.5, "compiled_us": 1.25, "clarabel_us": 900.0}
    monkeypatch.setattr(suite, "bench_safety", stub("safety", {"1": {"law": law}, "qp": qp}))
    cold = {"import_s": 1.0, "import_cpu_s": 1.0, "first_step_s": 2.5, "first_step_cpu_s": 2.0}
    cold |= {"threaded_teams": 128, "threaded_first_step_s": 4.25, "threaded_first_step_cpu_s": 4.0}
    monkeypatch.setattr(suite, "bench_cold_start", stub("cold_start", cold))
    monkeypatch.setattr(suite, "bench_render", stub("render", render))
    monkeypatch.setattr(suite, "bench_mpe2", stub("peers", None))
    monkeypatch.setattr(suite, "bench_vmas", stub("vmas", None))
    lines, printed = [], []
    result = suite.run(quick=True, echo=printed.append, progress=lambda line: lines.append((line, list(ran))))
    assert [line.split()[2] for line, _ in lines] == list(suite.SECTIONS)
    assert lines[0][0].startswith(f"bench [1/{len(suite.SECTIONS)}] physics")
    for line, before in lines:  # each line comes before its section runs
        assert line.split()[2] not in before
    assert result["render"] is render
    assert any("render, paper team" in p and "mp4 - (no video extra)" in p for p in printed)
    assert any("B =   16: nominal 6 (+0%)" in p for p in printed)
    assert any("B =    1: law 6 (+0%)" in p for p in printed)
    assert any("QP per follower (6 followers, 50% filtered): compiled 1.25 us, Clarabel 900 us" in p for p in printed)
    assert any("first reset + step 2.50 s (2.00 s of CPU)" in p for p in printed)
    assert any("VecEnv of 128 teams" in p and "first reset + step 4.25 s (4.00 s of CPU)" in p for p in printed)
    assert any(p.split() == ["1", "1", "-", "2", "25%", "1.5", "1.50x", "16%"] for p in printed)
    assert any(
        "1292 flops per agent-substep in float64, 1112 in float32" in p
        and "16 GFLOP/s on 2 threads; in float32 16 and 32 GFLOP/s" in p
        for p in printed
    )
    assert result["peak"]["in_turn"] is turn
    assert any("kernel at 10000 quadrotors: 31% of the peak (27%-36% over the rounds)" in p for p in printed)


def test_the_safety_bench_times_each_variant_and_the_qp():
    """The ``safety`` section on a small scale: a row per batch size with the four variants'
    rates and their overhead over the unfiltered law (the law's own is 0), and the QP row
    over the ``cbf`` variant's followers."""
    from quadform_env.benchmarks import suite

    rows = suite.bench_safety(0.0, teams=(2,), steps=4, rounds=1, qp_seconds=0.2)
    assert set(rows) == {"2", "qp"} and set(rows["2"]) == {"free", "law", "cbf", "apf"}
    for row in rows["2"].values():
        assert row["steps_per_s"] > 0 and row["agent_steps_per_s"] == pytest.approx(row["steps_per_s"] * 2 * 6)
        assert row["overhead_over_law"] == pytest.approx(rows["2"]["law"]["steps_per_s"] / row["steps_per_s"] - 1)
    assert rows["2"]["law"]["overhead_over_law"] == 0.0
    qp = rows["qp"]
    assert qp["followers"] == 12 and qp["compiled_us"] > 0 and qp["clarabel_us"] > 0
    assert 0.0 <= qp["filtered_fraction"] <= 1.0


def test_cold_start_runs_the_threaded_vecenv_in_a_process_of_its_own(monkeypatch):
    """Each cold start is a script of its own (a fresh process, an empty cache); the threaded one
    steps a VecEnv above the threads' threshold, and its figures are kept apart, as are those of
    the robust world with the compile worker and without it."""
    from quadform_env._compile_worker import WORKER_VARIABLE
    from quadform_env._numba import PARALLEL_THRESHOLD
    from quadform_env.benchmarks import suite

    scripts = []

    def fresh(script, **variables):
        scripts.append((script, variables))
        return {"import_s": 1.0, "first_step_s": 2.0} if len(scripts) == 1 else {"first_step_s": 5.0 + len(scripts)}

    monkeypatch.setattr(suite, "_fresh_process", fresh)
    assert suite.bench_cold_start(threaded=False, robust=False) == {"import_s": 1.0, "first_step_s": 2.0}
    assert len(scripts) == 1 and "formation_v0" in scripts[0][0]
    scripts.clear()
    result = suite.bench_cold_start()
    assert result == {
        "import_s": 1.0, "first_step_s": 2.0, "threaded_teams": 128, "threaded_first_step_s": 7.0,
        "robust_first_step_s": 8.0, "robust_alone_first_step_s": 9.0,
    }  # fmt: skip
    assert f"FormationVecEnv(num_teams={suite.COLD_START_TEAMS}," in scripts[1][0]
    assert suite.COLD_START_TEAMS * 7 >= PARALLEL_THRESHOLD  # the paper's six followers and the leader
    assert all('disturbances="robust"' in script for script, _ in scripts[2:])
    assert [variables for _, variables in scripts] == [{}, {}, {WORKER_VARIABLE: "1"}, {WORKER_VARIABLE: "0"}]


def test_the_bench_names_the_cpu_generation_from_cpuinfo():
    """Two virtual machines both called "AMD EPYC" differ in family (Zen 1: 23, Zen 3: 25); the
    first processor's block is read, and a file without a model name gives nothing."""
    from quadform_env.benchmarks.timing import cpu_description

    block = "processor\t: {k}\nvendor_id\t: AuthenticAMD\ncpu family\t: {f}\nmodel\t\t: 1\nmodel name\t: AMD EPYC\n"
    cpuinfo = block.format(k=0, f=25) + "\n" + block.format(k=1, f=23)
    assert cpu_description(cpuinfo) == "AMD EPYC (family 25, model 1)"
    assert cpu_description("processor\t: 0\nBogoMIPS\t: 50.00\n") == ""


def test_rates_in_turn_alternate_the_order_and_time_each_call_alone(monkeypatch):
    from quadform_env.benchmarks import timing

    clock, order = [0.0], []

    def costs(name, seconds):  # a call that takes ``seconds`` on a fake clock
        def call():
            order.append(name)
            clock[0] += seconds

        return call

    monkeypatch.setattr(timing.time, "perf_counter", lambda: clock[0])
    rates = timing.rates_in_turn({"a": costs("a", 0.01), "b": costs("b", 0.04)}, min_time=0.1, rounds=3)
    assert rates["a"] == pytest.approx([100.0] * 3) and rates["b"] == pytest.approx([25.0] * 3)
    runs = [name for k, name in enumerate(order) if k == 0 or order[k - 1] != name]
    assert runs == ["a", "b", "a", "b", "a", "b"]  # warm-up a b, round 1 a b, round 2 b a, round 3 a b
    assert order[:2] == ["a", "b"] and order[-3:] == ["b", "b", "b"]
    assert timing.median([3.0, 1.0, 2.0]) == 2.0 and timing.median([4.0, 1.0, 2.0, 3.0]) == 2.5
    with pytest.raises(ValueError, match="rounds must be at least 1"):
        timing.rates_in_turn({"a": costs("a", 0.01)}, rounds=0)


class _FakeSpace:
    def seed(self, seed):
        pass

    def sample(self):
        return 0


class _FakeSpread:
    """An env with simple_spread's PettingZoo surface whose steps cost nothing."""

    def __init__(self, N, **kwargs):
        self.agents = [f"agent_{k}" for k in range(N)]

    def reset(self, seed=None):
        return {}, {}

    def action_space(self, agent):
        return _FakeSpace()

    def step(self, actions):
        pass

    def make_env(self, *args, num_envs, **kwargs):  # VMAS's entry point
        return self


def test_peer_ratios_are_medians_of_the_rounds_timed_in_turn(monkeypatch):
    """Each round's ratio compares rates of that round (against the faster of MPE2's two action
    modes); the reported ratio is their median, with its range."""
    from types import SimpleNamespace

    from quadform_env.benchmarks import suite

    fake = SimpleNamespace(parallel_env=_FakeSpread)
    monkeypatch.setattr(suite, "simple_spread_module", lambda: ("simple_spread_v4", fake))
    rates = {"formation_v0": [100.0, 200.0, 300.0], "discrete": [10.0, 10.0, 10.0], "continuous": [5.0, 20.0, 10.0]}
    seen = {}

    def stub(calls, min_time, rounds):
        seen["names"], seen["rounds"] = list(calls), rounds
        for call in calls.values():
            call()  # each is a working step of its env
        return {name: rates[name] for name in calls}

    monkeypatch.setattr(suite, "rates_in_turn", stub)
    mpe = suite.bench_mpe2(0.01, rounds=3)
    assert seen == {"names": ["formation_v0", "discrete", "continuous"], "rounds": 3}
    # ours 600, 1200, 1800 agent-steps/s; theirs 7 × the faster mode: 70, 140, 70
    assert mpe["ratio_rounds"] == pytest.approx([600 / 70, 1200 / 140, 1800 / 70])
    assert mpe["ratio"] == pytest.approx(600 / 70) and mpe["ratio_max"] == pytest.approx(1800 / 70)
    assert mpe["agent_steps_per_s"] == pytest.approx(70.0) and mpe["ours_agent_steps_per_s"] == pytest.approx(1200.0)
    assert mpe["continuous"]["agent_steps_per_s"] == pytest.approx(70.0)

    pytest.importorskip("torch")
    monkeypatch.setattr(suite, "vmas_module", lambda: _FakeSpread(0))
    rates = {"quadform": [1.0, 3.0, 2.0], "vmas": [1.0, 1.0, 1.0]}
    rows = suite.bench_vmas((2,), 0.01, rounds=3)
    assert seen["names"] == ["quadform", "vmas"]
    row = rows["2"]  # ours: 12 followers × 1, 3, 2 steps/s; VMAS: 14 agents × 1 step/s
    assert row["ours_agents"] == 12 and row["agents"] == 14
    assert row["ratio_rounds"] == pytest.approx([12 / 14, 36 / 14, 24 / 14]) and row["ratio"] == pytest.approx(24 / 14)
    assert (row["ratio_min"], row["ratio_max"]) == pytest.approx((12 / 14, 36 / 14))


def test_training_progress_counts_to_the_first_limit():
    pytest.importorskip("stable_baselines3")
    from training.callbacks import ProgressBar

    bar = ProgressBar(30_000_000, seconds=25 * 60)
    assert bar.fraction(3_000_000, 5 * 60) == pytest.approx(0.2)  # the clock is ahead of the steps
    assert bar.fraction(15_000_000, 5 * 60) == pytest.approx(0.5)  # the steps are ahead of the clock
    assert bar.fraction(1_000, 30 * 60) == 1.0
    assert bar.describe(3_000_000, 300) == "3M/30M steps, 5.0/25 min, 10k steps/s"
    assert ProgressBar(1000).fraction(250, 1e6) == 0.25  # no budget: timesteps only
    assert ProgressBar(1000).describe(250, 0.0) == "250/1k steps"
