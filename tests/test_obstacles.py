"""The obstacles world (layouts, sensing, termination) and the safety filters around the law."""

import numpy as np
import pytest

from baselines.rollout import record_rollout
from baselines.safety import CBFFilter, PotentialField
from baselines.suites import EvalScenario
from quadform_env.control.cbf import INFEASIBLE, distance_barrier
from quadform_env.sim.obstacles import (
    OBSTACLE_SLOT_SIZE,
    Crossing,
    Cylinder,
    Forest,
    Gate,
    LayoutMixture,
    ObstacleSensing,
    Sphere,
    surface_distance,
)
from quadform_env.sim.team import Termination
from quadform_env.task.config import build_task

LAYOUT_NAMES = ("forest", "gate", "crossing")


def _law_actions(task, obs):
    """The paper's law in snap mode, computed from the observations."""
    from baselines.consensus import ConsensusPolicy

    actions, _ = ConsensusPolicy.for_task(task).predict(obs.reshape(-1, obs.shape[-1]))
    return actions.reshape(task.batch_size, task.num_followers, 4)


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_layouts_keep_clear_of_the_leader_path_and_the_start(name):
    task = build_task(batch_size=24, obstacles=name)
    task.reset(seed=500)
    team, layout = task.team, task.scenario.obstacles
    start = team.state[:, :, :3]
    for b in range(task.batch_size):
        path = team.reference_path(b)
        o = team.obstacles
        active = o.active[b]
        times = 0.25 * np.arange(path.shape[0])
        centers = o.center[b, active][None] + times[:, None, None] * o.velocity[b, active][None]
        to_path = surface_distance(path[:, None], centers, o.radius[b, active][None], o.cylinder[b, active][None])
        assert to_path.min() >= layout.leader_clearance - 1e-12
        to_start = surface_distance(start[b], o.center[b, active], o.radius[b, active], o.cylinder[b, active])
        assert to_start.min() >= layout.start_clearance - 1e-12
        if name == "gate":  # the opening between the two pillars is narrower than the formation (2 m)
            pillars = np.argsort(np.abs(o.center[b, active, 1]))[:2]
            gap = abs(np.diff(o.center[b, active][pillars, 1])[0]) - 2 * layout.pillar_radius
            assert layout.opening[0] <= gap <= layout.opening[1] < 2.0
        if name == "forest":
            c, r = o.center[b, active, :2], o.radius[b, active]
            gaps = np.linalg.norm(c[:, None] - c[None], axis=-1) - r[:, None] - r[None] + np.eye(len(r)) * 1e9
            assert gaps.min() >= layout.gap - 1e-12 and o.cylinder[b, active].all()
    assert task.step_infos()["obstacle_clearance_m"].min() >= layout.start_clearance - 1e-12


def test_obstacles_come_from_the_team_stream_after_every_other_draw():
    batch = build_task(batch_size=3, obstacles="mixed")
    batch.reset(seed=40)
    free = build_task(batch_size=3, leader_reference=batch.scenario.leader.reference)
    free.reset(seed=40)
    assert np.array_equal(batch.team.state, free.team.state)  # the initial state is drawn first, unchanged
    for i in range(3):
        single = build_task(obstacles="mixed")
        single.reset(seed=40 + i)
        for field in ("center", "velocity", "radius", "cylinder", "active"):
            assert np.array_equal(getattr(single.team.obstacles, field)[0], getattr(batch.team.obstacles, field)[i])
    again = build_task(batch_size=3, obstacles="mixed")
    again.reset(seed=41)  # another seed, other obstacles
    assert not np.array_equal(again.team.obstacles.center[0], batch.team.obstacles.center[0])


def test_observation_block_holds_the_k_nearest_sensed_obstacles():
    obstacles = [Cylinder((3.0, 0.5), 0.5), Sphere((2.0, -2.0, 0.0), 0.4, (0.1, 0.2, 0.0)), Cylinder((-5.0, 4.0), 1.0)]
    obstacles += [Sphere((9.0, 9.0, 1.0), 0.3), Cylinder((1.0, 6.0), 0.7)]
    task = build_task(batch_size=2, obstacles=obstacles, obstacle_sensing={"slots": 3, "sensing_range": 4.0})
    obs = task.reset(seed=7)
    for _ in range(20):
        obs = task.step(_law_actions(task, obs)).observations
    layout = task.layout
    assert layout.size == 78 + 3 * OBSTACLE_SLOT_SIZE and len(layout.names()) == layout.size
    assert layout.names()[78:81] == ["obstacle0.mask", "obstacle0.rel.x", "obstacle0.rel.y"]
    time = task.team.time
    for b in range(2):
        for i in range(6):
            p = task.team.state[b, i, :3]
            expected = []
            for item in obstacles:
                center = np.array(item.center + (0.0,) if isinstance(item, Cylinder) else item.center)
                velocity = np.array(getattr(item, "velocity", (0.0, 0.0, 0.0)))
                center = center + velocity * time[b]
                rel = center - p
                cylinder = isinstance(item, Cylinder)
                if cylinder:
                    rel[2] = 0.0
                distance = np.linalg.norm(rel) - item.radius
                if distance <= 4.0:
                    expected.append((distance, [1.0, *rel, *velocity, item.radius, float(cylinder)]))
            expected = [row for _, row in sorted(expected, key=lambda x: x[0])][:3]
            block = layout.obstacles(obs[b, i])
            for k in range(3):
                want = expected[k] if k < len(expected) else [0.0] * OBSTACLE_SLOT_SIZE
                np.testing.assert_allclose(block[k], want, atol=1e-12)
    low, high = _bounds(task)
    assert np.all((obs >= low) & (obs <= high))


def _bounds(task):
    from quadform_env.envs.spaces import observation_bounds

    return observation_bounds(task)


def test_hitting_an_obstacle_ends_the_episode_with_its_reason_and_one_penalty():
    wall = [Cylinder((2.5, 0.0), 1.0)]  # right in front of the follower at (1, 0, 0)
    start = {"initial_state": "paper"}
    task = build_task(obstacles=wall, max_cycles=400, **start)
    task.reset(seed=0)
    push = np.zeros((1, 6, 4))
    push[0, :, 0] = 1.0
    for step in range(400):  # noqa: B007 (the step count is used after the loop)
        result = task.step(push)
        if result.terminated[0]:
            break
    assert result.terminated[0] and task.describe_termination(0) == "obstacle hit"
    assert task.team.quantities.termination[0] & int(Termination.OBSTACLE)
    assert task.step_infos()["obstacle_clearance_m"].min() < 0
    weights = task.reward_weights
    free = build_task(max_cycles=400, **start)
    free.reset(seed=0)
    for _ in range(step + 1):
        expected = free.step(push)
    assert not expected.terminated[0]
    np.testing.assert_allclose(result.rewards, expected.rewards - weights.termination, rtol=1e-9)


def test_the_filter_reads_the_true_barrier_from_observations():
    """h of every sensed obstacle and of every link, computed by the filter from the observation,
    equals the barrier of the true states; its h' matches a central difference of the true h."""
    task = build_task(batch_size=4, obstacles="gate", max_cycles=300)
    cbf = CBFFilter(task=task)
    obs = task.reset(seed=910)
    n, dt = task.num_followers, task.scenario.control_period
    true_h, model = [], []
    for _ in range(300):
        rows = obs.reshape(-1, obs.shape[-1])
        follower = np.arange(rows.shape[0]) % n
        _, slots, _, relative, _ = cbf._geometry(rows, follower)
        # follower 0's link to its first neighbour and to the leader, and its nearest obstacle
        p = task.team.state[:, :, :3]
        nearest = slots[0::n, 0]
        sensed = nearest[:, 0] > 0.5
        planar = np.where(nearest[:, 8:9] > 0.5, [1.0, 1.0, 0.0], 1.0)
        h_obstacle = np.sum((planar * nearest[:, 1:4]) ** 2, axis=1) - nearest[:, 7] ** 2
        true_clearance = task.team.obstacles.distance[:, 0].min(axis=1)
        true_obstacle = (true_clearance + nearest[:, 7]) ** 2 - nearest[:, 7] ** 2
        np.testing.assert_allclose(h_obstacle[sensed], true_obstacle[sensed], rtol=1e-9, atol=1e-9)
        link = distance_barrier(relative[0::n, 1, 0], relative[0::n, 1, 1], relative[0::n, 1, 2], relative[0::n, 1, 3],
                                cbf.separation)  # fmt: skip
        leader = distance_barrier(*(relative[0::n, 0, k] for k in range(4)), cbf.separation)
        neighbour = task.scenario.topology.neighbour_index[0, 0]
        true_link = np.sum((p[:, 0] - p[:, neighbour]) ** 2, axis=-1) - cbf.separation**2
        true_leader = np.sum((p[:, 0] - p[:, -1]) ** 2, axis=-1) - cbf.separation**2
        np.testing.assert_allclose(link.h, true_link, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(leader.h, true_leader, rtol=1e-9, atol=1e-9)
        true_h.append(true_link)
        model.append(link.dh)
        actions, _ = cbf.predict(rows)
        obs = task.step(actions.reshape(4, n, 4)).observations
    true_h, model = np.array(true_h), np.array(model)
    central = (true_h[2:] - true_h[:-2]) / (2 * dt)
    scale = np.abs(model[1:-1]).max()
    assert scale > 0.1  # the links move
    np.testing.assert_allclose(central, model[1:-1], atol=2e-3 * scale)


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_cbf_filter_keeps_every_feasible_episode_safe_where_the_law_is_not(name):
    scenario = EvalScenario(name, {"obstacles": name}, tuple(range(920, 928)))
    cbf = CBFFilter()
    record = record_rollout(cbf, scenario)
    unsafe = record.termination != 0
    assert not np.any(unsafe & (record.infeasible == 0))  # the claim: no collision while the QP is feasible
    for b in np.flatnonzero(record.infeasible == 0):  # and every follower keeps clear of every obstacle
        assert record.clearance[: record.lengths[b], b].min() >= 0.0
    law = record_rollout(_PaperLaw(), scenario)
    assert np.mean(law.termination & int(Termination.OBSTACLE) != 0) >= 0.5  # the unfiltered law crashes
    assert cbf.events["steps"] > 0 and cbf.events["active"] > 0


class _PaperLaw:
    def bind(self, task):
        from baselines.consensus import ConsensusPolicy

        self.policy = ConsensusPolicy.for_task(task)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self.policy.predict(obs, state)


def test_infeasible_steps_are_counted_and_reported():
    scenario = EvalScenario("crossing", {"obstacles": "crossing", "snap_limit": 0.15}, (930, 931, 932, 933))
    cbf = CBFFilter()
    record = record_rollout(cbf, scenario, {"snap_limit": 0.15})
    assert cbf.events["infeasible"] > 0 and record.infeasible.sum() > 0
    assert record.infeasible.sum() <= cbf.events["infeasible"]
    assert set(np.unique(cbf.last_status)) <= {0, 1, INFEASIBLE}


def test_potential_field_pushes_away_only_within_its_influence():
    task = build_task(obstacles=[Sphere((3.0, 0.0, 0.0), 0.5)], initial_state="paper")
    obs = task.reset(seed=0)
    apf = PotentialField(task=task, gain=1.0, influence=2.0)
    rows = obs.reshape(-1, obs.shape[-1])
    nominal = np.zeros((6, 4))
    pushed = apf.commands(rows, np.arange(6), nominal)
    p = task.team.state[0, :6, :3]
    distance = np.linalg.norm(p - [3.0, 0.0, 0.0], axis=1) - 0.5
    near = distance < 2.0
    assert near.any() and (~near).any()
    away = p - [3.0, 0.0, 0.0]
    assert np.all(np.sum(pushed[near, :3] * away[near], axis=1) > 0)
    np.testing.assert_array_equal(pushed[~near], 0.0)  # beyond the influence (and apart from its links): nothing


def test_options_and_filters_reject_bad_input_by_name():
    with pytest.raises(ValueError, match="unknown obstacle layout 'woods'"):
        build_task(obstacles="woods")
    with pytest.raises(ValueError, match="obstacle_sensing applies only with obstacles"):
        build_task(obstacle_sensing={"slots": 2})
    with pytest.raises(TypeError, match="unknown obstacle_sensing field"):
        build_task(obstacles="gate", obstacle_sensing={"range": 2})
    with pytest.raises(ValueError, match=r"Sphere\.radius"):
        Sphere((0, 0, 0), -1.0)
    with pytest.raises(ValueError, match="needs a leader path"):
        build_task(obstacles=Gate(), leader_reference="hover").reset(seed=0)
    with pytest.raises(ValueError, match=r"ObstacleSensing\.slots"):
        ObstacleSensing(slots=0)
    with pytest.raises(ValueError, match="needs a world with obstacles"):
        CBFFilter(task=build_task())
    with pytest.raises(ValueError, match="returns snap actions, the task is in 'residual' mode"):
        CBFFilter(task=build_task(obstacles="gate", action_mode="residual"))
    with pytest.raises(ValueError, match="snap or residual mode"):
        CBFFilter(policy=_PaperLaw(), nominal_mode="gains")
    with pytest.raises(RuntimeError, match="bind CBFFilter"):
        CBFFilter().predict(np.zeros((6, 114)))
    with pytest.raises(ValueError, match="whole teams of 6"):
        CBFFilter(task=build_task(obstacles="gate")).predict(np.zeros((5, 114)))
    assert isinstance(build_task(obstacles="mixed").scenario.obstacles, LayoutMixture)
    assert Forest().max_count == 8 and Crossing().max_count == 1


def test_compiled_obstacle_passes_match_their_numpy_twins():
    task = build_task(batch_size=12, obstacles="mixed")
    task.reset(seed=70)
    rng = np.random.default_rng(0)
    for _ in range(60):
        task.step(rng.uniform(-1, 1, (12, 6, 4)))
    o, a = task.team.obstacles, task.team.arrays
    positions = a.state[:, :, :3]
    distance, clearance = o.distance.copy(), o.clearance.copy()
    inside = o.update_numpy(positions, a.time)
    assert np.array_equal(np.isinf(distance), np.isinf(o.distance))
    np.testing.assert_allclose(distance[np.isfinite(distance)], o.distance[np.isfinite(distance)], atol=1e-12)
    np.testing.assert_allclose(clearance, o.clearance, atol=1e-12)
    assert np.array_equal(inside, o.update(positions, a.time))
    np.testing.assert_allclose(o.block(positions[:, :6], a.time), o.block_numpy(positions[:, :6], a.time), atol=1e-12)


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_compiled_filter_rows_match_the_barrier_rows(name):
    task = build_task(batch_size=8, obstacles=name)
    cbf = CBFFilter(task=task)
    obs = task.reset(seed=80)
    for _ in range(330):  # the team among the obstacles, rows active
        actions, _ = cbf.predict(obs.reshape(-1, obs.shape[-1]))
        obs = task.step(actions.reshape(8, 6, 4)).observations
    rows = obs.reshape(-1, obs.shape[-1])
    follower = np.arange(rows.shape[0]) % 6
    G, b, mask = cbf.constraints(rows, follower)
    G_ref, b_ref, mask_ref = cbf.constraints_numpy(rows, follower)
    assert np.array_equal(mask, mask_ref) and mask[:, :4].any()
    np.testing.assert_allclose(G[mask], G_ref[mask], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b[mask], b_ref[mask], rtol=1e-10, atol=1e-10)


def test_renderer_draws_the_obstacles():
    pytest.importorskip("pygame")
    from quadform_env.envs import FormationParallelEnv

    frames = {}
    for name, options in (("free", {}), ("gate", {"obstacles": "gate"})):
        env = FormationParallelEnv(render_mode="rgb_array", **options)
        env.reset(seed=4100)
        for _ in range(150):  # 7.5 s: the gate is ahead, in view
            env.step({agent: np.zeros(4, np.float32) for agent in env.agents})
        frames[name] = env.render()
        env.close()
    from quadform_env.envs.render import BACKGROUND, OBSTACLE_COLOUR

    alpha = OBSTACLE_COLOUR[3] / 255
    fill = alpha * np.array(OBSTACLE_COLOUR[:3]) + (1 - alpha) * np.array(BACKGROUND)  # over the background
    shares = {name: np.mean(np.abs(frame - fill).sum(axis=-1) < 12) for name, frame in frames.items()}
    assert shares["gate"] > 0.02 and shares["free"] < 0.002, shares


def test_policies_trained_in_free_space_keep_their_layout_among_obstacles():
    from baselines.loading import filtered, resolve_policy

    assert build_task(obstacles="gate", obstacle_block=False).layout.size == 78
    assert build_task(obstacles="gate").layout.size == 114
    with pytest.raises(ValueError, match="obstacle_block=True applies only with obstacles"):
        build_task(obstacle_block=True)
    with pytest.raises(TypeError, match="obstacle_block must be True, False or None"):
        build_task(obstacles="gate", obstacle_block="no")
    run = "training/results/ppo_episodic_linear_s0"  # trained in free space (a committed run)
    policy, name, options, team = resolve_policy(run)
    assert options["obstacle_block"] is False
    wrapper, name, options, team = filtered("cbf", policy, name, options, team)
    assert name == f"cbf({run})" and options["action_mode"] == "snap" and options["obstacle_block"] is None
    assert wrapper.nominal_sees_obstacles is False
    scenario = EvalScenario("gate", {"obstacles": "gate", "max_cycles": 40}, (4100, 4101))
    record = record_rollout(wrapper, scenario, options)  # the filter senses, the learned law sees its 78 entries
    assert record.infeasible is not None and record.clearance.min() > 0
    with pytest.raises(ValueError, match="already is a filtered law"):
        filtered("cbf", *resolve_policy("cbf"))
    with pytest.raises(ValueError, match="unknown safety filter 'qp'"):
        filtered("qp", *resolve_policy("feedforward"))


def _psi(cbf, rows):
    """ψ_0 … ψ_3 (4, K, K_o) of every follower and obstacle slot (with the filter's rates and
    inflated radii; equal rates λ: ψ_k = Σ_i C(k, i) λ^(k−i) h^(i)) and the sensed mask (K, K_o)."""
    own, slots, _, _, _ = cbf._geometry(rows, np.arange(rows.shape[0]) % cbf.num_followers)
    sensed = slots[..., 0] > 0.5
    axes = np.where(slots[..., 8:9] > 0.5, [1.0, 1.0, 0.0], 1.0)
    e = -slots[..., 1:4]
    de = own[:, None, 1] - slots[..., 4:7]
    d2e, d3e = (np.broadcast_to(own[:, None, k], e.shape) for k in (2, 3))
    barrier = distance_barrier(axes * e, axes * de, axes * d2e, axes * d3e, slots[..., 7] + cbf.margin + ~sensed)
    lam, h = cbf.rates[0], (barrier.h, barrier.dh, barrier.d2h, barrier.d3h)
    binomial = ((1,), (1, 1), (1, 2, 1), (1, 3, 3, 1))
    psi = [sum(c * lam ** (k - i) * h[i] for i, c in enumerate(binomial[k])) for k in range(4)]
    return np.array(psi), sensed


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_the_barrier_states_stay_in_the_safe_set_while_the_qp_is_feasible(name):
    """Forward invariance, measured: ψ_0 … ψ_3 ≥ 0 for every follower and sensed obstacle at
    every step of a filtered episode, up to the first step with an infeasible QP (and up to the
    sampling of r over dt: a tolerance of 1e-3 of each ψ's scale)."""
    task = build_task(batch_size=6, obstacles=name)
    cbf = CBFFilter(task=task)
    obs = task.reset(seed=940)
    feasible = np.ones(6, dtype=bool)
    worst, checked = np.zeros(4), 0
    for _ in range(task.max_cycles):
        rows = obs.reshape(-1, obs.shape[-1])
        psi, sensed = _psi(cbf, rows)
        keep = sensed & np.repeat(feasible, 6)[:, None]
        scale = np.abs(psi[:, keep]).max(axis=1) if keep.any() else np.ones(4)
        if keep.any():
            worst = np.minimum(worst, psi[:, keep].min(axis=1) / np.maximum(scale, 1.0))
            checked += int(keep.sum())
        actions, _ = cbf.predict(rows)
        feasible &= ~np.any(cbf.last_status.reshape(6, 6) == INFEASIBLE, axis=1)
        result = task.step(actions.reshape(6, 6, 4))
        obs = result.observations
        if (result.terminated | result.truncated).all():
            break
    assert checked > 100
    assert np.all(worst >= -1e-3), worst


def test_held_decisions_report_the_clearance_of_the_control_step_a_team_ended_at():
    task = build_task(batch_size=2, obstacles=[Cylinder((2.5, 0.0), 1.0)], initial_state="paper", action_period=7)
    task.reset(seed=0)
    push = np.zeros((2, 6, 4))
    push[0, :, 0] = 1.0  # team 0 flies into the pillar, team 1 hovers on
    for _ in range(100):
        result = task.step(push)
        if result.terminated[0]:
            break
    assert result.terminated[0] and not result.terminated[1]
    state = task.team.state[0, :6, :3]  # put back as after the control step the team ended at
    o = task.team.obstacles
    expected = surface_distance(state, o.center[0, :1], o.radius[0, :1], o.cylinder[0, :1])[:, 0]
    np.testing.assert_allclose(task.step_infos()["obstacle_clearance_m"][0], expected, atol=1e-12)
    assert expected.min() < 0


def test_episode_metrics_among_obstacles_count_completion_reforming_and_infeasible_steps():
    from baselines.rollout import REFORM_THRESHOLD_M, ScenarioResult, episode_metrics

    times = np.arange(1, 5) * 0.05
    zeros = np.zeros((4, 2))

    def metrics(final_error, termination, infeasible):
        slot = np.full((4, 2), 0.1)
        slot[-1, 0] = final_error
        clearance = np.array([1.0, 0.4, 0.2 if not termination else -0.01, 0.3])
        return episode_metrics(times, slot, zeros, zeros, zeros, termination, clearance, infeasible)

    done = metrics(0.1, 0, 3)
    left_behind = metrics(REFORM_THRESHOLD_M + 0.1, 0, 0)
    hit = metrics(0.1, int(Termination.OBSTACLE), 5)
    assert done["completed"] and done["reformed"] and done["min_clearance_m"] == 0.2
    assert left_behind["completed"] and not left_behind["reformed"]
    assert hit["obstacle_hit"] and not hit["completed"] and hit["min_clearance_m"] == -0.01
    summary = ScenarioResult("gate", [done, left_behind, hit]).summary()
    assert summary["obstacle_hits"] == 1 and summary["unsafe_fraction"] == pytest.approx(1 / 3)
    assert summary["reformed_fraction"] == pytest.approx(1 / 3) and summary["infeasible_steps"] == 8
    assert summary["unsafe_while_feasible"] == 0 and summary["min_clearance_m"] == -0.01
    blind = episode_metrics(times, zeros + 0.1, zeros, zeros, zeros, int(Termination.OBSTACLE), np.zeros(4), 0)
    assert ScenarioResult("gate", [blind]).summary()["unsafe_while_feasible"] == 1


@pytest.mark.parametrize("nominal", ["integral", "tuned"])
def test_built_in_laws_fly_through_the_filter_seeing_the_obstacle_block(nominal):
    from baselines.loading import filtered, resolve_policy

    wrapper, name, options, _ = filtered("cbf", *resolve_policy(nominal))
    assert wrapper.nominal_sees_obstacles and name == f"cbf({nominal})"
    record = record_rollout(wrapper, EvalScenario("gate", {"obstacles": "gate", "max_cycles": 30}, (4100,)), options)
    assert record.lengths[0] == 30 and record.infeasible is not None
