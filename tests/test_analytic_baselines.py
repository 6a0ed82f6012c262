"""The analytic baselines and the action modes built on the law: the integral law's certificate
against an independent team-level construction, offset removal in simulation, the tuned gains,
the gain-box certificate, and the ``gains`` and ``setpoint`` modes through the envs."""

import json
import math
import re

import numpy as np
import pytest
from conftest import largest_frozen_box_radius

from baselines.analytic import IntegralPolicy, load_tuned_gains, tuned_gains_path
from baselines.consensus import ConsensusPolicy
from quadform_env.control.certificate import chain_discretisation, stability_certificate
from quadform_env.control.gains import FollowerGains, NotHurwitzError
from quadform_env.control.graph import Topology
from quadform_env.control.integral import (
    IntegralGains,
    check_integral_gains,
    integral_certificate,
    integral_continuous_modes,
)
from quadform_env.disturbances import ConstantForce, ModelMismatch, steady_slot_error
from quadform_env.task.config import build_task


# ------------------------------------------------------------------------- integral law
def team_integral_matrix(topology: Topology, alpha, dt: float) -> np.ndarray:
    """The whole team's sampled-data loop of the integral law on one axis, built from L, H, K
    directly (no eigen-decomposition): per follower x (4), Z (1), u[n−1] (1)."""
    n = topology.num_followers
    G = topology.grounded_laplacian().toarray()  # L + H̄
    K = topology.normaliser
    Adj = np.diag(K) - G  # a_ij (the leader's part H_a sits in K and in G's diagonal)
    A, B = chain_discretisation(4, dt)
    size = 6 * n
    xs = [np.arange(n) * 4 + k for k in range(4)]  # x_k of every follower
    z0, u0 = 4 * n, 5 * n
    # u[n] = K⁻¹ (−α⁰ (Z[n−1] + dt G x₁) − Σ_k α^k G x_k + Adj u[n−1]) as rows over the state
    U = np.zeros((n, size))
    U[:, xs[0]] += -alpha[0] * dt * G
    for k in range(4):
        U[:, xs[k]] += -alpha[k + 1] * G
    U[:, z0 : z0 + n] += -alpha[0] * np.eye(n)
    U[:, u0 : u0 + n] += Adj
    U /= K[:, None]
    M = np.zeros((size, size))
    for i in range(n):
        rows = [xs[k][i] for k in range(4)]
        M[np.ix_(rows, rows)] = A
        M[rows] += np.outer(B, U[i])
    M[z0 : z0 + n, z0 : z0 + n] = np.eye(n)
    M[z0 : z0 + n, xs[0]] += dt * G  # Z[n] = Z[n−1] + dt C(S¹)
    M[u0 : u0 + n] = U
    return M


@pytest.mark.parametrize("name,dt", [("paper", 0.05), ("paper", 0.01), ("path", 0.05), ("star", 0.02)])
def test_integral_certificate_matches_the_team_state_space(name, dt):
    topology = Topology.paper() if name == "paper" else Topology.named(name, 5)
    gains = IntegralGains()
    certificate = integral_certificate(topology, gains, dt)
    team = np.linalg.eigvals(team_integral_matrix(topology, np.array(gains.position), dt))
    rates = np.log(np.abs(team)) / dt
    np.testing.assert_allclose(rates.max(), certificate.position.max_real_part, rtol=1e-7, atol=1e-9)
    # the certificate lists each distinct λ once: every team eigenvalue μ is one of its modes
    modes = certificate.position.modes
    mu = np.exp(modes[np.isfinite(modes.real)] * dt)
    for value in team[np.abs(team) > 1e-9]:  # deadbeat modes (μ = 0) are reported as −inf
        assert np.min(np.abs(mu - value)) < 1e-6
    assert certificate.position.law == "integral"
    assert certificate.stable == (name != "path")  # the path of 5 at dt = 0.05 is not


def test_integral_gains_are_the_designed_polynomial_and_its_limit():
    gains = IntegralGains()
    np.testing.assert_allclose(gains.position, [0.0234375, 0.265625, 1.15625, 2.4375, 2.5])
    np.testing.assert_allclose(
        np.sort(integral_continuous_modes(gains.position).real), [-0.75, -0.5, -0.5, -0.5, -0.25], atol=2e-5
    )
    paper = Topology.paper()
    # dt → 0: the sampled modes approach the continuous polynomial's slowest root −0.25
    assert integral_certificate(paper, gains, 1e-3).position.max_real_part == pytest.approx(-0.25, abs=0.01)
    # at dt = 0.05 the decentralised law keeps the paper law's Nyquist-mode margin (same α⁴)
    plain = stability_certificate(paper, FollowerGains(), "feedforward", dt=0.05).position.max_real_part
    assert integral_certificate(paper, gains, 0.05).position.max_real_part == pytest.approx(plain, abs=1e-3)


def test_integral_gains_that_break_the_decentralised_law_are_rejected():
    # the paper's four poles plus one at −0.2: Hurwitz, yet unstable at dt = 0.05 on the ring
    gains = IntegralGains.from_poles((0.2, 0.25, 0.5, 0.75, 1.0))
    assert integral_certificate(Topology.paper(), gains, 0.01).stable
    with pytest.raises(NotHurwitzError, match=r"gains: the integral law .* unstable on paper at dt = 0\.05"):
        check_integral_gains(Topology.paper(), gains, 0.05)
    with pytest.raises(NotHurwitzError, match=r"IntegralGains\.position"):
        IntegralGains((1.0, 0.1, 0.1, 0.1, 0.1))
    with pytest.raises(ValueError, match="needs 5 gains"):
        IntegralGains((0.1, 0.2, 0.3, 0.4))


def settle(policy, options, seconds=90.0, seed=5):
    task = build_task(**options)
    obs = task.reset(seed)
    start = np.ones(task.num_followers, dtype=bool)
    for _ in range(round(seconds / task.scenario.control_period)):
        actions, _ = policy.predict(obs[0], None, start)
        start[:] = False
        result = task.step(np.asarray(actions)[None])
        assert not result.terminated[0], task.describe_termination()
        obs = result.observations
    return task.team.arrays.slot_error[0].copy(), task


FORCES = np.array([[0.04, 0, 0], [0, -0.03, 0], [0, 0, 0.02], [0.02, 0.02, -0.02], [0, 0, 0], [-0.03, 0, 0]])


def test_integral_law_removes_the_offset_of_a_constant_force():
    options = {"disturbances": [ConstantForce(force=FORCES)], "max_cycles": 5000}
    task = build_task(**options)
    feedforward_error, _ = settle(ConsensusPolicy.for_task(task), options, seconds=160.0)
    predicted = steady_slot_error(FORCES, gains=task.scenario.gains, params=task.scenario.params)
    assert np.abs(predicted).max() > 0.5
    np.testing.assert_allclose(feedforward_error, predicted, rtol=0.01, atol=0.01 * np.abs(predicted).max())
    integral_error, _ = settle(IntegralPolicy.for_task(task), options, seconds=160.0)
    assert np.abs(integral_error).max() < 1e-3 * np.abs(predicted).max()  # ~1e-4 of the offset


def test_integral_law_removes_the_offset_of_a_mass_mismatch():
    ratios = np.array([1.002, 0.999, 1.0, 1.001, 0.998, 1.0005])
    options = {"disturbances": [ModelMismatch(mass_scale=ratios)], "max_cycles": 5000}
    task = build_task(**options)
    predicted = steady_slot_error(np.zeros((6, 3)), ratios, task.scenario.gains, task.scenario.params)
    feedforward_error, _ = settle(ConsensusPolicy.for_task(task), options, seconds=160.0)
    np.testing.assert_allclose(feedforward_error, predicted, rtol=0.01, atol=0.01 * np.abs(predicted).max())
    integral_error, _ = settle(IntegralPolicy.for_task(task), options, seconds=160.0)
    assert np.abs(integral_error).max() < 1e-3 * np.abs(predicted).max()


def test_integral_policy_resets_its_accumulator_on_episode_start():
    task = build_task()
    obs = task.reset(0)[0]
    policy = IntegralPolicy.for_task(task)
    first, _ = policy.predict(obs, None, np.ones(6, dtype=bool))
    policy.predict(obs, None, np.zeros(6, dtype=bool))
    again, _ = policy.predict(obs, None, np.ones(6, dtype=bool))
    np.testing.assert_array_equal(first, again)
    with pytest.raises(ValueError, match="snap mode"):
        IntegralPolicy.for_task(build_task(action_mode="residual"))


# ---------------------------------------------------------------------------- tuned gains
@pytest.mark.parametrize(
    "suite,law,name",
    [("standard", "feedforward", "tuned"), ("robust", "feedforward", "tuned:robust"),
     ("robust", "integral", "tuned-integral:robust")],
)  # fmt: skip
def test_shipped_tuned_gains_are_certified_and_load(suite, law, name):
    from baselines.loading import resolve_policy
    from baselines.suites import suite as suite_of

    path = tuned_gains_path(suite, law)
    if not path.is_file():
        pytest.skip(f"no tuned {law} gains shipped for {suite}")
    data = json.loads(path.read_text())
    gains = load_tuned_gains(path)
    for dt in (0.05, 0.01):
        if law == "integral":
            assert integral_certificate(Topology.paper(), gains, dt).stable
        else:
            assert stability_certificate(Topology.paper(), gains, "feedforward", dt=dt).stable
    assert data["tuning_score"] > 1.0 and data["suite"] == suite and data["law"] == law
    evaluation_seeds = {seed for s in suite_of(suite) for seed in s.seeds if s.name != "paper"}
    tuning_seeds = {seed for seeds in data["tuning_seeds"].values() for seed in seeds}
    assert tuning_seeds and not (evaluation_seeds & tuning_seeds)
    policy = resolve_policy(name)[0]
    assert policy.gains == gains and policy.gains not in (FollowerGains(), IntegralGains())


def test_tuning_objective_is_zero_at_the_paper_gains_and_rejects_unstable_candidates():
    from baselines.tuning import UNSTABLE_COST, SuiteObjective, tuning_scenarios

    objective = SuiteObjective("quick")
    value, ratios = objective(np.zeros(6))
    assert value == pytest.approx(0.0, abs=1e-12) and all(r == pytest.approx(1.0) for r in ratios.values())
    # α⁴ × 1/4 and α¹ × 4: not Hurwitz, not flown
    unstable, _ = objective(np.array([math.log(4), 0, 0, -math.log(4), 0, 0]))
    assert unstable >= UNSTABLE_COST
    assert {s.name for s in tuning_scenarios("standard")} == {"train", "circle"}  # paper held out


# ------------------------------------------------------------------------ gain-box certificate
def test_characteristic_polynomial_is_affine_in_the_gains():
    from quadform_env.control.gain_box import characteristic

    a0 = np.array(FollowerGains().position)
    a1 = a0 * np.array([1.3, 0.8, 1.1, 0.9])
    for lam in (0.121, 1.0, 1.879):
        mid = characteristic(lam, 0.3 * a0 + 0.7 * a1, 0.05, "position")
        ends = 0.3 * characteristic(lam, a0, 0.05, "position") + 0.7 * characteristic(lam, a1, 0.05, "position")
        np.testing.assert_allclose(mid, ends, atol=1e-12)


def spectral_radii(polynomials: np.ndarray) -> np.ndarray:
    """Largest root modulus of each monic polynomial (K, n + 1), through batched companion matrices."""
    n = polynomials.shape[1] - 1
    companion = np.zeros((polynomials.shape[0], n, n))
    companion[:, 0, :] = -polynomials[:, 1:] / polynomials[:, :1]
    companion[:, 1:, :-1] = np.eye(n - 1)
    return np.abs(np.linalg.eigvals(companion)).max(axis=1)


def test_segment_test_agrees_with_a_dense_grid():
    from quadform_env.control.gain_box import segment_stable

    rng = np.random.default_rng(3)
    t = np.linspace(0, 1, 2001)[:, None]
    agree = unstable_inside = 0
    for _ in range(150):
        ends = [np.poly(np.concatenate([rng.uniform(-0.98, 0.98, 1), [complex(*z), complex(*z).conjugate()]])).real
                for z in rng.uniform(-0.69, 0.69, (2, 2))]  # fmt: skip
        ends = [np.polymul(p, np.poly(rng.uniform(-0.9, 0.9, 2))) for p in ends]  # degree 5
        grid = bool(np.all(spectral_radii((1 - t) * ends[0] + t * ends[1]) < 1.0))
        agree += segment_stable(*ends) == grid
        unstable_inside += not grid
    assert agree == 150 and unstable_inside > 5  # both kinds of segment occur


def test_gain_box_certificate_accepts_the_default_box_and_samples_confirm_it():
    from quadform_env.control.gain_box import DEFAULT_GAIN_BOX, certify_gain_box

    paper = Topology.paper()
    certificate = certify_gain_box(paper, FollowerGains(), DEFAULT_GAIN_BOX, 0.05)
    assert certificate.stable and certificate.exact
    # random frozen gains inside the box: every mode inside the unit circle
    assert largest_frozen_box_radius(DEFAULT_GAIN_BOX, paper, 0.05, samples=200, seed=0) < 1.0


def test_an_unstable_gain_box_is_rejected_naming_the_option():
    from quadform_env.control.certificate import _closed_loop
    from quadform_env.control.gain_box import certify_gain_box

    certificate = certify_gain_box(Topology.paper(), FollowerGains(), 1.1, 0.05)  # α⁴ × 1.1 breaks dt = 0.05
    assert not certificate.stable and "λ = 1.8792" in certificate.failure
    alpha = np.array(FollowerGains().position) * np.array([1, 1, 1, 1.1])
    assert np.abs(np.linalg.eigvals(_closed_loop("feedforward", 1.8791529, alpha, 0.05, "position"))).max() > 1.0
    with pytest.raises(ValueError, match=r"gain_box .* not certified stable .* control_period=0\.05"):
        build_task(action_mode="gains", gain_box=1.1)
    assert build_task(action_mode="gains", gain_box=1.1, control_period=0.01).gain_box_certificate.stable
    with pytest.raises(ValueError, match="gain_box"):
        build_task(action_mode="gains", gain_box=[(1.2, 2.0)] * 6)  # low > 1: a = 0 would not be the law
    with pytest.raises(ValueError, match="setpoint_bounds"):
        build_task(action_mode="setpoint", setpoint_bounds=(1.0, -0.1, 0.1, 0.5))


# ------------------------------------------------------------------- action modes in the envs
@pytest.mark.parametrize("mode,size", [("gains", 6), ("setpoint", 10)])
def test_law_modes_through_every_adapter(mode, size):
    import gymnasium

    from quadform_env.envs import FormationParallelEnv
    from quadform_env.envs.sb3 import FormationVecEnv

    env = FormationParallelEnv(action_mode=mode, max_cycles=40)
    assert all(env.action_space(a).shape == (size,) for a in env.possible_agents)
    snap = FormationParallelEnv(max_cycles=40, observation_dtype="float64")  # the law exact through observations
    env.reset(seed=4)
    snap_obs, _ = snap.reset(seed=4)
    law = ConsensusPolicy.from_env(snap)
    for _ in range(40):
        zero = {a: np.zeros(size) for a in env.agents}
        _, rewards, *_ = env.step(zero)
        snap_obs, snap_rewards, *_ = snap.step(law.predict(snap_obs)[0])
    np.testing.assert_allclose(env.task.team.state, snap.task.team.state, atol=1e-12)  # zero action = the law
    np.testing.assert_allclose(list(rewards.values()), list(snap_rewards.values()), atol=1e-14)
    vec = FormationVecEnv(num_teams=2, action_mode=mode)
    assert vec.action_space.shape == (size,)
    vec.reset()
    vec.step(np.full((12, size), 0.3))
    ids = {"gains": "quadform/FormationGains-v0", "setpoint": "quadform/FormationSetpoint-v0"}
    team = gymnasium.make(ids[mode])
    assert team.action_space.shape == (6 * size,)
    team.reset(seed=0)
    assert np.isfinite(team.step(np.zeros(6 * size))[1])
    vector = gymnasium.make_vec(ids[mode], num_envs=2)
    vector.reset(seed=0)
    assert vector.step(np.zeros((2, 6 * size)))[0].shape[0] == 2


def test_a_constant_setpoint_offset_moves_the_steady_errors_by_the_inverse_consensus_operator():
    task = build_task(action_mode="setpoint", max_cycles=5000)
    topology = task.scenario.topology
    task.reset(2)
    action = np.zeros((1, 6, 10))
    action[0, :, 0] = np.linspace(-0.6, 0.6, 6)  # δp_x per follower [Δp = 1 m]
    action[0, :, 1] = 0.3
    for _ in range(3000):  # 150 s
        result = task.step(action)
    assert not result.terminated[0]
    offsets = action[0, :, :3] * task.setpoint_bounds[0]
    G = topology.grounded_laplacian().toarray()
    predicted = np.linalg.solve(G, topology.normaliser[:, None] * offsets)  # G e = K δp
    np.testing.assert_allclose(task.team.arrays.slot_error[0], predicted, atol=2e-3)
    assert np.abs(predicted - offsets).max() > 0.1  # the neighbours pull back: not simply δp


def test_quadform_tune_writes_certified_gains_within_its_budget(tmp_path):
    from quadform_env import cli

    out = tmp_path / "tuned.json"
    assert cli.main(["tune", "--suite", "quick", "--budget", "4", "--no-progress", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["wall_s"] < 4 + 15  # stops at the budget (plus at most one candidate's rollouts)
    assert data["tuning_score"] >= 1.0  # never worse than the paper's gains it starts from
    assert data["certificate_max_real_part"] < 0 and load_tuned_gains(out).position == tuple(data["alpha_p"])
    with pytest.raises(ValueError, match="unknown suite"):
        from baselines.tuning import tune

        tune("nosuch", budget_s=1.0, progress=False)


def test_score_against_the_best_analytic_baseline_from_the_cache():
    from baselines.references import against_best

    cache = {
        "suites": {
            "quick": {
                "reference_cost": {"train": 10.0, "circle": 4.0},
                "baselines": {
                    "feedforward": {"score": 1.0, "score_per_scenario": {"train": 1.0, "circle": 1.0}},
                    "tuned": {"score": 2.0, "score_per_scenario": {"train": 2.5, "circle": 1.6}},
                },
                "best": "tuned",
            }
        }
    }
    report = {
        "suite": "quick",
        "score": math.sqrt(3.0 * 2.0),
        "score_per_scenario": {"train": 3.0, "circle": 2.0},
        "reference_scenarios": {"train": {"cost": 10.0}, "circle": {"cost": 4.0}},
    }
    best = against_best(report, cache)
    assert best["best"] == "tuned" and best["score"] == pytest.approx(math.sqrt(6.0) / 2.0)
    assert best["per_scenario"] == pytest.approx({"train": 1.2, "circle": 1.25})
    cache["suites"]["quick"]["baselines"]["integral"] = {
        "score": 1.5,
        "score_per_scenario": {"train": 1.1, "circle": 2.0},
    }
    strict = against_best(report, cache)["best_per_scenario"]  # the best on circle is not the suite's best
    assert strict == {
        "train": {"best": "tuned", "score": pytest.approx(1.2)},
        "circle": {"best": "integral", "score": 1.0},
    }
    report["reference_scenarios"]["train"]["cost"] = 10.1  # the law or the suite changed since
    assert "stale" in against_best(report, cache)["unavailable"]
    assert "no cached" in against_best(dict(report, suite="robust"), cache)["unavailable"]


def test_quadform_eval_reports_the_score_against_the_cached_best_baseline(tmp_path, capsys):
    """The shipped cache matches what the code computes now (rerun `quadform references` if not)."""
    from quadform_env import cli

    out = tmp_path / "eval.json"
    assert cli.main(["eval", "--policy", "integral", "--suite", "quick", "--no-progress", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    best = report["against_best_analytic"]
    assert "unavailable" not in best, best
    assert best["best"] == "tuned" and best["score"] == pytest.approx(report["score"] / best["best_score"])
    text = capsys.readouterr().out
    assert "against the best analytic baseline of the suite (tuned" in text and "vs best here" in text
    train = best["best_per_scenario"]["train"]
    assert train["best"] == "tuned" and f"{train['score']:.3f} (tuned)" in text


def test_a_tuning_file_records_the_command_machine_and_date_it_came_from(tmp_path):
    """``write_tuning`` with a command writes the provenance the docs' tuned-gains table names,
    and the file still loads as gains."""
    from baselines.tuning import TuningResult, write_tuning

    result = TuningResult(
        suite="quick",
        law="feedforward",
        alpha_p=(0.1, 0.8, 2.2, 2.5),
        alpha_psi=(0.4, 1.3),
        objective=-0.5,
        per_scenario={"train": 1.6, "circle": 1.7},
        evaluations=3,
        wall_s=1.0,
        seed=1,
        budget_s=1.0,
        max_real_part=-0.2,
    )
    path = write_tuning(result, tmp_path / "gains.json", "quadform tune --suite quick --out gains.json")
    data = json.loads(path.read_text())
    assert data["command"] == "quadform tune --suite quick --out gains.json"
    assert data["machine"] and re.fullmatch(r"\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}Z", data["date"])
    assert list(load_tuned_gains(path).position) == [0.1, 0.8, 2.2, 2.5]
    plain = json.loads(write_tuning(result, tmp_path / "plain.json").read_text())
    assert "command" not in plain and plain["tuning_score"] == pytest.approx(math.exp(0.5))
