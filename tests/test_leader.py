"""Leader references and law (21)."""

import math

import numpy as np
import pytest

from quadform_env.control.consensus import flat_vector
from quadform_env.control.formation import Formation
from quadform_env.control.gains import LeaderGains
from quadform_env.control.graph import Topology
from quadform_env.control.leader import (
    Circle,
    ConstantSnap,
    FigureEight,
    Leader,
    ReferenceMixture,
    Waypoints,
    leader_reference,
)
from quadform_env.physics import hover_state
from quadform_env.sim.scenario import FixedStart, Scenario
from quadform_env.sim.simulation import simulate_consensus


@pytest.mark.parametrize(
    "reference",
    [
        Circle(radius=4.0, period=30.0),
        Waypoints([[0, 0], [5, 0], [5, 5]], segment_time=8.0, loop=True),
        FigureEight(size=8.0, period=25.0),
        ConstantSnap((0.002, -0.001)),
    ],
)
def test_reference_derivatives_match_finite_differences(reference):
    t = np.linspace(0.3, 40.0, 400) + 0.0137  # off the waypoint junctions (snap is only C⁰ there)
    h = 1e-4
    d = reference.derivatives(t)
    ahead, behind = reference.derivatives(t + h), reference.derivatives(t - h)
    for k in range(4):
        np.testing.assert_allclose((ahead[:, k] - behind[:, k]) / (2 * h), d[:, k + 1], atol=2e-5, rtol=1e-5)


def test_waypoints_rest_at_each_point():
    w = Waypoints([[0, 0], [4, 0], [4, 3]], segment_time=5.0)
    d = w.derivatives(np.array([0.0, 5.0, 10.0, 50.0]))
    np.testing.assert_allclose(d[:, 0], [[0, 0], [4, 0], [4, 3], [4, 3]])
    np.testing.assert_allclose(d[:, 1:], 0.0, atol=1e-12)


def test_law_21_on_a_hovering_leader():
    leader = Leader(altitude=12.0, heading=math.pi / 4)
    flat = flat_vector(hover_state([0.0, 0.0, 2.0], yaw=0.5))
    r = leader.command(0.0, flat)
    lz, lpsi = leader.gains.altitude, leader.gains.yaw
    np.testing.assert_allclose(r, [0.0002, 0.0, -lz[0] * (2.0 - 12.0), -lpsi[0] * (0.5 - math.pi / 4)])


@pytest.mark.parametrize("reference", [Circle(radius=3.0, period=40.0), Waypoints([[0, 0], [3, 1]], 10.0)])
def test_leader_tracks_trajectory_references(reference):
    scenario = Scenario(
        topology=Topology.ring(1),
        formation=Formation([[0.0, -1.0, 0.0]]),
        leader=Leader(reference=reference, altitude=0.0, heading=0.0),
        initial_state=FixedStart(follower_positions=((0.0, -1.0, 0.0),)),
        control_period=0.02,
        horizon=30.0,
    )
    trajectory = simulate_consensus(scenario, "feedforward")
    assert trajectory.completed
    ref = reference.derivatives(trajectory.times[-1])
    np.testing.assert_allclose(trajectory.flat[-1, -1, 0:2], ref[0], atol=1e-4)
    np.testing.assert_allclose(trajectory.flat[-1, -1, 3:5], ref[1], atol=1e-4)


def test_reference_by_name_and_errors():
    assert isinstance(leader_reference("constant_snap"), ConstantSnap)
    assert leader_reference("hover").describe() == "constant snap [0.0, 0.0] m/s^4"
    assert isinstance(leader_reference("waypoints"), Waypoints)
    assert isinstance(leader_reference("figure8"), FigureEight)
    assert isinstance(leader_reference("random"), ReferenceMixture)
    with pytest.raises(ValueError, match="unknown leader reference"):
        leader_reference("spiral")
    with pytest.raises(TypeError, match="takes no options"):
        leader_reference("random", rotate=False)
    with pytest.raises(ValueError, match="period"):
        FigureEight(period=-1.0)
    with pytest.raises(TypeError, match="derivatives"):
        ReferenceMixture([ConstantSnap(), object()])
    with pytest.raises(ValueError, match="weights"):
        ReferenceMixture([ConstantSnap(), Circle()], weights=[1.0, -1.0])
    with pytest.raises(TypeError, match="draw="):
        leader_reference("random").xy_terms(np.zeros(3), LeaderGains())
    with pytest.raises(ValueError, match="radius"):
        Circle(radius=0.0)
    with pytest.raises(ValueError, match=r"shape \(K, 2\)"):
        Waypoints([[0, 0]])
    with pytest.raises(TypeError, match="LeaderReference"):
        Leader(reference="circle")


def test_figure_eight_crosses_itself_at_the_origin():
    eight = FigureEight(size=10.0, period=40.0)
    d = eight.derivatives(np.array([0.0, 10.0, 20.0, 30.0, 40.0]))
    np.testing.assert_allclose(d[:, 0], [[0, 0], [5, 0], [0, 0], [-5, 0], [0, 0]], atol=1e-12)
    omega = 2 * math.pi / 40.0
    np.testing.assert_allclose(d[0, 1], [5 * omega, 5 * omega])  # leaves along (1, 1)


def test_mixture_gives_each_team_its_drawn_option_turned_by_its_angle():
    """Per team, the mixture's terms are its option's derivatives rotated by its angle, and
    the gains are the tracking gains for every option (constant snap included)."""
    options = (ConstantSnap((0.001, 0.0)), Circle(radius=3.0, period=20.0), FigureEight())
    mixture = ReferenceMixture(options)
    draw = mixture.draw(np.random.default_rng(4), 64)
    assert set(draw.choice.tolist()) == {0, 1, 2} and np.all((draw.angle >= 0) & (draw.angle < 2 * math.pi))
    gains = LeaderGains()
    t = np.linspace(0.0, 30.0, 64)
    ff, ref, lam = mixture.xy_terms(t, gains, draw)
    np.testing.assert_array_equal(lam, gains.track)
    for b in range(64):
        c, s = math.cos(draw.angle[b]), math.sin(draw.angle[b])
        expected = options[draw.choice[b]].derivatives(t[b]) @ np.array([[c, s], [-s, c]])
        np.testing.assert_allclose(ref[b], expected[:4], atol=1e-12)
        np.testing.assert_allclose(ff[b], expected[4], atol=1e-12)
    fixed = ReferenceMixture(options, weights=[0, 1, 0], rotate=False).draw(np.random.default_rng(0), 5)
    assert fixed.choice.tolist() == [1] * 5 and not fixed.angle.any()


def test_random_references_in_a_team_match_each_option_flown_alone():
    """A batch under leader_reference="random": each team's leader, turned back by its drawn
    angle, flies as the leader of a team whose only option is the drawn one, unturned (the
    leader's x/y dynamics are invariant under rotations about the vertical)."""
    from quadform_env.sim.team import Team
    from quadform_env.task.config import build_scenario

    scenario = build_scenario(leader_reference="random")
    mixture = scenario.leader.reference
    team = Team(scenario, batch_size=12)
    team.reset(11)
    for _ in range(200):
        team.advance(np.zeros((12, 6, 4)))
    draw = team.reference_draw
    assert len(set(draw.choice.tolist())) >= 4
    for b in range(12):
        option = mixture.options[draw.choice[b]]
        leader = Leader(ReferenceMixture([option], rotate=False), 0.0, 0.0, scenario.leader.gains)
        single = Team(scenario.replace(leader=leader), batch_size=1)
        single.reset(0)
        for _ in range(200):
            single.advance(np.zeros((1, 6, 4)))
        c, s = math.cos(draw.angle[b]), math.sin(draw.angle[b])
        turned_back = team.state[b, -1, :2] @ np.array([[c, -s], [s, c]])
        np.testing.assert_allclose(turned_back, single.state[0, -1, :2], atol=1e-9)
        assert np.linalg.norm(single.state[0, -1, :2] - option.derivatives(single.time[0])[0]) < 0.5
