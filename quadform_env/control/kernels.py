r"""Compiled forms of the control laws (numba), written once as helpers every kernel inlines.

- :func:`leader_command_of`: law (21) of one leader (numpy twin:
  :meth:`~quadform_env.control.leader.Leader.command`);
- :func:`consensus_law`: the follower laws (9)/(10), resolved, from the consensus sums of one
  follower (numpy twin: :func:`~quadform_env.control.consensus.consensus_command`).

Their settings travel as structured records with named fields: :data:`LEADER_RECORD`
(h_d, ψ_d, λ_z, λ_ψ) and :data:`LAW_RECORD` (the variant code, α_p, α_ψ).
"""

from __future__ import annotations

import numpy as np

from quadform_env._numba import njit
from quadform_env.physics import layout as L

#: Codes of the follower law a kernel evaluates (``NO_LAW``: none).
NO_LAW, FEEDFORWARD, PRINTED = 0, 1, 2
LAW_CODES = {"feedforward": FEEDFORWARD, "printed": PRINTED}

#: Law (21): altitude h_d [m], heading ψ_d [rad], λ_z¹…⁴, λ_ψ¹…².
LEADER_RECORD = np.dtype(
    [
        ("altitude", np.float64),
        ("heading", np.float64),
        ("lambda_z", np.float64, (4,)),
        ("lambda_psi", np.float64, (2,)),
    ],
    align=True,
)
#: A follower law: its code (:data:`NO_LAW`, :data:`FEEDFORWARD`, :data:`PRINTED`), α_p¹…⁴, α_ψ¹…².
LAW_RECORD = np.dtype(
    [("variant", np.int64), ("alpha_p", np.float64, (4,)), ("alpha_psi", np.float64, (2,))], align=True
)


def fill_leader(record, leader) -> None:
    """Write a :class:`~quadform_env.control.leader.Leader`'s law (21) settings into ``record``."""
    record["altitude"] = leader.altitude
    record["heading"] = leader.heading
    record["lambda_z"] = leader.gains.altitude
    record["lambda_psi"] = leader.gains.yaw


def fill_law(record, variant: str | None, gains) -> None:
    """Write a follower law (``feedforward``, ``printed`` or ``None``) and its gains into ``record``."""
    if variant is not None and variant not in LAW_CODES:
        raise ValueError(f"compiled follower laws are {sorted(LAW_CODES)}, got {variant!r}")
    record["variant"] = NO_LAW if variant is None else LAW_CODES[variant]
    record["alpha_p"] = gains.position
    record["alpha_psi"] = gains.yaw


@njit(cache=True, inline="always")
def leader_command_of(flat, ff, ref, lam, leader, out):
    r"""Law (21) for one leader with flat vector ``flat`` (14,) into ``out`` (4,).

    .. math::

        r_L^{1,2} = ff − Σ_k λ_k (S^k_{xy} − ref^k),\quad
        r_L^3 = −λ_z^1 (z_L − h_d) − Σ_{k>1} λ_z^k z_L^{(k−1)},\quad
        r_L^4 = −λ_ψ^1 (ψ_L − ψ_d) − λ_ψ^2 ψ̇_L,

    with the x/y reference's feed-forward ``ff`` (2,), reference flat state ``ref`` (4, 2) and
    gains ``lam`` (4,) (see :meth:`~quadform_env.control.leader.LeaderReference.xy_terms`).
    """
    for axis in range(2):
        value = ff[axis]
        for k in range(4):
            value -= lam[k] * (flat[L.FLAT_POSITION + 3 * k + axis] - ref[k, axis])
        out[axis] = value
    value = -leader.lambda_z[0] * (flat[L.FLAT_POSITION + 2] - leader.altitude)
    for k in range(1, 4):
        value -= leader.lambda_z[k] * flat[L.FLAT_POSITION + 3 * k + 2]
    out[2] = value
    out[3] = -(
        leader.lambda_psi[0] * (flat[L.FLAT_YAW] - leader.heading) + leader.lambda_psi[1] * flat[L.FLAT_YAW_RATE]
    )


@njit(cache=True, inline="always")
def consensus_law(consensus, feed, k_norm, own, law, out):
    r"""The follower law ``law.variant`` from one follower's consensus sums, into ``out`` (4,).

    ``consensus`` (14,) holds C_i of every flat quantity and ``feed`` (4,) the weighted commands
    H_a^i r_L + Σ_j a_ij r_j; ``k_norm`` = K_i. Feed-forward (proof-consistent):
    r_i = (−Σ_k α^k C_i(S^k) + feed) / K_i. Printed eq. (9): r̄_i = −Σ_k α_p^k C_i(S^k) / K_i;
    eq. (10): r⁴_i = (−Σ_k α_ψ^k C_i(s^k) + K_i ψ̇_i − C_i(ψ̇)) / K_i. A follower whose links
    are all down (K_i = 0, only with switching links) holds its place until one returns: it
    brakes its own motion, r̄ = −(α² ṗ + α³ p̈ + α⁴ p'''), r⁴ = −α_ψ² ψ̇ (``own`` (14,) is its
    flat vector).
    """
    if k_norm <= 0.0:
        for axis in range(3):
            value = 0.0
            for k in range(1, 4):
                value -= law.alpha_p[k] * own[L.FLAT_POSITION + 3 * k + axis]
            out[axis] = value
        out[3] = -law.alpha_psi[1] * own[L.FLAT_YAW_RATE]
        return
    for axis in range(3):
        feedback = 0.0
        for k in range(4):
            feedback -= law.alpha_p[k] * consensus[L.FLAT_POSITION + 3 * k + axis]
        out[axis] = (feedback + feed[axis]) / k_norm if law.variant == FEEDFORWARD else feedback / k_norm
    feedback = -(law.alpha_psi[0] * consensus[L.FLAT_YAW] + law.alpha_psi[1] * consensus[L.FLAT_YAW_RATE])
    if law.variant == FEEDFORWARD:
        out[3] = (feedback + feed[3]) / k_norm
    else:  # eq. (10): H s²_L + Σ a s²_j = K s²_i − C_i(s²)
        out[3] = (feedback + k_norm * own[L.FLAT_YAW_RATE] - consensus[L.FLAT_YAW_RATE]) / k_norm


@njit(cache=True, inline="always")
def consensus_law_terms(consensus, feed, k_norm, own, law, terms):
    r"""The feed-forward law split by gain, into ``terms`` (5, 4) (numpy twin:
    :func:`~quadform_env.control.consensus.consensus_terms`).

    Row 0 is the feed-forward part (H_a^i r_L + Σ_j a_ij r_j)/K_i; row k (1 … 4) is
    −α_p^k C_i(S^k)/K_i in columns 0 – 2 and, for k ≤ 2, −α_ψ^k C_i(s^k)/K_i in column 3, so the
    law is the sum of the rows and the law with every gain scaled by f_k is row 0 + Σ_k f_k row k
    (the ``gains`` action mode). A follower without links (K_i = 0) gets its braking law split the
    same way (rows 2 – 4: −α_p^k S^k_i, row 2 column 3: −α_ψ² ψ̇_i; rows 0, 1 zero).
    """
    for k in range(5):
        for j in range(4):
            terms[k, j] = 0.0
    if k_norm <= 0.0:
        for k in range(1, 4):
            for axis in range(3):
                terms[k + 1, axis] = -law.alpha_p[k] * own[L.FLAT_POSITION + 3 * k + axis]
        terms[2, 3] = -law.alpha_psi[1] * own[L.FLAT_YAW_RATE]
        return
    for j in range(4):
        terms[0, j] = feed[j] / k_norm
    for k in range(4):
        for axis in range(3):
            terms[k + 1, axis] = -law.alpha_p[k] * consensus[L.FLAT_POSITION + 3 * k + axis] / k_norm
    terms[1, 3] = -law.alpha_psi[0] * consensus[L.FLAT_YAW] / k_norm
    terms[2, 3] = -law.alpha_psi[1] * consensus[L.FLAT_YAW_RATE] / k_norm
