"""The robust world: every effect agrees between the engines, does what its docstring says, and
the theory's steady offsets and critical delays hold in simulation."""

import numpy as np
import pytest

from quadform_env._numba import AVAILABLE
from quadform_env.control.certificate import critical_delays, delay_margin, stability_certificate
from quadform_env.control.graph import Topology
from quadform_env.disturbances import (
    ConstantForce,
    LinkDelay,
    LinkOutage,
    ModelMismatch,
    PacketLoss,
    Range,
    Rotors,
    SensorNoise,
    SwitchingTopology,
    Wind,
    steady_slot_error,
)
from quadform_env.disturbances.forces import dryden_scales
from quadform_env.physics import layout
from quadform_env.physics.actuators import mixer, rotor_commands, rotor_outputs
from quadform_env.sim.observation import OWN_FLAT
from quadform_env.sim.simulation import simulate_consensus
from quadform_env.sim.team import Team
from quadform_env.task.config import build_scenario
from quadform_env.task.task import FormationTask

needs_numba = pytest.mark.skipif(not AVAILABLE, reason="numba is not installed")

#: Every effect type at once, some on the leader too, at severities that keep the team flying.
EVERYTHING = (
    ConstantForce(force=Range((-0.05, -0.05, -0.05), (0.05, 0.05, 0.05)), leader=True),
    Wind(mean=(0.3, -0.2, 0.0), wind_at_20ft=1.5, drag=0.15, impulse_probability=0.05, impulse_force=0.3),
    ModelMismatch(mass_scale=(0.998, 1.002), inertia_scale=(0.8, 1.2), payload=0.002),
    Rotors(thrust_to_weight=(1.5, 1.9), time_constant=(0.02, 0.05), leader=True),
    SensorNoise(position=0.01, velocity=0.01, acceleration=0.02, jerk=0.05, yaw=0.005, yaw_rate=0.005),
    LinkDelay(steps=(0, 3)),
    PacketLoss(probability=0.2, mean_burst=2.0),
    SwitchingTopology(drop_probability=0.05, return_probability=0.3),
)


def both_engines(scenario, batch, steps, seed=0, mode="residual"):
    tasks = [FormationTask(scenario, batch, action_mode=mode, backend=b) for b in ("numba", "numpy")]
    first = [task.reset(seed) for task in tasks]
    np.testing.assert_allclose(first[0], first[1], rtol=1e-12, atol=1e-12)
    rng = np.random.default_rng(seed + 1)
    for _ in range(steps):
        actions = rng.uniform(-0.4, 0.4, (batch, scenario.num_followers, 4))
        yield tasks, [task.step(actions) for task in tasks]


def assert_worlds_agree(a, b):
    for field in ("force", "mass", "inertia", "rotor_thrust", "measured", "link_message", "link_age", "link_up"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=1e-11, atol=1e-11, err_msg=field)
    np.testing.assert_array_equal(a.leader_reachable, b.leader_reachable)


@needs_numba
@pytest.mark.parametrize("batch", [3, 100])  # 100 teams of 7: the threaded fused step
def test_every_effect_agrees_between_engines(batch):
    scenario = build_scenario("train", leader_reference="circle", disturbances=EVERYTHING)
    for (fused, reference), (a, b) in both_engines(scenario, batch, 40 if batch < 10 else 12):
        np.testing.assert_allclose(a.observations, b.observations, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(a.rewards, b.rewards, rtol=1e-10, atol=1e-10)
        np.testing.assert_array_equal(a.terminated, b.terminated)
        np.testing.assert_allclose(fused.team.state, reference.team.state, rtol=1e-10, atol=1e-10)
        assert_worlds_agree(fused.team.effects.world, reference.team.effects.world)
    world = fused.team.effects.world
    assert np.abs(world.force).max() > 0.01 and world.rotor_on.any() and (world.link_delay > 0).any()
    assert not world.link_received.all() and np.abs(world.noise).max() > 0.0


# ------------------------------------------------------------------------- steady offsets
def settled_slot_errors(scenario, seconds=160.0, variant="feedforward"):
    trajectory = simulate_consensus(scenario.replace(horizon=seconds), variant)
    assert trajectory.completed, trajectory.status
    positions = trajectory.states[-1, :, layout.POSITION]
    return positions[:-1] - positions[-1] - scenario.formation.offsets


@pytest.mark.parametrize("variant", ["feedforward", "joint"])
def test_steady_offset_under_a_constant_force_matches_the_formula(variant):
    forces = np.array(
        [[0.05, 0.0, 0.0], [0.0, -0.04, 0.0], [0.0, 0.0, 0.03], [0.02, 0.02, -0.02], [0, 0, 0], [-0.03, 0, 0]]
    )
    scenario = build_scenario("train", disturbances=[ConstantForce(force=forces)])
    errors = settled_slot_errors(scenario, variant=variant)
    predicted = steady_slot_error(forces, gains=scenario.gains, params=scenario.params)
    assert np.abs(predicted).max() > 0.5  # 0.05 N leaves 0.78 m: the law has no integral action
    np.testing.assert_allclose(errors, predicted, rtol=0.01, atol=0.01 * np.abs(predicted).max())


def test_steady_offset_under_a_mass_mismatch_matches_the_formula():
    ratios = np.array([1.002, 0.999, 1.0, 1.001, 0.998, 1.0005])
    payload = np.array([0.0, 0.0, 0.0015, 0.0, 0.0, 0.0])  # + 0.1 % of the mass on follower 2
    scenario = build_scenario("train", disturbances=[ModelMismatch(mass_scale=ratios, payload=payload)])
    errors = settled_slot_errors(scenario)
    effective = ratios + payload / scenario.params.mass
    predicted = steady_slot_error(np.zeros((6, 3)), effective, scenario.gains, scenario.params)
    np.testing.assert_allclose(errors, predicted, rtol=0.01, atol=0.01 * np.abs(predicted).max())
    assert predicted[0, 2] == pytest.approx(0.002 * 9.81 * 2.1875 / 0.0938)  # 0.46 m down


# ------------------------------------------------------------------------ delay certificate
def test_delay_certificate_reduces_to_the_undelayed_one():
    topology = Topology.paper()
    for variant in ("feedforward", "printed"):
        plain = stability_certificate(topology, variant=variant, dt=0.02)
        delayed = stability_certificate(topology, variant=variant, dt=0.02, delay_steps=0)
        assert plain.position.max_real_part == delayed.position.max_real_part
    with pytest.raises(ValueError, match="joint"):
        stability_certificate(topology, variant="joint", delay_steps=2)
    with pytest.raises(ValueError, match="delay_steps"):
        stability_certificate(topology, delay_steps=-1)


def test_the_reference_law_on_the_paper_ring_is_stable_at_every_delay():
    """Its small-gain margin is below 1 (so no delay can destabilise it), and the certificate
    agrees at long delays, with a convergence rate that slows as the data age."""
    topology = Topology.paper()
    for dt in (0.01, 0.05):
        assert delay_margin(topology, dt=dt) < 1.0
        assert delay_margin(topology, dt=dt, channel="yaw") < 1.0
    rates = [stability_certificate(topology, dt=0.05, delay_steps=k).position.max_real_part for k in (0, 4, 12)]
    assert rates[0] < rates[1] < rates[2] < 0.0


def test_critical_delays_of_the_printed_law_on_the_paper_ring_show_in_simulation():
    """Eq. (9) as printed is unstable on the ring without delay, stable for data 2 … 26 steps
    old and unstable again from 27 steps (at the training task's 0.05 s). Simulated both sides
    of 27, the error decays and grows at the certificate's rates."""
    topology = Topology.paper()
    changes = critical_delays(topology, variant="printed", yaw_variant="feedforward", dt=0.05, max_steps=28)
    assert changes == [(0, False), (2, True), (27, False)]
    base = build_scenario("train")
    rates = {}
    for k in (24, 30):
        scenario = base.replace(disturbances=(LinkDelay(steps=k),), horizon=300.0)
        trajectory = simulate_consensus(scenario, "printed", yaw_variant="feedforward")
        assert trajectory.completed
        error = np.linalg.norm(
            trajectory.states[:, :-1, layout.POSITION]
            - trajectory.states[:, -1:, layout.POSITION]
            - scenario.formation.offsets,
            axis=-1,
        ).max(axis=1)
        window = trajectory.times > 150.0
        late = error[window]
        envelope = np.maximum.accumulate(late[::-1])[::-1] if k < 27 else np.maximum.accumulate(late)
        rates[k] = np.polyfit(trajectory.times[window], np.log(envelope), 1)[0]
        predicted = stability_certificate(
            topology, variant="printed", yaw_variant="feedforward", dt=0.05, delay_steps=k
        )
        assert rates[k] == pytest.approx(predicted.position.max_real_part, rel=0.25)
    assert rates[24] < 0.0 < rates[30]


# ------------------------------------------------------------------------- single effects
def test_dryden_gusts_have_the_specified_variance_and_correlation():
    wind = Wind(mean=(2.0, 0.0, 0.0), wind_at_20ft=6.0, altitude=20.0, drag=0.0)
    scenario = build_scenario("train")
    batch, steps = 400, 600
    data = wind.bind(scenario, batch)
    rng = np.random.default_rng(0)
    teams = np.arange(batch)
    wind.reset(data, rng, teams, None, None, scenario)
    data.active[:] = True

    class World:  # the stage adds forces and draws from the teams' streams
        force = np.zeros((batch, 7, 3))
        stream_seed = np.arange(batch, dtype=np.uint64)
        stream_episode = np.zeros(batch, dtype=np.int64)

    class Arrays:
        state = np.zeros((batch, 7, 14))
        steps = np.zeros(batch, dtype=np.int64)

    gusts = np.empty((steps, batch, 3))
    for t in range(steps):
        Arrays.steps[:] = t + 1
        wind.numpy_stage(data, World, Arrays, None)
        gusts[t] = data.gust
    lengths, sigma = dryden_scales(20.0, 6.0)
    np.testing.assert_allclose(gusts.std(axis=(0, 1)), sigma, rtol=0.08)
    dt, lag = scenario.control_period, 10
    u = gusts[:, :, 0]
    correlation = np.mean(u[lag:] * u[:-lag]) / np.mean(u * u)
    assert correlation == pytest.approx(np.exp(-2.0 * lag * dt / lengths[0]), abs=0.03)


@pytest.mark.parametrize(
    "effect",
    [
        Wind(impulse_probability=0.3, impulse_force=2.0),
        SensorNoise(),
        PacketLoss(0.2),
        PacketLoss(0.3, 4.0),
        SwitchingTopology(drop_probability=0.2, return_probability=0.3, schedule=(LinkOutage(0.2, 0.4, 0, "leader"),)),
    ],
    ids=["wind", "noise", "loss", "bursts", "switching"],
)
def test_an_effect_draws_for_the_teams_it_acts_on_only(effect):
    """The step's stages of a batch whose teams the effect acts on in part (as in a mixture)
    give its active teams what a batch of just those teams with the same streams gives, compiled
    and numpy, and leave the other teams' data alone. Would fail if a stage drew from a
    batch-wide stream, or put an active team's draws at another team's place."""
    scenario = build_scenario("train", disturbances=[effect])
    active = np.array([True, False, True, True, False])
    count = np.count_nonzero(active)
    seeds, episodes = np.array([11, 5, 12, 13, 6]), np.array([2, 0, 0, 1, 4])
    results = {}
    for backend in ("numba", "numpy") if AVAILABLE else ("numpy",):
        for name, mask in (("some", active), ("only", np.ones(count, bool))):
            team = Team(scenario, mask.size, backend=backend)
            picked = seeds[active] if name == "only" else seeds
            team.reset(picked.tolist())
            team.streams.episodes[:] = episodes[active] if name == "only" else episodes
            data = team.bound.data[0]
            data.active[:] = mask
            idle = {f: getattr(data, f)[~mask].copy() for f in data._fields if getattr(data, f).shape[:1] == mask.shape}
            trace = []
            for _ in range(6):
                team.step(np.full((mask.size, team.num_followers, 4), 0.1))
                trace.append(team.state[mask].copy())
                for field, value in idle.items():
                    np.testing.assert_array_equal(getattr(data, field)[~mask], value, err_msg=field)
            results[backend, name] = np.stack(trace)
        np.testing.assert_array_equal(results[backend, "some"], results[backend, "only"])
    if AVAILABLE:
        np.testing.assert_allclose(results["numba", "some"], results["numpy", "some"], rtol=0, atol=1e-9)


def test_packet_loss_has_the_specified_rate_and_bursts():
    for probability, burst, expected in ((0.2, None, 1.0 / 0.8), (0.3, 4.0, 4.0)):
        loss = PacketLoss(probability, burst)
        data = loss.bind(build_scenario("train"), 200)
        data.active[:] = True  # as a team's reset marks the teams an effect acts on
        loss.reset(data, np.random.default_rng(1), np.arange(200), None, None, None)

        class World:
            stream_seed = np.arange(200, dtype=np.uint64)
            stream_episode = np.zeros(200, dtype=np.int64)
            active = np.ones(200, dtype=bool)
            fresh = np.zeros(200, dtype=bool)
            link_received = np.ones(data.lost.shape, dtype=bool)

        class Arrays:
            steps = np.zeros(200, dtype=np.int64)

        lost = np.empty((2000,) + data.lost.shape, dtype=bool)
        for t in range(lost.shape[0]):
            Arrays.steps[:] = t + 1
            loss.numpy_stage(data, World, Arrays, None)
            lost[t] = data.lost
        assert lost.mean() == pytest.approx(probability, abs=0.01)
        starts = lost[1:] & ~lost[:-1]
        assert lost.sum() / starts.sum() == pytest.approx(expected, rel=0.05)


def test_delayed_lossy_links_deliver_old_data_with_its_age():
    """A neighbour block holds the source's broadcast from `age` steps ago: with a 3-step delay
    and losses, every live block equals a past measurement of its source, age ≥ 3."""
    scenario = build_scenario("train", disturbances=[LinkDelay(steps=3), PacketLoss(0.4, 2.0)])
    task = FormationTask(scenario, 2, backend="numba" if AVAILABLE else "numpy")
    obs = task.reset(0)
    layout_ = task.layout
    history = [task.team.flat.copy()]
    rng = np.random.default_rng(1)
    seen_hold = False
    for step in range(1, 30):
        obs = task.step(rng.uniform(-0.2, 0.2, (2, 6, 4))).observations
        history.append(task.team.flat.copy())
        ages = np.round(layout_.ages(obs) / scenario.control_period).astype(int)
        links = layout_.links(obs)
        index = scenario.topology.neighbour_index
        for b in range(2):
            for i in range(6):
                for slot in range(1, layout_.num_links):
                    if links[b, i, slot, 0] == 0:
                        continue
                    age = ages[b, i, slot]
                    assert age >= min(3, step)
                    source = history[max(step - age, 0)][b, index[i, slot - 1]]
                    own = history[step][b, i]
                    expected = source - own
                    expected[:3] -= scenario.formation.offsets[index[i, slot - 1]] - scenario.formation.offsets[i]
                    np.testing.assert_allclose(links[b, i, slot, 2:16], expected, atol=1e-12)
                    seen_hold |= age > 3
    assert seen_hold


def test_switching_links_and_the_lemma_1_report():
    """With both leader links down on schedule, no follower hears the leader: Lemma 1 fails
    exactly during the outage, and the leader blocks are empty."""
    outages = (LinkOutage(1.0, 2.0, 0, "leader"), LinkOutage(1.0, 2.0, 3, "leader"))
    scenario = build_scenario("train", disturbances=[SwitchingTopology(0.0, 0.0, schedule=outages)])
    task = FormationTask(scenario, 2)
    task.reset(0)
    for step in range(1, 60):
        result = task.step(np.zeros((2, 6, 4)))
        time = step * scenario.control_period
        down = 1.0 <= time < 2.0 - 1e-9
        infos = task.step_infos()
        assert bool(infos["leader_reachable"][0]) is (not down), time
        leader_masks = task.layout.links(result.observations)[:, [0, 3], 0, 0]
        assert np.all(leader_masks == (0.0 if down else 1.0))
    with pytest.raises(ValueError, match="no link 0 – 2"):
        FormationTask(build_scenario("train", disturbances=[SwitchingTopology(schedule=(LinkOutage(0, 1, 0, 2),))]))


def test_sensor_noise_has_its_sigma_and_the_plant_stays_true():
    sigma = dict(position=0.1, velocity=0.05, acceleration=0.2, jerk=0.3, yaw=0.02, yaw_rate=0.04)
    scenario = build_scenario("train", disturbances=[SensorNoise(**sigma)])
    task = FormationTask(scenario, 50)
    task.reset(0)
    errors = []
    for _ in range(20):
        obs = task.step(np.zeros((50, 6, 4))).observations
        errors.append(obs[..., OWN_FLAT] - task.team.flat[:, :-1])
    std = np.concatenate(errors).reshape(-1, 14).std(axis=0)
    expected = np.repeat([sigma["position"], sigma["velocity"], sigma["acceleration"], sigma["jerk"]], 3)
    np.testing.assert_allclose(std, np.concatenate([expected, [sigma["yaw"], sigma["yaw_rate"]]]), rtol=0.05)


def test_rotor_mixer_inverse_and_saturation():
    rng = np.random.default_rng(0)
    wrench = rng.normal(size=(20, 4)) + [15.0, 0, 0, 0]
    arm, yaw = np.full(20, 0.25), np.full(20, 0.016)
    np.testing.assert_allclose(mixer(arm, yaw) @ rotor_commands(wrench, arm, yaw)[..., None], wrench[..., None])
    wide, on, no_lag = np.full(20, 1e9), np.ones(20, bool), np.zeros(20)
    realised, rates = rotor_outputs(wrench, np.zeros((20, 4)), on, arm, yaw, -wide, wide, no_lag, 1.0)
    np.testing.assert_allclose(realised, wrench, atol=1e-12)
    assert not rates.any()
    # a roll torque that saturates one rotor loses thrust: the realised wrench is M clip(f)
    strong, arm, yaw = np.array([[15.0, 1.0, 0.0, 0.0]]), arm[:1], yaw[:1]
    realised, _ = rotor_outputs(
        strong, np.zeros((1, 4)), on[:1], arm, yaw, np.zeros(1), np.full(1, 4.0), no_lag[:1], 1.0
    )
    assert realised[0, 0] < 15.0 and realised[0, 1] < 1.0
    clipped = np.clip(rotor_commands(strong, arm, yaw), 0.0, 4.0)
    np.testing.assert_allclose(realised[0], mixer(arm, yaw)[0] @ clipped[0])


def test_motor_lag_delays_the_thrust_and_saturation_caps_it():
    climb = np.tile([0.0, 0.0, -1.0, 0.0], (1, 6, 1))  # snap up (z points down)
    lagged = build_scenario("train", disturbances=[Rotors(thrust_to_weight=2.0, time_constant=0.1)])
    task = FormationTask(lagged, 1)
    task.reset(0)
    world = task.team.effects.world
    start = world.rotor_thrust.copy()
    np.testing.assert_allclose(start[0, :6], task.team.state[0, :6, layout.THRUST, None] / 4.0 * np.ones(4))
    for _ in range(4):
        task.step(climb)
    delivered = world.rotor_thrust[0, :6].sum(axis=1)
    asked = task.team.state[0, :6, layout.THRUST]
    assert np.all(delivered > start[0, :6].sum(axis=1)) and np.all(delivered < asked)  # lagging behind
    weak = build_scenario("train", disturbances=[Rotors(thrust_to_weight=1.1, time_constant=0.02)])
    task = FormationTask(weak, 1)
    task.reset(0)
    for _ in range(40):
        task.step(climb)
    world = task.team.effects.world
    np.testing.assert_allclose(world.rotor_thrust[0, :6], world.rotor_max[0, :6, None] * np.ones(4), rtol=1e-6)
    assert np.all(task.team.state[0, :6, layout.THRUST] > 4.0 * world.rotor_max[0, :6])  # asks for more


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: SensorNoise(position=-0.1), "SensorNoise.position"),
        (lambda: PacketLoss(probability=1.5), "PacketLoss.probability"),
        (lambda: PacketLoss(probability=0.6, mean_burst=1.0), "good → bad"),
        (lambda: PacketLoss(probability=0.2, mean_burst=0.5), "PacketLoss.mean_burst"),
        (lambda: LinkDelay(steps=-1), "LinkDelay.steps"),
        (lambda: LinkDelay(steps=1.5), "LinkDelay.steps"),
        (lambda: Rotors(thrust_to_weight=1.0), "Rotors.thrust_to_weight"),
        (lambda: Rotors(efficiency=0.0), "Rotors.efficiency"),
        (lambda: FormationTask(build_scenario("train", disturbances=[Rotors(time_constant=0.005)])), "substep"),
        (lambda: ModelMismatch(mass_scale=0.0), "ModelMismatch.mass_scale"),
        (lambda: ModelMismatch(mass_scale=(1.2, 1.1)), "low <= high"),
        (lambda: Wind(impulse_probability=2.0), "Wind.impulse_probability"),
        (lambda: Wind(mean=(1.0, float("nan"), 0.0)), "Wind.mean"),
        (lambda: ConstantForce(force=(1.0, 2.0)), "ConstantForce.force"),
        (lambda: SwitchingTopology(drop_probability=0.1, return_probability=0.0), "return"),
    ],
)
def test_bad_parameters_name_the_field(make, field):
    with pytest.raises((ValueError, TypeError), match=field):
        make()


def test_per_follower_values_must_match_the_team():
    with pytest.raises(ValueError, match="one per follower"):
        FormationTask(build_scenario("train", disturbances=[ConstantForce(force=np.zeros((5, 3)))]))
    with pytest.raises(ValueError, match="one per follower and the leader"):
        FormationTask(build_scenario("train", disturbances=[ModelMismatch(mass_scale=[1.0] * 6, leader=True)]))
    with pytest.raises(ValueError, match="unknown disturbance preset"):
        build_scenario("train", disturbances="hurricane")


def test_a_follower_without_links_brakes_its_own_motion():
    """K_i = 0 (every link down): the law holds the follower's place instead of dividing by zero."""
    from quadform_env.control.consensus import consensus_command
    from quadform_env.control.gains import FollowerGains
    from quadform_env.sim.observation import ObservationLayout

    layout = ObservationLayout(2)
    obs = np.zeros(layout.size)
    obs[:14] = np.arange(1.0, 15.0)  # own flat vector, every link block empty
    view, _ = layout.unpack(obs)
    gains = FollowerGains()
    r = consensus_command(view, gains, "feedforward")
    alpha = np.asarray(gains.position)
    S = obs[:12].reshape(4, 3)
    np.testing.assert_allclose(r[:3], -(alpha[1] * S[1] + alpha[2] * S[2] + alpha[3] * S[3]))
    assert r[3] == pytest.approx(-gains.yaw[1] * obs[13])


def test_the_robust_task_draws_a_world_per_episode():
    import gymnasium

    import quadform_env  # noqa: F401  (registers the ids)

    envs = gymnasium.make_vec("quadform/FormationRobust-v0", num_envs=16)
    obs, infos = envs.reset(seed=0)
    assert np.all(np.isfinite(obs)) and obs.shape == (16, 6 * 81)  # link ages in every block
    task = envs.unwrapped.task if hasattr(envs, "unwrapped") else envs.task
    drawn = infos["disturbance"]
    assert task.disturbance_names == ("nominal", "wind", "mismatch", "rotors", "noise", "links", "combined")
    assert len(set(drawn.tolist())) >= 4  # several worlds among 16 teams
    world = task.team.effects.world
    for _ in range(5):
        obs, rewards, *_ = envs.step(np.zeros((16, 24), dtype=np.float32))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rewards))
    with_rotors = np.isin(drawn, [task.disturbance_names.index(name) for name in ("rotors", "combined")])
    np.testing.assert_array_equal(world.rotor_on[:, :-1].any(axis=1), with_rotors)


def test_the_robust_suite_and_the_robustness_sweep(tmp_path):
    import json

    from baselines.suites import ROBUST_SEEDS, SUITES
    from quadform_env.cli import main
    from quadform_env.disturbances import PRESETS

    names = [s.name for s in SUITES["robust"]]
    assert names == ["nominal", *PRESETS] and all(s.seeds == ROBUST_SEEDS for s in SUITES["robust"])
    assert min(ROBUST_SEEDS) >= 1000  # never a training seed
    assert (
        main(["robustness", "--families", "noise", "--severities", "0", "2", "--out", str(tmp_path), "--no-progress"])
        == 0
    )
    record = json.loads((tmp_path / "robustness.json").read_text())
    assert record["command"] == f"quadform robustness --families noise --severities 0 2 --out {tmp_path}"
    assert "cores" in record["machine"] and record["date"].endswith("Z")
    result = record["families"]
    feedforward = result["noise"]["feedforward"]
    assert feedforward["rmse_m"][1] > 1.5 * feedforward["rmse_m"][0]  # noise degrades the law
    assert result["noise"]["printed"]["terminated"] == [1.0, 1.0]  # eq. (10) blows up either way
    assert (tmp_path / "robustness.png").stat().st_size > 10_000


@pytest.mark.parametrize("name", ["wind", "mismatch", "rotors", "noise", "links", "combined"])
def test_every_preset_builds_at_every_severity_of_the_sweep(name):
    """``quadform robustness`` sweeps severities up to 4: every family must stay a valid world
    there (a burst length caps the loss probability a Gilbert–Elliott channel can have)."""
    from baselines.robustness import SEVERITIES
    from quadform_env.disturbances import preset

    for severity in SEVERITIES:
        effects = preset(name, severity)
        scenario = build_scenario("train").replace(disturbances=effects)
        task = FormationTask(scenario, batch_size=2)
        task.reset(0)
        assert np.all(np.isfinite(task.step(np.zeros((2, 6, 4))).observations))


def test_the_rotors_start_at_the_targets_of_the_hovering_wrench():
    """A reset sets each rotor's thrust to what ``rotor_targets`` gives for the wrench (ζ, 0, 0, 0)
    of the hovering state, to the bit: with unequal rotors drawn per episode and a lower thrust
    bound above ζ/4 where T/W > 2, so that both the efficiency and the clip show, for one team and several."""
    from quadform_env.physics.actuators import rotor_targets

    rotors = Rotors(thrust_to_weight=(1.5, 3.0), efficiency=(0.8, 1.0), min_thrust_fraction=0.5, leader=True)
    team = Team(build_scenario("train", disturbances=[rotors]), 4, backend="numpy")
    for teams in (None, [2]):
        team.reset(7, teams=teams)
        world = team.bound.world
        wrench = np.zeros(world.rotor_thrust.shape)
        wrench[..., 0] = team.arrays.state[..., layout.THRUST]
        expected = rotor_targets(
            wrench, world.rotor_arm, world.rotor_yaw, world.rotor_min, world.rotor_max, world.rotor_efficiency
        )
        np.testing.assert_array_equal(world.rotor_thrust, expected)
        clipped = world.rotor_min > wrench[..., 0] / 4.0
        assert clipped.any() and (~clipped).any()
        assert len(np.unique(world.rotor_efficiency[0, 0])) == 4


@pytest.mark.skipif(not AVAILABLE, reason="needs numba")
def test_a_one_team_world_reset_in_one_call_writes_what_the_numpy_reset_writes():
    """The compiled reset of one team's world rows (a team's reset) leaves the world and the
    staged data's flags as the numpy reset does, and the other teams' rows alone."""
    from quadform_env.sim.effects import reset_world
    from quadform_env.sim.step_data import reset_world_team

    task = FormationTask(build_scenario("train", disturbances="combined"), 3, action_mode="residual")
    task.reset(4)
    for _ in range(12):
        task.step(np.full((3, task.num_followers, 4), 0.3))
    effects = task.team.effects
    arrays = list(effects.world) + [data.active for data in effects._staged]
    dirty = [a.copy() for a in arrays]
    assert effects.world.force[1].any() and effects.world.rotor_on[1].any() and effects.world.plant_on[1]
    params = effects.scenario.params
    reset_world_team(
        effects.step_arguments[0], 1, params.mass, params.inertia_xx, params.inertia_yy, params.inertia_zz,
        effects._static_links,
    )  # fmt: skip
    compiled = [a.copy() for a in arrays]
    for a, saved in zip(arrays, dirty, strict=True):
        a[...] = saved
    reset_world(effects.world, effects.scenario, slice(1, 2), effects._static_links)
    for data in effects._staged:
        data.active[1:2] = False
    names = list(effects.world._fields) + ["active"] * len(effects._staged)
    for name, a, b, before in zip(names, compiled, arrays, dirty, strict=True):
        np.testing.assert_array_equal(a, b, err_msg=name)
        if name not in ("history", "check_leader_reachable"):  # the others lead with the team
            np.testing.assert_array_equal(a[[0, 2]], before[[0, 2]], err_msg=name)
