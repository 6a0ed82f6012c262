r"""The paper's consensus laws (9), (10), resolved, written once for any batch of followers.

A follower's law only needs what its links carry. That is collected in a
:class:`Neighbourhood` (own flat state, each neighbour's flat state relative to it with the
formation offsets taken out, each neighbour's last command, and the leader's state and
command if it hears the leader). The same :func:`consensus_command` serves a whole team
simulated directly (:func:`team_neighbourhood`) and per-follower observations of the
environments (which are flattened neighbourhoods).

**Consensus operator.** For a flat quantity X (one of S¹ … S⁴, s¹, s²), with offsets
subtracted on positions:

.. math::

    C_i(X) = H_a^i (X_i − X_L) + Σ_j a_{ij} (X_i − X_j).

**Variants.** Eq. (9) as printed omits a feed-forward term that the proof's step
(13) → (14) needs; without it each eigenvalue λ of K⁻¹(L + H̄) gives a position error mode
s⁴ + λ(α⁴s³ + α³s² + α²s + α¹), Hurwitz with the paper's gains only for λ > 0.1656, so the
printed law diverges on sparse graphs. Eq. (10) prints s² (a yaw rate) where ṡ² = r⁴ belongs;
its yaw modes need λ > 1/(α_ψ² + 1) = 0.435. The proof-consistent law is

.. math::

    r̄_i = \frac{1}{K_i}\Big[−Σ_k α_p^k C_i(S^k) + H_a^i r̄_L + Σ_j a_{ij} r̄_j\Big],\qquad
    r^4_i = \frac{1}{K_i}\Big[−Σ_k α_ψ^k C_i(s^k) + H_a^i r^4_L + Σ_j a_{ij} r^4_j\Big].

``feedforward``
    proof-consistent and decentralised: r_j are the neighbours' commands of the previous
    control step, r_L the leader's current command (the reference baseline).
``joint``
    proof-consistent and exact: solves (L + H̄) r = −Σ_k α^k C(S^k) + H_a r_L for the whole
    team at once (a centralised oracle).
``printed``
    eqs. (9) and (10) exactly as printed:
    r̄_i = −(1/K_i) Σ_k α_p^k C_i(S^k),
    r⁴_i = −(1/K_i) Σ_k α_ψ^k C_i(s^k) + (1/K_i)[H_a^i s²_L + Σ_j a_ij s²_j].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.sparse.linalg

from quadform_env.physics import QuadrotorParams, flat_outputs

from .formation import Formation
from .gains import FollowerGains
from .graph import Topology

VARIANTS = ("feedforward", "joint", "printed")


def flat_vector(state: np.ndarray, params: QuadrotorParams = QuadrotorParams()) -> np.ndarray:
    """Flat outputs as one vector per quadrotor: [p, ṗ, p̈, p''', ψ, ψ̇], shape (..., 14)."""
    S, s = flat_outputs(state, params)
    return np.concatenate([S.reshape(S.shape[:-2] + (12,)), s], axis=-1)


class Neighbourhood(NamedTuple):
    """What one follower's links deliver; every field has the follower batch shape ``(...)``.

    Relative quantities are "other minus me" with formation offsets removed on positions:
    for a neighbour, ``(p_j − d_jL) − (p_i − d_iL)`` and ``X_j − X_i`` for the other flat
    quantities; for the leader, ``p_L − (p_i − d_iL)`` and ``X_L − X_i``. So
    ``C_i(X) = −(h_i · leader_relative + Σ_m w_m · neighbour_relative_m)``.

    Fields (M = padded number of neighbour slots):
        own: (..., 14) own flat vector.
        neighbour_weight: (..., M) a_ij per slot (0 in padding).
        neighbour_relative: (..., M, 14).
        neighbour_command: (..., M, 4) the neighbours' commands of the previous step.
        leader_weight: (...,) H_a^i (0 if the follower does not hear the leader).
        leader_relative: (..., 14) (zeros where not heard).
        leader_command: (..., 4) the leader's current command (zeros where not heard).
    """

    own: np.ndarray
    neighbour_weight: np.ndarray
    neighbour_relative: np.ndarray
    neighbour_command: np.ndarray
    leader_weight: np.ndarray
    leader_relative: np.ndarray
    leader_command: np.ndarray


def team_neighbourhood(
    follower_flat: np.ndarray,
    leader_flat: np.ndarray,
    follower_commands: np.ndarray,
    leader_command: np.ndarray,
    topology: Topology,
    formation: Formation,
) -> Neighbourhood:
    """Neighbourhoods of all followers of one or more teams, gathered along the sparse links.

    Args:
        follower_flat: (..., N, 14) flat vectors of the followers.
        leader_flat: (..., 14) flat vector of the leader.
        follower_commands: (..., N, 4) the followers' commands of the previous control step.
        leader_command: (..., 4) the leader's current command.
        topology: links (a_ij, H_a).
        formation: slots d_iL.

    Returns:
        A :class:`Neighbourhood` with batch shape (..., N); the cost is O(N · max degree).
    """
    index, weight = topology.neighbour_index, topology.neighbour_weight
    access = topology.leader_access
    shifted = follower_flat.copy()
    shifted[..., :3] -= formation.offsets
    neighbour_relative = shifted[..., index, :] - shifted[..., :, None, :]
    heard = (access > 0.0)[:, None]
    leader_relative = np.where(heard, leader_flat[..., None, :] - shifted, 0.0)
    leader_cmd = np.where(heard, leader_command[..., None, :], 0.0)
    batch = follower_flat.shape[:-1]
    return Neighbourhood(
        own=follower_flat,
        neighbour_weight=np.broadcast_to(weight, batch + weight.shape[-1:]),
        neighbour_relative=neighbour_relative,
        neighbour_command=follower_commands[..., index, :],
        leader_weight=np.broadcast_to(access, batch),
        leader_relative=leader_relative,
        leader_command=leader_cmd,
    )


def consensus_error(view: Neighbourhood) -> np.ndarray:
    """C_i of every flat quantity, shape (..., 14) (positions with offsets taken out)."""
    summed = np.einsum("...m,...mk->...k", view.neighbour_weight, view.neighbour_relative)
    return -(view.leader_weight[..., None] * view.leader_relative + summed)


def mean_consensus(view: Neighbourhood) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What a follower's law averages over the agents it hears, K_i = H_a^i + Σ_j a_ij:

    - the mean consensus errors C_i / K_i of the 14 flat quantities, shape (..., 14);
    - the mean heard command (H_a^i r_L + Σ_j a_ij r_j) / K_i, shape (..., 4);
    - ``linked`` (...,): K_i > 0. Where it is False (every link down) both are divided by 1
      instead, which leaves the errors 0 and the command 0.
    """
    k_norm = view.leader_weight + view.neighbour_weight.sum(axis=-1)
    linked = k_norm > 0.0
    safe = np.where(linked, k_norm, 1.0)[..., None]
    heard = view.leader_weight[..., None] * view.leader_command
    heard = heard + np.einsum("...m,...mc->...c", view.neighbour_weight, view.neighbour_command)
    return consensus_error(view) / safe, heard / safe, linked


class JointSolver:
    """Solves (L + H̄) X = B for a team, factorised once (dense LU up to 2000 followers,
    sparse LU beyond)."""

    DENSE_LIMIT = 2000

    def __init__(self, topology: Topology) -> None:
        self.num_followers = topology.num_followers
        matrix = topology.grounded_laplacian()
        if self.num_followers <= self.DENSE_LIMIT:
            self._lu = scipy.linalg.lu_factor(matrix.toarray())
            self._sparse = None
        else:
            self._lu = None
            self._sparse = scipy.sparse.linalg.splu(matrix.tocsc())

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """X with (L + H̄) X = rhs along axis −2; rhs has shape (..., N, k)."""
        if rhs.shape[-2] != self.num_followers:
            raise ValueError(
                f"the joint law needs the whole team in order: expected {self.num_followers} followers "
                f"on axis -2, got shape {rhs.shape}"
            )
        moved = np.moveaxis(rhs, -2, 0).reshape(self.num_followers, -1)
        solution = scipy.linalg.lu_solve(self._lu, moved) if self._lu is not None else self._sparse.solve(moved)
        return np.moveaxis(solution.reshape(np.moveaxis(rhs, -2, 0).shape), 0, -2)


def check_variant(variant: str, name: str = "variant") -> str:
    if variant not in VARIANTS:
        raise ValueError(f"unknown {name} {variant!r}; choose one of {list(VARIANTS)}")
    return variant


def consensus_command(
    view: Neighbourhood,
    gains: FollowerGains = FollowerGains(),
    variant: str = "feedforward",
    yaw_variant: str | None = None,
    joint_solver: JointSolver | None = None,
) -> np.ndarray:
    """Virtual input r_i = (r̄_i, r⁴_i) of the chosen law for every follower in ``view``.

    Args:
        view: neighbourhoods, batch shape (...); for ``joint`` the last batch axis must be
            the whole team in follower order.
        gains: α_p and α_ψ.
        variant: position law, one of ``feedforward``, ``joint``, ``printed``.
        yaw_variant: yaw law (defaults to ``variant``); ``printed`` with a proof-consistent
            yaw law isolates the position instability.
        joint_solver: factorised L + H̄ (required when either law is ``joint``).

    Returns:
        (..., 4): snap [m/s⁴] and yaw acceleration [rad/s²]. A follower whose links are all
        down (K_i = 0) brakes its own motion: r̄ = −(α² ṗ + α³ p̈ + α⁴ p'''), r⁴ = −α_ψ² ψ̇.
    """
    variant = check_variant(variant)
    yaw_variant = variant if yaw_variant is None else check_variant(yaw_variant, "yaw_variant")
    C = consensus_error(view)
    k_norm = view.leader_weight + view.neighbour_weight.sum(axis=-1)
    isolated = k_norm <= 0.0  # every link down (switching links)
    if np.any(isolated):
        k_norm = np.where(isolated, 1.0, k_norm)
    alpha_p = np.asarray(gains.position)
    alpha_psi = np.asarray(gains.yaw)
    # −Σ_k α^k C(S^k) and −Σ_k α_ψ^k C(s^k)
    feedback = np.empty(C.shape[:-1] + (4,))
    feedback[..., :3] = -np.einsum("k,...kj->...j", alpha_p, C[..., :12].reshape(C.shape[:-1] + (4, 3)))
    feedback[..., 3] = -(alpha_psi[0] * C[..., 12] + alpha_psi[1] * C[..., 13])
    leader_part = view.leader_weight[..., None] * view.leader_command
    neighbour_part = np.einsum("...m,...mc->...c", view.neighbour_weight, view.neighbour_command)
    r = np.empty_like(feedback)
    channels = ((slice(0, 3), variant), (slice(3, 4), yaw_variant))
    joint_rhs = None
    for channel, law in channels:
        if law == "feedforward":
            r[..., channel] = (feedback[..., channel] + leader_part[..., channel] + neighbour_part[..., channel]) / (
                k_norm[..., None]
            )
        elif law == "joint":
            if joint_solver is None:
                raise ValueError("the joint law needs a JointSolver for the team's topology")
            if joint_rhs is None:
                joint_rhs = joint_solver.solve(feedback + leader_part)
            r[..., channel] = joint_rhs[..., channel]
        elif channel.start == 0:  # printed eq. (9)
            r[..., channel] = feedback[..., channel] / k_norm[..., None]
        else:  # printed eq. (10): H s²_L + Σ a s²_j = K s²_i − C_i(s²)
            r[..., 3] = (feedback[..., 3] + k_norm * view.own[..., 13] - C[..., 13]) / k_norm
    if np.any(isolated):  # hold the place: brake the own motion until a link returns
        own = view.own[isolated]
        r[isolated, :3] = -np.einsum("k,nkj->nj", alpha_p[1:], own[:, 3:12].reshape(-1, 3, 3))
        r[isolated, 3] = -alpha_psi[1] * own[:, 13]
    return r


def consensus_terms(view: Neighbourhood, gains: FollowerGains = FollowerGains()) -> np.ndarray:
    """The ``feedforward`` law split by gain, shape (..., 5, 4): row 0 the feed-forward part
    (H_a^i r_L + Σ_j a_ij r_j)/K_i, row k ∈ 1 … 4 the term −α_p^k C_i(S^k)/K_i (columns 0 – 2) and,
    for k ≤ 2, −α_ψ^k C_i(s^k)/K_i (column 3). Their sum is :func:`consensus_command`'s
    ``feedforward`` law; a follower without links gets its braking law split the same way."""
    C = consensus_error(view)
    k_norm = view.leader_weight + view.neighbour_weight.sum(axis=-1)
    isolated = k_norm <= 0.0
    safe = np.where(isolated, 1.0, k_norm)[..., None]
    alpha_p, alpha_psi = np.asarray(gains.position), np.asarray(gains.yaw)
    terms = np.zeros(C.shape[:-1] + (5, 4))
    leader_part = view.leader_weight[..., None] * view.leader_command
    neighbour_part = np.einsum("...m,...mc->...c", view.neighbour_weight, view.neighbour_command)
    terms[..., 0, :] = (leader_part + neighbour_part) / safe
    levels = C[..., :12].reshape(C.shape[:-1] + (4, 3))
    terms[..., 1:, :3] = -alpha_p[:, None] * levels / safe[..., None]
    terms[..., 1, 3] = -alpha_psi[0] * C[..., 12] / safe[..., 0]
    terms[..., 2, 3] = -alpha_psi[1] * C[..., 13] / safe[..., 0]
    if np.any(isolated):
        own = view.own[isolated]
        braking = np.zeros((own.shape[0], 5, 4))
        braking[:, 2:, :3] = -alpha_p[1:, None] * own[:, 3:12].reshape(-1, 3, 3)
        braking[:, 2, 3] = -alpha_psi[1] * own[:, 13]
        terms[isolated] = braking
    return terms
