"""Hardening: every bad input a clear, early error naming the option; nothing silently reshaped,
coerced or drawn unseeded; nothing non-finite returned; one-line CLI errors (issue classes 1-7)."""

import math
import os
import shlex
import subprocess
import sys
import warnings
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadform_env import formation_v0
from quadform_env.control.graph import Topology
from quadform_env.control.leader import Circle, Waypoints
from quadform_env.envs.gym_team import FormationTeamEnv
from quadform_env.envs.sb3 import FormationVecEnv
from quadform_env.envs.vector import FormationVectorEnv
from quadform_env.sim.scenario import FixedStart, SafetyLimits, Scenario
from quadform_env.sim.team import Termination
from quadform_env.task.config import build_task
from quadform_env.task.task import OUTPUT_BOUND, termination_reason

N = 6
#: The checkout under test, put first on the path of the command-line subprocesses.
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cli(*argv, cwd=None, timeout=120):
    """``python -m quadform_env.cli argv`` of this checkout: (return code, stderr lines)."""
    path = os.pathsep.join(p for p in (ROOT, os.environ.get("PYTHONPATH")) if p)
    run = subprocess.run(
        [sys.executable, "-m", "quadform_env.cli", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
        env=os.environ | {"PYTHONPATH": path},
    )
    return run.returncode, run.stderr.strip().splitlines()


def assert_one_line_error(code, lines, message):
    assert code == 2, lines
    assert len(lines) == 1 and "Traceback" not in lines[0], lines
    assert lines[0].startswith("quadform") and message in lines[0], lines


# ---------------------------------------------------------------- 1. silent wrong behaviour
def test_right_sized_actions_of_the_wrong_shape_are_refused_not_reshaped():
    team = FormationTeamEnv()
    team.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(24,\), got \(6, 4\)"):
        team.step(np.zeros((N, 4)))
    vector = FormationVectorEnv(num_envs=4)
    vector.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(4, 24\), got \(4, 6, 4\)"):
        vector.step(np.zeros((4, N, 4)))
    sb3 = FormationVecEnv(num_teams=2, seed=0)
    sb3.reset()
    with pytest.raises(ValueError, match=r"actions must have shape \(12, 4\), got \(4, 12\)"):
        sb3.step_async(np.zeros((4, 12), np.float32))  # a transposed batch


@pytest.mark.parametrize(
    ("action", "error", "message"),
    [
        (np.zeros(24, np.complex128), TypeError, "complex128"),
        (np.zeros(24, bool), TypeError, "bool"),
        (np.array([None] * 24), TypeError, "object"),
        (np.array([0.0] * 23 + [np.inf]), ValueError, "follower_5 entry 3"),
    ],
)
def test_action_dtypes_and_values_are_checked_with_the_agent_named(action, error, message):
    env = FormationTeamEnv()
    env.reset(seed=0)
    with pytest.raises(error, match=message):
        env.step(action)
    parallel = formation_v0.parallel_env()
    parallel.reset(seed=0)
    actions = {agent: np.zeros(4) for agent in parallel.agents}
    with pytest.raises(TypeError, match=r"action of follower_2 must hold real numbers"):
        parallel.step(actions | {"follower_2": np.array([0, 0, 0, 1j])})
    with pytest.raises(TypeError, match=r"action of follower_1"):
        parallel.step(actions | {"follower_1": [True, False, True, False]})


def test_the_aec_view_checks_each_action_at_its_own_turn_and_stays_usable():
    env = formation_v0.env()
    env.reset(seed=0)
    assert env.agent_selection == "follower_0"
    with pytest.raises(ValueError, match=r"action of follower_0 has NaN"):
        env.step(np.array([np.nan, 0.0, 0.0, 0.0]))
    env.step(np.zeros(4, np.float32))
    assert env.agent_selection == "follower_1"
    with pytest.raises(ValueError, match=r"action of follower_1 must have shape \(4,\)"):
        env.step(np.zeros(5))
    for _ in range(N - 1):  # the rest of the cycle goes through: the env was not broken
        env.step(np.zeros(4, np.float32))
    assert env.agent_selection == "follower_0" and all(np.isfinite(env.rewards[a]) for a in env.agents)


def test_random_topologies_are_drawn_from_a_documented_seed():
    for name in ("random", "geometric"):
        first, second = build_task(num_followers=8, topology=name), build_task(num_followers=8, topology=name)
        assert first.scenario.topology == second.scenario.topology
        assert first.layout.size == second.layout.size
        assert Topology.named(name, 8) == Topology.named(name, 8, seed=0)
    graphs = [build_task(num_followers=12, topology="random", topology_seed=s).scenario.topology for s in range(4)]
    assert any(graph != graphs[0] for graph in graphs[1:])  # the seed does change the graph
    with pytest.raises(ValueError, match=r"topology_seed applies only"):
        build_task(topology_seed=3)
    with pytest.raises(ValueError, match=r"topology_seed must be an integer >= 0"):
        build_task(num_followers=8, topology="random", topology_seed=-1)


@pytest.mark.parametrize("tilt", [2 * math.pi, 4.0, 0.0, -0.1, math.nan])
def test_safety_limits_keep_max_tilt_where_the_cosine_check_holds(tilt):
    with pytest.raises(ValueError, match=r"SafetyLimits.max_tilt"):
        SafetyLimits(max_tilt=tilt)
    with pytest.raises(ValueError, match=r"thrust_range"):
        SafetyLimits(thrust_range=(0.1, math.inf))
    with pytest.raises(ValueError, match=r"thrust_range must be two numbers"):
        SafetyLimits(thrust_range="ab")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "--num-teams", "0"], "argument --num-teams: expected an integer >= 1"),
        (["train", "--timesteps", "-5"], "argument --timesteps: expected a whole number >= 1"),
        (["train", "--timesteps", "1.5"], "argument --timesteps"),
        (["train", "--threads", "0"], "argument --threads: expected an integer >= 1"),
    ],
)
def test_train_counts_are_refused_before_training(argv, message, tmp_path):
    assert_one_line_error(*cli(*argv, cwd=tmp_path), message)


@pytest.mark.parametrize(
    ("options", "error", "message"),
    [
        ({"topology": ""}, ValueError, "unknown topology ''"),
        ({"topology": []}, TypeError, "topology must be one of"),
        ({"formation": ""}, ValueError, "unknown formation ''"),
        ({"formation": []}, TypeError, "formation must be one of"),
        ({"initial_state": ""}, ValueError, "unknown initial_state ''"),
        ({"leader_reference": ""}, ValueError, "unknown leader_reference ''"),
        ({"disturbances": ""}, ValueError, "disturbances must name a preset"),
    ],
)
def test_empty_names_do_not_mean_the_default(options, error, message):
    with pytest.raises(error, match=message):
        build_task(**options)


def test_the_team_env_refuses_to_step_after_termination_until_reset():
    env = FormationTeamEnv(limits=SafetyLimits(max_tilt=0.2))
    env.reset(seed=0)
    terminated = False
    for _ in range(200):
        _, reward, terminated, truncated, _ = env.step(np.tile([1.0, 0, 0, 0], N))
        if terminated or truncated:
            break
    assert terminated and reward <= -50.0
    with pytest.raises(RuntimeError, match=r"episode has ended"):
        env.step(np.zeros(24))
    env.reset(seed=1)
    env.step(np.zeros(24))


# ----------------------------------------------------------------- 2. nothing non-finite returned
def test_leader_references_that_overflow_are_refused_at_construction():
    with pytest.raises(ValueError, match=r"segment_time=1e-100 s .* peak velocity"):
        Waypoints([[0.0, 0.0], [10.0, 0.0]], segment_time=1e-100)
    with pytest.raises(ValueError, match=r"peak snap"):
        Waypoints([[0.0, 0.0], [10.0, 0.0]], segment_time=0.2)
    with pytest.raises(ValueError, match=r"circle period"):
        Circle(radius=5.0, period=1e-3)
    Waypoints([[0.0, 0.0], [10.0, 0.0]], segment_time=2.0)  # a fast but representable path


WIDE_OPEN = {
    "snap_limit": 1e300,
    "limits": SafetyLimits(max_tilt=3.1, max_rate=1e308, thrust_range=(1e-300, 1e308), max_formation_error=1e308),
}


def test_derived_quantities_that_overflow_end_the_episode_with_a_reason():
    """With the limits opened wide the 14-state can stay finite while the jerk overflows."""
    env = formation_v0.parallel_env(**WIDE_OPEN)
    env.reset(seed=0)
    for _ in range(50):
        obs, rewards, terminations, _, infos = env.step({a: np.ones(4) for a in env.agents})
        values = [*obs.values(), list(rewards.values()), env.state()]
        values += [[v for v in info.values() if isinstance(v, float)] for info in infos.values()]
        assert all(np.isfinite(np.asarray(v, dtype=np.float64)).all() for v in values)
        if any(terminations.values()):
            break
    assert "non-finite" in termination_reason(infos["follower_0"]["termination"])


def test_returned_numbers_survive_a_float32_cast():
    """A yaw acceleration limit of 1e250 made observations of 1e250 (finite in float64, inf
    once a policy casts them to float32); now the episode ends and they come back bounded."""
    limits = SafetyLimits(max_tilt=1.5, max_rate=1e308, thrust_range=(1e-300, 1e308), max_formation_error=1e308)
    env = formation_v0.parallel_env(snap_limit=1e100, yaw_accel_limit=1e250, limits=limits)
    env.reset(seed=0)
    actions = {a: np.array([0.0, 0.0, -1.0, (-1.0) ** i]) for i, a in enumerate(env.agents)}
    obs, rewards, terminations, _, infos = env.step(actions)
    returned = np.concatenate([*obs.values(), list(rewards.values()), env.state()])
    assert np.isfinite(returned.astype(np.float32)).all() and np.abs(returned).max() <= OUTPUT_BOUND
    assert all(terminations.values()) and "non-finite" in termination_reason(infos["follower_0"]["termination"])


def test_float32_rewards_of_the_sb3_env_never_overflow():
    env = FormationVecEnv(num_teams=2, seed=0, reward_weights={"position": 1e300})
    env.reset()
    obs, rewards, dones, infos = env.step(np.zeros((12, 4), np.float32))
    assert rewards.dtype == np.float32 and np.isfinite(rewards).all() and np.isfinite(obs).all()
    assert dones.all() and termination_reason(infos[0]["termination"]) == "non-finite or overflowing output"
    assert np.all(rewards >= -OUTPUT_BOUND - 50)


# ------------------------------------------------------------------ 3. numbers validated, not coerced
@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"max_cycles": 1.5}, "max_cycles"),
        ({"max_cycles": "6"}, "max_cycles"),
        ({"max_cycles": True}, "max_cycles"),
        ({"max_cycles": math.inf}, "max_cycles"),
        ({"num_followers": 6.0}, "num_followers"),
        ({"num_followers": 7.0}, "num_followers"),
        ({"num_followers": True}, "num_followers"),
        ({"substeps": 2.0}, "substeps"),
    ],
)
def test_counts_must_be_integers(options, name):
    with pytest.raises(TypeError, match=f"{name} must be an integer"):
        build_task(**options)


def test_other_counts_name_their_option():
    with pytest.raises(TypeError, match=r"num_teams must be an integer"):
        FormationVecEnv(num_teams=2.0)
    with pytest.raises(TypeError, match=r"num_envs must be an integer"):
        FormationVectorEnv(num_envs="4")
    env = formation_v0.parallel_env()
    with pytest.raises(TypeError, match=r"max_cycles must be an integer"):
        env.max_cycles = 1.5
    with pytest.raises(ValueError, match=r"snap_limit must be a finite number"):
        build_task(snap_limit=math.inf)


# ---------------------------------------------------------- 4. errors that name the option, early
def test_errors_name_the_option():
    with pytest.raises(TypeError, match=r"num_followers must be an integer >= 1, got '6'"):
        build_task(num_followers="6")
    with pytest.raises(TypeError, match=r"scenario must be one of .* or a Scenario, got \[\]"):
        build_task(scenario=[])
    with pytest.raises(ValueError, match=r"FixedStart.follower_positions must be finite"):
        FixedStart(follower_positions=((np.nan, 0.0, 0.0),) * 6)
    with pytest.raises(ValueError, match=r"FixedStart.follower_positions holds 6 followers but the formation has 8"):
        build_task(scenario="paper", num_followers=8)  # at construction, not at reset
    with pytest.raises(ValueError, match=r"horizon / control_period .* is not a finite number of steps"):
        Scenario(horizon=1e308, control_period=1e-10)  # was an OverflowError from round(inf)


def test_step_before_reset_is_a_clear_runtime_error():
    """Each adapter says it in terms of its own API, before looking at the actions."""
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        FormationTeamEnv().step(np.zeros(24))
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        FormationVectorEnv(num_envs=2).step(np.zeros((2, 24)))
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        FormationVecEnv(num_teams=1).step(np.zeros((6, 4), np.float32))
    with pytest.raises(RuntimeError, match=r"reset"):
        formation_v0.parallel_env().step({})


def test_limits_accept_a_mapping_of_their_fields():
    task = build_task(limits={"max_tilt": 1.0})
    assert task.scenario.limits == SafetyLimits(max_tilt=1.0)
    with pytest.raises(TypeError, match=r"unknown limits field\(s\) \['max_tlt'\]"):
        build_task(limits={"max_tlt": 1.0})
    with pytest.raises(ValueError, match=r"SafetyLimits.max_tilt"):
        build_task(limits={"max_tilt": 7.0})
    with pytest.raises(TypeError, match=r"limits must be a SafetyLimits or a mapping"):
        build_task(limits=1.0)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"num_followers": 10**12}, "num_followers=1000000000000 needs about"),
        ({"substeps": 10**12}, "substeps must be at most"),
        ({"num_followers": 10**5, "topology": "complete"}, "the complete topology of 100000 followers needs about"),
    ],
)
def test_sizes_that_cannot_fit_are_refused_from_an_estimate(options, message):
    with pytest.raises(ValueError, match=message):
        build_task(**options)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["demo", "--horizon", "1e12", "--no-progress", "--no-figures", "--out", "o"], "horizon 1e+12 s"),
        (["certificate", "--followers", "100000000", "--topology", "ring"], "certificate of 100000000 followers"),
    ],
)
def test_cli_sizes_that_cannot_fit_are_refused(argv, message, tmp_path):
    assert_one_line_error(*cli(*argv, cwd=tmp_path, timeout=120), message)


# ------------------------------------------------------------------------------------- 5. CLI
@pytest.fixture(scope="module")
def broken_runs(tmp_path_factory):
    """Run folders with a zip holding no model, a broken config.yaml, a garbage vecnormalize.pkl."""
    import shutil
    from pathlib import Path

    root = tmp_path_factory.mktemp("broken")
    model = Path(__file__).resolve().parents[1] / "training" / "results" / "ppo_snap" / "model.zip"
    (root / "nomodel").mkdir()
    with zipfile.ZipFile(root / "nomodel" / "model.zip", "w") as archive:
        archive.writestr("notes.txt", "no model here")
    (root / "notzip").mkdir()
    (root / "notzip" / "model.zip").write_text("plain text")
    for name, config in (("badconfig", "algo: [ppo\n"), ("listconfig", "- a\n- b\n")):
        (root / name).mkdir()
        shutil.copy(model, root / name / "model.zip")
        (root / name / "config.yaml").write_text(config)
    (root / "badstats").mkdir()
    shutil.copy(model, root / "badstats" / "model.zip")
    (root / "badstats" / "vecnormalize.pkl").write_bytes(b"\x80\x04garbage")
    (root / "syntax.yml").write_text("quadform/Formation-v0: {n_steps: [1\n")
    (root / "abc.yml").write_text('quadform/Formation-v0:\n  learning_rate: "abc"\n')
    return root


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["eval", "--policy", "nomodel"], "holds no SB3 model"),
        (["eval", "--policy", "notzip"], "is not an SB3 model file"),
        (["eval", "--policy", "badconfig"], "config.yaml is not valid YAML"),
        (["eval", "--policy", "listconfig"], "config.yaml must hold a mapping"),
        (["eval", "--policy", "badstats"], "vecnormalize.pkl is not a VecNormalize statistics file"),
        (["train", "--hyperparams", "syntax.yml"], "syntax.yml is not valid YAML"),
        (["train", "--hyperparams", "abc.yml"], "hyperparameter learning_rate must be a finite number, got 'abc'"),
        (["train", "--device", "nope"], "--device 'nope' is not a torch device"),
        (["train", "--set", "n_stepz=5"], "unknown ppo hyperparameter(s) ['n_stepz']"),
    ],
)
def test_user_errors_are_one_line_without_traceback(argv, message, broken_runs):
    extra = ["--suite", "quick", "--no-progress", "--out", "out"] if argv[0] == "eval" else ["--timesteps", "8"]
    assert_one_line_error(*cli(*argv, *extra, cwd=broken_runs), message)


def test_output_paths_are_checked_before_the_work(tmp_path):
    (tmp_path / "file").write_text("")
    for argv in (
        ["eval", "--policy", "zero", "--no-progress", "--out", "file/report.json"],
        ["bench", "--quick", "--out", "file"],
        ["demo", "--no-progress", "--out", "file"],
        ["robustness", "--no-progress", "--out", "file"],
        ["video", "--policy", "zero", "--out", "file/x.gif"],
    ):
        code, lines = cli(*argv, cwd=tmp_path, timeout=60)  # refused at once, not after minutes of work
        assert_one_line_error(code, lines, "is a file, not a folder")
    assert_one_line_error(*cli("demo", "--out", "figures.png", cwd=tmp_path), "--out names a folder")


def test_one_out_rule_a_suffix_names_the_file_else_a_folder(tmp_path):
    from quadform_env.cli import output_file

    assert output_file(tmp_path / "r.json", "eval_zero.json", (".json",)) == tmp_path / "r.json"
    assert output_file(tmp_path / "reports", "eval_zero.json", (".json",)) == tmp_path / "reports" / "eval_zero.json"
    assert (tmp_path / "reports").is_dir()


# ----------------------------------------------------------------------- 6. loading trained models
@pytest.fixture(scope="module")
def sac_zip(tmp_path_factory):
    """A SAC model saved alone (no config.yaml, no statistics)."""
    from stable_baselines3 import SAC

    folder = tmp_path_factory.mktemp("sac")
    env = FormationVecEnv(num_teams=1, seed=0)
    SAC("MlpPolicy", env, buffer_size=64, learning_starts=1, policy_kwargs={"net_arch": [8]}, device="cpu").save(
        folder / "model.zip"
    )
    return folder / "model.zip"


def test_the_algorithm_comes_from_the_model_file(sac_zip):
    from stable_baselines3 import SAC

    from baselines.loading import algorithm_of_model, resolve_policy

    assert algorithm_of_model(sac_zip) == "sac"
    with pytest.warns(UserWarning, match=r"no normalisation statistics"):
        policy, _, _, team = resolve_policy(str(sac_zip))
    assert isinstance(policy.model, SAC) and policy.normalizer is None and not team
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an explicit "none" is a choice, not a warning
        assert resolve_policy(str(sac_zip), normalization="none")[0].normalization_path is None
    (sac_zip.parent / "config.yaml").write_text("algo: ppo\n")
    try:
        with pytest.raises(ValueError, match=r"holds a SAC model but .* says 'ppo'"):
            resolve_policy(str(sac_zip))
    finally:
        (sac_zip.parent / "config.yaml").unlink()


def test_normalisation_statistics_are_found_explicitly(tmp_path):
    from pathlib import Path

    from baselines.loading import resolve_policy

    run = Path(__file__).resolve().parents[1] / "training" / "results" / "ppo_snap"
    policy = resolve_policy(str(run))[0]
    assert policy.normalization_path == run / "vecnormalize.pkl" and policy.normalizer is not None
    explicit = resolve_policy(str(run / "model.zip"), normalization=str(run / "vecnormalize.pkl"))[0]
    assert explicit.normalization_path == run / "vecnormalize.pkl"
    with pytest.raises(FileNotFoundError, match=r"no normalisation statistics file"):
        resolve_policy(str(run), normalization=str(tmp_path / "missing.pkl"))


def test_the_recorded_command_reruns_as_written(monkeypatch):
    import training.train
    from quadform_env import cli as quadform_cli

    seen = {}
    monkeypatch.setattr(training.train, "train", lambda args: seen.setdefault("args", args))
    argv = ["train", "--timesteps", "100", "--seed", "3", "--env-kwargs", "topology='path'"]
    assert quadform_cli.main(argv) == 0
    command = seen["args"].command_line
    assert command == "quadform " + shlex.join(argv) and "train train" not in command
    assert training.train.command_line(seen["args"]) == command
    again = quadform_cli.build_parser().parse_args(shlex.split(command)[1:])
    assert again.timesteps == 100 and again.seed == 3 and again.env_kwargs == ["topology='path'"]


# ----------------------------------------------------------------------------- 7. dependency drift
def test_the_bench_uses_the_installed_simple_spread_and_reports_broken_imports(monkeypatch):
    import importlib.util

    from quadform_env.benchmarks import suite
    from quadform_env.extras import BrokenExtra

    if importlib.util.find_spec("mpe2") is not None:
        name, module = suite.simple_spread_module()
        assert name in suite.SIMPLE_SPREAD_VERSIONS and hasattr(module, "parallel_env")
    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda n, *a: object() if n == "vmas" else real_find_spec(n, *a))
    monkeypatch.setitem(sys.modules, "vmas", None)  # installed, but its import fails
    with pytest.raises(BrokenExtra, match=r"VMAS is installed but fails to import"):
        suite.vmas_module()


def test_require_tells_a_broken_extra_from_a_missing_one(tmp_path, monkeypatch):
    from quadform_env.extras import BrokenExtra, MissingExtra, require

    (tmp_path / "quadform_broken_extra").mkdir()
    (tmp_path / "quadform_broken_extra" / "__init__.py").write_text("raise ImportError('renamed in 2.0')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(BrokenExtra, match=r"installed but fails to import: ImportError: renamed in 2\.0"):
        require("quadform_broken_extra", "testing", "pip install it")
    with pytest.raises(MissingExtra, match=r"testing needs quadform_absent_extra: pip install it"):
        require("quadform_absent_extra", "testing", "pip install it")


# ------------------------------------------------------------------------------------ fuzz test
NAMES = ("ring", "path", "star", "complete", "random", "geometric", "paper", "", "nope")
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-3, 10**13),
    st.booleans(),
    st.text(max_size=3),
    st.none(),
    st.lists(st.integers(0, 3), max_size=2),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    options=st.fixed_dictionaries(
        {},
        optional={
            "num_followers": st.one_of(st.integers(1, 8), VALUES),
            "topology": st.one_of(st.sampled_from(NAMES), VALUES),
            "formation": st.one_of(st.sampled_from(("line", "grid", "circle", "wedge", "")), VALUES),
            "max_cycles": st.one_of(st.integers(1, 20), VALUES),
            "substeps": st.one_of(st.integers(1, 3), VALUES),
            "control_period": st.one_of(st.floats(0.005, 0.2), VALUES),
            "snap_limit": st.one_of(st.floats(1e-3, 1e300), VALUES),
            "action_mode": st.sampled_from(("snap", "residual", "", "x")),
            "limits": st.one_of(
                st.fixed_dictionaries({"max_tilt": st.floats(-1.0, 7.0)}), st.just({"max_rate": 1e308}), VALUES
            ),
        },
    ),
    actions=st.lists(
        st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-2.0, 2.0), st.integers(-3, 3)),
        min_size=1,
        max_size=40,
    ),
)
def test_fuzz_options_and_actions_give_a_clean_error_or_finite_outputs(options, actions):
    try:
        env = FormationTeamEnv(**options)
    except (TypeError, ValueError) as error:
        assert str(error)  # a message, which the parametrised tests above check in detail
        return
    n = env.task.num_followers
    obs, info = env.reset(seed=0)
    assert np.isfinite(obs).all()
    pool = np.resize(np.asarray(actions, dtype=np.float64), 4 * n * 4)
    for k in range(4):
        action = pool[k * 4 * n : (k + 1) * 4 * n]
        if not np.isfinite(action).all():
            with pytest.raises(ValueError, match=r"NaN or inf"):
                env.step(action)
            continue
        obs, reward, terminated, truncated, info = env.step(action)
        numbers = [obs, reward, *(v for v in info.values() if not isinstance(v, str))]
        assert all(np.isfinite(np.asarray(v, dtype=np.float64)).all() for v in numbers)
        if terminated or truncated:
            break


#: Limits opened wide (tilt to 0.999 π, thrust 1e-9 … 1e9 M g, rates and formation errors to 1e9):
#: with a snap limit of tens of m/s⁴, bang-bang actions drive some of 256 teams to states near
#: 1e290 within twenty-odd steps, while the other teams go on and are reset on their own.
WIDE_OPEN_LIMITS = SafetyLimits(
    max_tilt=0.999 * math.pi, thrust_range=(1e-9, 1e9), max_rate=1e9, max_formation_error=1e9
)


@pytest.fixture(scope="module")
def wide_open_batches():
    """Vector and SB3 envs of 256 teams with :data:`WIDE_OPEN_LIMITS`, built once per snap limit."""
    built = {}

    def batch(adapter: str, snap_limit: float):
        if (adapter, snap_limit) not in built:
            options = {"snap_limit": snap_limit, "limits": WIDE_OPEN_LIMITS}
            env = (
                FormationVectorEnv(num_envs=256, **options) if adapter == "vector" else FormationVecEnv(256, **options)
            )
            built[adapter, snap_limit] = env
        return built[adapter, snap_limit]

    return batch


@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)
@given(
    adapter=st.sampled_from(("vector", "sb3")),
    seed=st.integers(0, 2**16),
    snap_limit=st.sampled_from((10.0, 20.0, 40.0)),
    flip=st.floats(0.0, 0.1),
)
def test_fuzz_wide_open_limits_partial_resets_of_256_teams_never_raise(
    wide_open_batches, adapter, seed, snap_limit, flip
):
    """Defect class of issue 32: teams that overflow (states near 1e290) and the partial resets
    of other teams in the same batch. Every step goes through, every returned number is finite
    and within OUTPUT_BOUND, and a team that ended on an overflowing output says so."""
    env = wide_open_batches(adapter, snap_limit)
    rng = np.random.default_rng(seed)
    if adapter == "vector":
        env.reset(seed=seed)
        actions = rng.choice([-1.0, 1.0], size=(256, 24)).astype(np.float32)
    else:
        env.seed(seed)
        env.reset()
        actions = rng.choice([-1.0, 1.0], size=(256 * N, 4)).astype(np.float32)
    for _ in range(30):
        actions[rng.random(actions.shape) < flip] *= -1
        if adapter == "vector":
            obs, rewards, terminated, _, infos = env.step(actions.copy())
            numbers = [obs, rewards, *(v for v in infos.values())]
            codes = infos["termination"]
            beyond = np.abs(env.task.team.state.reshape(256, -1)).max(axis=1) > OUTPUT_BOUND
            assert (terminated[beyond] & (codes[beyond] & Termination.OVERFLOW > 0)).all()  # ended on it, and says so
        else:
            obs, rewards, _, infos = env.step(actions.copy())
            numbers = [obs, rewards, *(info["terminal_observation"] for info in infos if info)]
            codes = np.array([info["termination"] for info in infos if info], dtype=np.int64)
        for values in numbers:
            values = np.asarray(values, dtype=np.float64)
            assert np.isfinite(values).all() and np.abs(values).max(initial=0.0) <= OUTPUT_BOUND
        assert not (codes & ~sum(Termination)).any()  # termination bits that each name a reason
