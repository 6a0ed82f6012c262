"""The consensus laws and the stability certificate, checked against independent computations."""

import numpy as np
import pytest
from conftest import random_states

from quadform_env.control.certificate import chain_discretisation, consensus_spectrum, stability_certificate
from quadform_env.control.consensus import (
    JointSolver,
    consensus_command,
    consensus_error,
    flat_vector,
    team_neighbourhood,
)
from quadform_env.control.formation import Formation
from quadform_env.control.gains import FollowerGains
from quadform_env.control.graph import Topology

GAINS = FollowerGains()


def random_team(rng, topology, formation):
    n = topology.num_followers
    flat = flat_vector(random_states(rng, n + 1))
    commands = rng.normal(size=(n, 4))
    leader_command = rng.normal(size=4)
    view = team_neighbourhood(flat[:-1], flat[-1], commands, leader_command, topology, formation)
    return flat, commands, leader_command, view


def test_consensus_error_matches_the_paper_definition(rng):
    topology, formation = Topology.paper(), Formation.paper()
    flat, _, _, view = random_team(rng, topology, formation)
    A, H, d = topology.dense_adjacency(), topology.leader_access, formation.offsets
    C = consensus_error(view)
    for i in range(6):
        expected = np.zeros(14)
        for j in range(6):
            diff = flat[i] - flat[j]
            diff[:3] -= d[i] - d[j]
            expected += A[i, j] * diff
        to_leader = flat[i] - flat[-1]
        to_leader[:3] -= d[i]
        expected += H[i] * to_leader
        np.testing.assert_allclose(C[i], expected, atol=1e-12)


def test_joint_law_solves_the_team_equation(rng):
    topology, formation = Topology.random_connected(8, seed=4, num_informed=2), Formation.circle(8)
    _, _, leader_command, view = random_team(rng, topology, formation)
    r = consensus_command(view, GAINS, "joint", joint_solver=JointSolver(topology))
    C = consensus_error(view)
    alpha = np.concatenate([np.repeat(np.array(GAINS.position)[:, None], 3, axis=1).ravel(), GAINS.yaw])
    feedback = -C * alpha
    rhs = (
        np.stack(
            [
                feedback[:, 0:12:3].sum(1),
                feedback[:, 1:12:3].sum(1),
                feedback[:, 2:12:3].sum(1),
                feedback[:, 12:].sum(1),
            ],
            axis=1,
        )
        + topology.leader_access[:, None] * leader_command
    )
    np.testing.assert_allclose(topology.grounded_laplacian() @ r, rhs, atol=1e-10)


def test_feedforward_has_the_joint_solution_as_fixed_point(rng):
    topology, formation = Topology.paper(), Formation.paper()
    flat, _, leader_command, view = random_team(rng, topology, formation)
    r_joint = consensus_command(view, GAINS, "joint", joint_solver=JointSolver(topology))
    view_joint = team_neighbourhood(flat[:-1], flat[-1], r_joint, leader_command, topology, formation)
    np.testing.assert_allclose(consensus_command(view_joint, GAINS, "feedforward"), r_joint, atol=1e-12)


def test_printed_law_is_eq_9_and_10(rng):
    topology, formation = Topology.paper(), Formation.paper()
    flat, _, _, view = random_team(rng, topology, formation)
    r = consensus_command(view, GAINS, "printed")
    A, H, K = topology.dense_adjacency(), topology.leader_access, topology.normaliser
    C = consensus_error(view)
    snap = -sum(GAINS.position[k] * C[:, 3 * k : 3 * k + 3] for k in range(4)) / K[:, None]
    yaw_rate = flat[:, 13]
    yaw = (-(GAINS.yaw[0] * C[:, 12] + GAINS.yaw[1] * C[:, 13]) + H * yaw_rate[-1] + A @ yaw_rate[:-1]) / K
    np.testing.assert_allclose(r[:, :3], snap, atol=1e-12)
    np.testing.assert_allclose(r[:, 3], yaw, atol=1e-12)


def test_sparse_and_dense_joint_solvers_agree(rng, monkeypatch):
    topology = Topology.random_geometric(300, seed=2)
    rhs = rng.normal(size=(2, 300, 4))
    dense = JointSolver(topology).solve(rhs)
    monkeypatch.setattr(JointSolver, "DENSE_LIMIT", 10)
    sparse = JointSolver(topology).solve(rhs)
    np.testing.assert_allclose(sparse, dense, atol=1e-10)
    with pytest.raises(ValueError, match="whole team"):
        JointSolver(topology).solve(rhs[:, :5])


def test_unknown_variant_and_missing_solver(rng):
    _, _, _, view = random_team(rng, Topology.paper(), Formation.paper())
    with pytest.raises(ValueError, match="unknown variant 'exact'"):
        consensus_command(view, GAINS, "exact")
    with pytest.raises(ValueError, match="JointSolver"):
        consensus_command(view, GAINS, "joint")


# ----------------------------------------------------------------------------- certificate
def full_team_matrix(topology, law, channel, dt):
    """Closed loop of all N followers' error chains at once (no per-eigenvalue split)."""
    alpha = np.asarray(GAINS.position if channel == "position" else GAINS.yaw)
    order = alpha.size
    n = topology.num_followers
    P = topology.grounded_laplacian().toarray() / topology.normaliser[:, None]
    Ad, Bd = chain_discretisation(order, dt)
    A_full, B_full = np.kron(np.eye(n), Ad), np.kron(np.eye(n), Bd[:, None])
    if law == "joint":
        gain = np.kron(np.eye(n), alpha[None, :])
    else:
        gain = np.kron(P, alpha[None, :])
    if law == "printed" and channel == "yaw":
        rate = np.zeros(order)
        rate[1] = 1.0
        gain = gain - np.kron(np.eye(n) - P, rate[None, :])
    if law != "feedforward":
        return A_full - B_full @ gain
    top = np.hstack([A_full - B_full @ gain, B_full @ (np.eye(n) - P)])
    bottom = np.hstack([-gain, np.eye(n) - P])
    return np.vstack([top, bottom])


DIRECTED_RING = Topology.from_edges(6, [(i, (i - 1) % 6) for i in range(6)], informed=(0, 2), directed=True)


@pytest.mark.parametrize("name", ["paper", "path", "star", "complete", "random", "directed_ring"])
@pytest.mark.parametrize("law", ["feedforward", "joint", "printed"])
def test_certificate_matches_the_full_team_spectrum(name, law):
    topology = DIRECTED_RING if name == "directed_ring" else Topology.named(name, 6, seed=1)
    dt = 0.01
    cert = stability_certificate(topology, GAINS, law, dt=dt)
    for channel in ("position", "yaw"):
        radius = np.abs(np.linalg.eigvals(full_team_matrix(topology, law, channel, dt))).max()
        expected = getattr(cert, channel).max_real_part
        assert np.log(radius) / dt == pytest.approx(expected, abs=1e-6)
        assert getattr(cert, channel).stable == (radius < 1.0)


def test_paper_ring_certificate_numbers():
    topology = Topology.paper()
    assert consensus_spectrum(topology).real.min() == pytest.approx(0.1208, abs=1e-4)
    printed = stability_certificate(topology, variant="printed")
    assert printed.position.max_real_part == pytest.approx(0.043, abs=0.002)
    assert printed.yaw.max_real_part == pytest.approx(0.65, abs=0.01)
    assert not printed.stable
    for law in ("feedforward", "joint"):
        cert = stability_certificate(topology, variant=law)
        assert cert.stable
        assert cert.position.max_real_part == pytest.approx(-0.25, abs=0.005)


def test_printed_thresholds_on_lambda():
    """Eq. (9) needs λ > 0.1656 and eq. (10) needs λ > 1/(α_ψ² + 1) = 0.435."""
    from quadform_env.control.certificate import continuous_modes

    alpha_p, alpha_psi = np.asarray(GAINS.position), np.asarray(GAINS.yaw)
    pos = [
        lam
        for lam in np.linspace(0.1, 0.3, 2001)
        if continuous_modes("printed", lam, alpha_p, "position").real.max() < 0
    ]
    yaw = [
        lam for lam in np.linspace(0.3, 0.6, 3001) if continuous_modes("printed", lam, alpha_psi, "yaw").real.max() < 0
    ]
    assert pos[0] == pytest.approx(0.1656, abs=2e-4)
    assert yaw[0] == pytest.approx(1 / (GAINS.yaw[1] + 1), abs=2e-4)


def test_certificate_rejects_bad_input():
    with pytest.raises(ValueError, match="unknown variant"):
        stability_certificate(Topology.paper(), variant="literal")
    with pytest.raises(ValueError, match="dt"):
        stability_certificate(Topology.paper(), dt=0.0)
