"""Leader references and law (21)."""

import math

import numpy as np
import pytest

from quadform_env.control.consensus import flat_vector
from quadform_env.control.formation import Formation
from quadform_env.control.graph import Topology
from quadform_env.control.leader import Circle, ConstantSnap, Leader, Waypoints, leader_reference
from quadform_env.physics import hover_state
from quadform_env.sim.scenario import FixedStart, Scenario
from quadform_env.sim.simulation import simulate_consensus


@pytest.mark.parametrize(
    "reference",
    [Circle(radius=4.0, period=30.0), Waypoints([[0, 0], [5, 0], [5, 5]], segment_time=8.0, loop=True)],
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
    with pytest.raises(ValueError, match="unknown leader reference"):
        leader_reference("figure8")
    with pytest.raises(ValueError, match="radius"):
        Circle(radius=0.0)
    with pytest.raises(ValueError, match=r"shape \(K, 2\)"):
        Waypoints([[0, 0]])
    with pytest.raises(TypeError, match="LeaderReference"):
        Leader(reference="circle")
