"""The paper's scenario (section V) under the three laws, and convergence on random graphs."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from quadform_env.control.certificate import stability_certificate
from quadform_env.control.formation import Formation
from quadform_env.control.graph import Topology
from quadform_env.control.leader import Leader
from quadform_env.sim.metrics import max_formation_error, scenario_metrics, settle_time
from quadform_env.sim.scenario import RandomScatter, Scenario, paper_scenario
from quadform_env.sim.simulation import simulate_consensus
from quadform_env.sim.team import Termination


@pytest.fixture(scope="module")
def paper_runs():
    scenario = paper_scenario()
    return {variant: simulate_consensus(scenario, variant) for variant in ("feedforward", "joint")}


@pytest.mark.parametrize("variant", ["feedforward", "joint"])
def test_proof_consistent_laws_reproduce_the_paper(paper_runs, variant):
    trajectory = paper_runs[variant]
    metrics = scenario_metrics(trajectory)
    assert metrics["status"] == "ok"
    assert max_formation_error(trajectory)[0] == pytest.approx(3.08, abs=0.01)
    assert metrics["final_error_m"] < 1e-6
    assert 21.0 < metrics["settle_time_5cm_s"] < 23.0
    assert 27.5 < metrics["settle_time_1cm_s"] < 29.5
    assert metrics["leader_altitude_error_m"] < 1e-4  # z_L → h_d = 12 (z down)
    assert metrics["leader_yaw_error_rad"] < 1e-9  # ψ_L → π/4
    assert metrics["final_yaw_error_rad"] < 1e-9
    final_leader = trajectory.states[-1, -1]
    assert final_leader[0] == pytest.approx(0.0002 * 100.0**4 / 24.0, rel=1e-9)  # 833 m of constant snap
    assert math.radians(2.0) < metrics["max_tilt_rad"] < math.radians(8.0)


def test_printed_law_diverges_on_the_paper_ring():
    trajectory = simulate_consensus(paper_scenario(horizon=30.0), "printed")
    assert not trajectory.completed
    assert trajectory.termination & Termination.RATE  # the yaw law (10) blows up first
    assert trajectory.times[-1] < 15.0


def test_printed_position_growth_rate_agrees_with_the_certificate():
    """Eq. (9) with a proof-consistent yaw law shows the position mode alone."""
    scenario = paper_scenario()
    trajectory = simulate_consensus(scenario, "printed", yaw_variant="feedforward")
    error, t = max_formation_error(trajectory), trajectory.times
    window = (t >= 30.0) & (t <= 95.0)
    growth = np.polyfit(t[window], np.log(error[window]), 1)[0]
    predicted = stability_certificate(scenario.topology, scenario.gains, "printed").position.max_real_part
    assert predicted == pytest.approx(0.0436, abs=5e-4)
    assert growth == pytest.approx(predicted, abs=0.004)
    assert error[window][-1] > 5 * error[0]


def test_printed_position_law_converges_with_an_offset_when_everyone_hears_the_leader():
    topology = Topology.ring(6, informed=range(6))
    scenario = paper_scenario(topology=topology)
    trajectory = simulate_consensus(scenario, "printed", yaw_variant="feedforward")
    assert trajectory.completed
    assert stability_certificate(topology, variant="printed").position.stable
    # steady offset e = −(L + H)⁻¹ K 1 r̄_L / α¹ along x
    offset = np.linalg.solve(topology.grounded_laplacian().toarray(), topology.normaliser) * 0.0002
    offset /= scenario.gains.position[0]
    slot_error = trajectory.states[-1, :-1, 0:3] - trajectory.states[-1, -1, 0:3] - scenario.formation.offsets
    np.testing.assert_allclose(slot_error[:, 0], -offset, rtol=1e-3)
    np.testing.assert_allclose(slot_error[:, 1:], 0.0, atol=1e-6)
    assert 1e-3 < np.abs(slot_error).max() < 1e-2  # a few millimetres


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(min_value=2, max_value=8),
    seed=st.integers(min_value=0, max_value=10_000),
    shape=st.sampled_from(["line", "wedge", "circle", "grid"]),
    variant=st.sampled_from(["feedforward", "joint"]),
    moving_leader=st.booleans(),
)
def test_proof_consistent_laws_converge_on_random_graphs(n, seed, shape, variant, moving_leader):
    rng = np.random.default_rng(seed)
    topology = Topology.random_connected(
        n, edge_probability=float(rng.uniform(0.0, 0.6)), num_informed=int(rng.integers(1, n + 1)), seed=seed
    )
    formation = Formation.named(shape, n, spacing=float(rng.uniform(1.0, 2.5)))
    leader = Leader() if moving_leader else Leader(altitude=0.0, heading=0.0)
    scenario = Scenario(
        topology=topology,
        formation=formation,
        leader=leader,
        initial_state=RandomScatter(spread=2.0, min_separation=0.3),
        control_period=0.01,
        horizon=80.0,
    )
    # the property: a law the certificate calls stable at dt converges (some random graphs are not
    # certified: a slow mode makes the neighbours' commands of the previous step destabilising)
    assume(stability_certificate(topology, variant=variant, dt=0.01).stable)
    trajectory = simulate_consensus(scenario, variant, seed=seed)
    assert trajectory.completed
    error = max_formation_error(trajectory)
    assert error[-1] < 1e-3 * max(error[0], 0.1)
    assert settle_time(trajectory.times, error, 0.01) is not None


def test_feedforward_delay_needs_a_short_control_period():
    """The one-step delay of the neighbours' commands is harmless at 0.01 s but can
    destabilise the decentralised law at 0.05 s on some graphs; the certificate sees it."""
    rng = np.random.default_rng(2)
    topology = Topology.random_connected(
        4, edge_probability=float(rng.uniform(0, 0.6)), num_informed=int(rng.integers(1, 5)), seed=2
    )
    assert stability_certificate(topology, variant="feedforward", dt=0.01).stable
    slow = stability_certificate(topology, variant="feedforward", dt=0.05)
    assert not slow.stable and slow.position.max_real_part > 0.05
    assert stability_certificate(topology, variant="joint", dt=0.05).stable
    scenario = Scenario(
        topology=topology,
        formation=Formation.line(4),
        leader=Leader(altitude=0.0, heading=0.0),
        initial_state=RandomScatter(spread=1.0, min_separation=0.3),
        control_period=0.05,
        horizon=120.0,
    )
    trajectory = simulate_consensus(scenario, "feedforward", seed=1)
    error = max_formation_error(trajectory)
    assert not trajectory.completed or error[-1] > error[0]


def test_scenario_options_are_validated():
    with pytest.raises(TypeError, match="unknown scenario option"):
        paper_scenario(horizn=10.0)
    with pytest.raises(ValueError, match="formation has 4"):
        paper_scenario(formation=Formation.line(4))
    with pytest.raises(ValueError, match="control_period"):
        paper_scenario(control_period=-0.01)
    with pytest.raises(TypeError, match=r"Scenario\.leader must be a Leader"):
        paper_scenario(leader="circle")
