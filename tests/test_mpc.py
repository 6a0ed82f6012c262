"""The ``mpc`` ceiling: its program against independent solves, its closed loop against the
open-loop optimum of one axis, its limits, its leader prediction and its place on the board."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import linprog, minimize

from baselines.loading import ANALYTIC_BASELINES, BUILTIN_POLICIES, CEILING_POLICIES, resolve_policy
from baselines.mpc import FollowerProgram, MPCPolicy, chain_matrices, prediction_grid
from baselines.references import kept_ceiling, merge_ceiling
from baselines.rollout import rollout_scenario
from baselines.suites import EvalScenario
from quadform_env.control.leader import Circle
from quadform_env.task.config import build_task

DT = 0.05


def _chain_lp(x0: np.ndarray, blocks: np.ndarray, dt: float, weights, limit: float) -> float:
    """Independent optimum (scipy HiGHS, condensed in the inputs) of one axis of the chain:
    min Σ_j h_j (w_p |p_j| + w_v |ṗ_j|) over |u_j| ≤ limit, by stepping the chain at the control rate."""
    a, b = chain_matrices(4, dt)
    m = len(blocks)
    h = blocks * dt
    # state after each block: free + G u, built by stepping one control period at a time
    free = np.zeros((m, 4))
    gain = np.zeros((m, 4, m))
    x, g = x0.astype(float).copy(), np.zeros((4, m))
    for j, n in enumerate(blocks):
        for _ in range(n):
            x = a @ x
            g = a @ g
            g[:, j] += b
        free[j], gain[j] = x, g
    # variables: u (m) and one epigraph s (m) per weighted order; |free + G u| ≤ s
    orders = [(order, w) for order, w in enumerate(weights) if w > 0]
    size = m * (1 + len(orders))
    c = np.concatenate([np.zeros(m)] + [w * h for _, w in orders])
    rows, rhs = [], []
    for k, (order, _) in enumerate(orders):
        for sign in (1.0, -1.0):
            block = np.zeros((m, size))
            block[:, :m] = sign * gain[:, order, :]
            block[:, m * (k + 1) : m * (k + 2)] = -np.eye(m)
            rows.append(block)
            rhs.append(-sign * free[:, order])
    bounds = [(-limit, limit)] * m + [(0, None)] * (size - m)
    res = linprog(c, A_ub=np.vstack(rows), b_ub=np.concatenate(rhs), bounds=bounds, method="highs")
    assert res.status == 0
    return float(res.fun)


def test_chain_matrices_are_the_exact_zero_order_hold():
    h = 0.37
    for order in (2, 4):
        a, b = chain_matrices(order, h)
        aug = np.zeros((order + 1, order + 1))
        aug[np.arange(order), np.arange(1, order + 1)] = 1.0  # x' = (x₂, …, u), u constant
        e = expm(aug * h)
        np.testing.assert_allclose(a, e[:order, :order], atol=1e-14)
        np.testing.assert_allclose(b, e[:order, order], atol=1e-14)


def test_prediction_grid():
    g = prediction_grid(DT, 8.0, 0.2)
    assert g.sum() == 160 and g[:4].tolist() == [1, 1, 1, 1] and g[4] > 1
    assert np.all(np.diff(g[4:]) >= 0)  # blocks only grow
    g_fine = prediction_grid(0.01, 8.0, 0.2)
    assert g_fine.sum() == 800 and g_fine[:20].tolist() == [1] * 20
    assert prediction_grid(DT, 0.05, 0.2).tolist() == [1]
    with pytest.raises(ValueError, match="horizon_s"):
        prediction_grid(DT, 0.0)
    with pytest.raises(ValueError, match="dt"):
        prediction_grid(float("nan"))


def test_one_axis_closed_loop_is_near_the_lp_optimum():
    """p'''' = u, |u| ≤ 1 m/s⁴, dt = 0.05 s, 1 m initial error, cost ∫|e| over 20 s: the
    open-loop optimum (HiGHS, every step its own input) is 2.165 m·s with the error sampled after
    each step as the reward samples it (2.215 m·s = the issue's 2.21 with the initial sample
    dt·1 m added); the receding-horizon closed loop comes within 1 % and never below it."""
    steps = 400
    x0 = np.array([1.0, 0.0, 0.0, 0.0])
    optimum = _chain_lp(x0, np.ones(steps, dtype=np.int64), DT, (1.0, 0.0), 1.0)
    assert optimum == pytest.approx(2.165, abs=5e-4)
    assert optimum + DT * 1.0 == pytest.approx(2.21, abs=0.01)
    prog = FollowerProgram(prediction_grid(DT), DT, [1.0] * 4, (1.0, 0.0, 0.0, 0.0))
    solver = prog.new_solver()
    a, b = chain_matrices(4, DT)
    x = np.zeros((4, 3))
    x[:, 0] = x0
    zeros = np.zeros((prog.num_blocks, 3))
    cost, largest = 0.0, 0.0
    for _ in range(steps):
        u, _ = prog.solve(solver, prog.offsets(x, np.zeros(2), zeros, zeros, np.zeros(prog.num_blocks)))
        largest = max(largest, float(np.abs(u).max()))
        x = a @ x + np.outer(b, u[0, :3])
        cost += DT * np.linalg.norm(x[0])
    assert optimum - 1e-6 <= cost <= 1.01 * optimum
    assert largest <= 1.0 + 1e-7  # the limits hold in every plan


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_program_optimum_equals_an_independent_lp_on_one_axis(seed):
    """With no effort weight and one axis moving, the cones reduce to absolute values: the
    program's optimum on its own grid equals the condensed LP's (another formulation, another solver)."""
    rng = np.random.default_rng(seed)
    blocks = prediction_grid(DT, 3.0, 0.2)
    weights = (1.0, rng.uniform(0.05, 0.5))
    limit = rng.uniform(0.5, 2.0)
    prog = FollowerProgram(blocks, DT, [limit] * 3 + [1.0], (weights[0], weights[1], 0.0, 0.0))
    chains = np.zeros((4, 3))
    chains[:, 1] = rng.normal(0.0, [0.5, 0.3, 0.2, 0.1])
    zeros = np.zeros((prog.num_blocks, 3))
    u, objective = prog.solve(
        prog.new_solver(), prog.offsets(chains, np.zeros(2), zeros, zeros, np.zeros(prog.num_blocks))
    )
    expected = _chain_lp(chains[:, 1], blocks, DT, weights, limit)
    assert objective == pytest.approx(expected, rel=1e-5, abs=1e-7)
    assert np.abs(u).max() <= limit * (1 + 1e-7)


def _objective(prog: FollowerProgram, chains, yaw, leader_p, leader_v, leader_yaw, u, weights, limits):
    """The program's cost of inputs ``u`` (M, 4), by stepping the chains at the control rate."""
    a4, b4 = chain_matrices(4, prog.dt)
    a2, b2 = chain_matrices(2, prog.dt)
    x, y, total = np.array(chains, dtype=float), np.array(yaw, dtype=float), 0.0
    for j, n in enumerate(prog.blocks):
        for _ in range(n):
            x = a4 @ x + np.outer(b4, u[j, :3])
            y = a2 @ y + b2 * u[j, 3]
        h = n * prog.dt
        total += h * (
            weights[0] * np.linalg.norm(x[0] - leader_p[j])
            + weights[1] * np.linalg.norm(x[1] - leader_v[j])
            + weights[2] * abs(y[0] - leader_yaw[j])
            + weights[3] * np.sum((u[j] / limits) ** 2)
        )
    return total


@pytest.mark.parametrize("seed", [3])
def test_program_solution_against_scipy_on_random_instances(seed):
    """Three axes, yaw, effort, a moving target: the solver's objective equals the cost of its
    inputs stepped independently, and a general-purpose optimiser (SLSQP from the solver's
    solution perturbed and from zero) finds nothing lower."""
    rng = np.random.default_rng(seed)
    blocks = prediction_grid(DT, 1.0, 0.2)
    m = len(blocks)
    weights = (1.0, 0.1, 0.1, 0.01)
    limits = np.array([1.0, 1.0, 1.0, 1.0])
    prog = FollowerProgram(blocks, DT, limits, weights)
    chains = rng.normal(0.0, 0.3, (4, 3))
    yaw = rng.normal(0.0, 0.3, 2)
    leader_p = rng.normal(0.0, 0.2, (m, 3)).cumsum(axis=0) / m
    leader_v = rng.normal(0.0, 0.05, (m, 3))
    leader_yaw = np.full(m, 0.1)
    u, objective = prog.solve(prog.new_solver(), prog.offsets(chains, yaw, leader_p, leader_v, leader_yaw))
    assert np.all(np.abs(u) <= limits * (1 + 1e-7))
    direct = _objective(prog, chains, yaw, leader_p, leader_v, leader_yaw, u, weights, limits)
    assert objective == pytest.approx(direct, rel=1e-6)

    def cost(flat):
        return _objective(prog, chains, yaw, leader_p, leader_v, leader_yaw, flat.reshape(m, 4), weights, limits)

    bounds = [(-1.0, 1.0)] * (4 * m)
    for start in (np.clip(u.ravel() + rng.normal(0.0, 0.1, 4 * m), -1, 1), np.zeros(4 * m)):
        found = minimize(cost, start, method="SLSQP", bounds=bounds, options={"maxiter": 200, "ftol": 1e-10})
        assert found.fun >= objective - 1e-6 * max(1.0, objective)


def _task(batch: int, **options):
    task = build_task(batch_size=batch, **options)
    for team in range(batch):
        task.reset(1000 + team, teams=[team])
    return task


def test_leader_prediction_is_exact_for_a_moving_leader():
    task = _task(2, leader_reference=Circle(5.0, 60.0))
    policy = MPCPolicy(horizon_s=1.0)
    policy.bind(task)
    for _ in range(3):
        task.step(np.zeros((2, 6, 4)))
    ends = policy.program.block_ends_steps
    p, v, yaw = policy.leader_prediction(ends)
    recorded = {}
    for step in range(1, int(ends[-1]) + 1):
        task.step(np.zeros((2, 6, 4)))
        recorded[step] = np.array(task.team.flat[:, -1])
    flat = np.stack([recorded[int(k)] for k in ends], axis=1)
    np.testing.assert_allclose(p, flat[..., 0:3], atol=1e-8)
    np.testing.assert_allclose(v, flat[..., 3:6], atol=1e-8)
    np.testing.assert_allclose(yaw, flat[..., 12], atol=1e-8)


def test_policy_actions_are_normalised_and_within_limits():
    task = _task(1, snap_limit=2.0, yaw_accel_limit=0.5)
    policy = MPCPolicy(horizon_s=4.0)
    policy.bind(task)
    obs = task.observations().reshape(6, -1)
    actions, _ = policy.predict(obs)
    assert actions.shape == (6, 4) and np.all(np.isfinite(actions))
    assert np.all(np.abs(actions) <= 1.0 + 1e-9)
    assert np.abs(actions).max() > 0.5  # 1 m errors: the plan uses the snap it has
    np.testing.assert_allclose(actions * task.command_limits, policy.commands()[0], atol=1e-12)


def test_policy_errors():
    policy = MPCPolicy(horizon_s=2.0)
    with pytest.raises(RuntimeError, match="bind"):
        policy.predict(np.zeros((6, 100)))
    task = _task(1)
    policy.bind(task)
    with pytest.raises(ValueError, match="shape"):
        policy.predict(task.observations().reshape(-1)[:50])
    with pytest.raises(ValueError, match="snap mode"):
        policy.bind(build_task(action_mode="residual"))
    with pytest.raises(ValueError, match="horizon_s"):
        MPCPolicy(horizon_s=-1.0)
    with pytest.raises(ValueError, match="limits"):
        FollowerProgram([1, 2], DT, [1.0, 1.0, 1.0, 0.0], (1, 0, 0, 0))


def test_mpc_costs_less_than_tuned_on_a_short_episode():
    """The ceiling property on a quick-suite-like episode (the training task, 8 s, two seeds)."""
    scenario = EvalScenario("train", {"max_cycles": 160}, (1000, 1001))
    mpc, _, mpc_options, _ = resolve_policy("mpc")
    tuned, _, tuned_options, _ = resolve_policy("tuned")
    mpc_cost = rollout_scenario(mpc, scenario, mpc_options).total_cost
    tuned_cost = rollout_scenario(tuned, scenario, tuned_options).total_cost
    assert math.isfinite(mpc_cost) and 0 < mpc_cost < 0.9 * tuned_cost


def test_mpc_is_a_ceiling_never_a_baseline():
    assert "mpc" in BUILTIN_POLICIES and "mpc" in CEILING_POLICIES and "mpc" not in ANALYTIC_BASELINES
    with pytest.raises(ValueError, match="snap mode"):
        resolve_policy("mpc", action_mode="gains")
    cache = {"suites": {"quick": {"reference_cost": {"train": 2.0}, "baselines": {}, "best": "tuned"}}}
    ceiling = {"quick": {"reference_cost": {"train": 2.0}, "policies": {"mpc": {"score": 3.0}}}}
    merged = merge_ceiling(cache, ceiling)
    assert merged["suites"] == cache["suites"] and merged["ceiling"]["suites"]["quick"]["policies"]["mpc"]
    fresh = {"suites": {"quick": {"reference_cost": {"train": 2.0}, "baselines": {}, "best": "tuned"}}}
    assert kept_ceiling(merged, fresh)["ceiling"]["suites"] == ceiling  # same reference costs: kept
    moved = {"suites": {"quick": {"reference_cost": {"train": 2.5}, "baselines": {}, "best": "tuned"}}}
    assert "ceiling" not in kept_ceiling(merged, moved)  # other reference costs: dropped


def test_board_shows_the_ceiling_apart_with_its_headroom():
    from training.leaderboard import ceiling_rows, markdown_table

    cache = {
        "suites": {"quick": {"reference_cost": {"train": 2.0}, "baselines": {}, "best": "tuned"}},
        "ceiling": {
            "suites": {
                "quick": {
                    "reference_cost": {"train": 2.0},
                    "policies": {
                        "mpc": {
                            "score": 4.0,
                            "score_per_scenario": {"train": 4.0},
                            "headroom_over_tuned": 1.8,
                            "headroom_over_tuned_per_scenario": {"train": 1.8},
                        }
                    },
                }
            }
        },
    }
    rows = ceiling_rows(cache, ["quick"])
    assert rows["quick"]["scores"] == {"mpc": 4.0} and rows["quick"]["headroom_over_tuned"] == {"mpc": 1.8}
    board = {"suites": ["quick"], "entries": {}, "analytic": {"quick": {"scores": {"tuned": 2.2}}}, "ceiling": rows}
    table = markdown_table(board)
    assert "| `mpc` (ceiling: centralised oracle) | – | – | 4.000 (1.80× tuned) |" in table


def test_references_ceiling_needs_the_analytic_scores(tmp_path, capsys):
    from quadform_env import cli

    missing = tmp_path / "none.json"
    assert cli.main(["references", "--ceiling", "--suites", "quick", "--out", str(missing), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--ceiling adds to the analytic scores" in err[0] and not missing.exists()


def test_replanning_period_flies_the_plan_in_between(monkeypatch):
    """With ``replan_s`` = 4 control steps the oracle solves once per 4 steps, flies the plan's
    inputs in between, and in the nominal world costs within 1 % of re-planning every step."""
    scenario = EvalScenario("train", {"max_cycles": 40}, (1000,))
    original = FollowerProgram.solve
    calls = []

    def counting(self, solver, b):
        calls.append(1)
        return original(self, solver, b)

    monkeypatch.setattr(FollowerProgram, "solve", counting)
    costs, solves = {}, {}
    for replan_s in (None, 4 * DT):
        calls.clear()
        policy = MPCPolicy(4.0, replan_s=replan_s)
        costs[replan_s] = rollout_scenario(policy, scenario, {"action_mode": "snap"}).total_cost
        solves[replan_s] = len(calls)
    assert solves[None] == 40 * 6 and solves[4 * DT] == 10 * 6
    assert costs[4 * DT] == pytest.approx(costs[None], rel=0.01) and costs[4 * DT] != costs[None]
    with pytest.raises(ValueError, match="replan_s"):
        MPCPolicy(replan_s=0.0)


def test_shipped_ceiling_lies_above_every_analytic_baseline_and_is_never_the_best():
    """The committed ``ceiling`` section: one per suite, scored against the same reference costs as
    the analytic rows, above each of them, with its headroom over ``tuned``."""
    from baselines.references import load_analytic_scores

    cache = load_analytic_scores()
    ceiling = cache["ceiling"]["suites"]
    assert set(ceiling) == {"quick", "standard", "robust"}
    for suite, section in ceiling.items():
        entry = cache["suites"][suite]
        assert entry["best"] in ANALYTIC_BASELINES and "mpc" not in entry["baselines"]
        assert section["reference_cost"] == pytest.approx(entry["reference_cost"], rel=1e-9)
        mpc = section["policies"]["mpc"]
        assert mpc["score"] > max(b["score"] for b in entry["baselines"].values())
        tuned = entry["baselines"]["tuned"]
        assert mpc["headroom_over_tuned"] == pytest.approx(mpc["score"] / tuned["score"])
        for scenario, score in mpc["score_per_scenario"].items():
            assert mpc["headroom_over_tuned_per_scenario"][scenario] == pytest.approx(
                score / tuned["score_per_scenario"][scenario]
            )
        assert mpc["config"]["solver"] == "clarabel" and mpc["wall_s"] > 0
