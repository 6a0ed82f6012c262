r"""Fused kernels of the task layer (numba): one call per control step for B teams.

:func:`refresh_teams` turns the new states into everything a step reports (flat vectors,
the leader's command of law (21), slot/velocity/yaw errors, tilts, termination flags and
rewards, with the non-finite check and the rollback to the last finite state);
:func:`observe_teams` gathers each follower's neighbourhood along the sparse links, packs
the observation of :mod:`quadform_env.observation` and, for ``residual`` mode, evaluates
the reference consensus law on it; :func:`step_teams` does a whole learning step in one call
(actions to commands, the RK4 step of every quadrotor, then both of the above, in place).
They compute exactly what the numpy code of :mod:`quadform_env.team`,
:mod:`quadform_env.consensus` and :mod:`quadform_env.observation` computes (the tests compare
them to ~1e-12); the numpy code stays the readable reference. Teams are spread over the cores above
:data:`~quadform_env.physics.kernel.PARALLEL_THRESHOLD` agents per call.
"""

from __future__ import annotations

import numpy as np

from quadform_env.physics.kernel import AVAILABLE, BLOCK, PARALLEL_THRESHOLD, _rk4_block, njit, prange

# Termination bits (mirrors quadform_env.team.Termination; checked by the tests)
SINGULARITY, NONFINITE, TILT, THRUST, RATE, DIVERGENCE, COLLISION = 1, 2, 4, 8, 16, 32, 64
# Baseline law codes for observe_teams
NO_BASELINE, FEEDFORWARD, PRINTED = 0, 1, 2

__all__ = ["AVAILABLE", "observe_teams", "refresh_teams", "step_teams"]


@njit(cache=True, inline="always")
def _wrap(angle):
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


# Layout of the configuration vector of refresh_teams
CFG_PHYSICS = 0  # 10 physics constants (quadform_env.physics.kernel.CONSTANTS)
CFG_SETPOINT = 10  # h_d [m], ψ_d [rad]
CFG_LAMBDA_Z = 12  # 4 gains of law (21), z
CFG_LAMBDA_PSI = 16  # 2 gains of law (21), ψ
CFG_LIMITS = 18  # cos(max tilt), thrust low [N], thrust high [N], max rate, max slot error, collision distance
CFG_REWARD = 24  # w_p, w_v, w_ψ, w_u, w_T
CFG_DT = 29  # control period [s]
CFG_INV_LIMITS = 30  # 1 / command limits (4)
CFG_WITH_REWARD = 34  # 1.0: compute rewards
CFG_RESIDUAL = 35  # 1.0: residual actions (step_teams)
CFG_RESIDUAL_SCALE = 36  # ρ
CFG_COMMAND_LIMITS = 37  # ℓ (4)
CFG_SUBSTEPS = 41  # RK4 substeps per control period
CFG_SIZE = 42


@njit(cache=True)
def _refresh_team(b, state, previous, nonfinite, ff, ref, lam_xy, cfg, offsets, commands, out):
    (flat, leader_cmd, slot_error, slot_distance, velocity_distance, yaw_error, tilt, flags, termination,
     rewards) = out  # fmt: skip
    agents = state.shape[1]
    n = agents - 1
    m, g, zeta_floor, cos_floor = cfg[0], cfg[4], cfg[8], cfg[9]
    finite = True
    for a in range(agents):
        for j in range(14):
            if not np.isfinite(state[b, a, j]):
                finite = False
    if not finite:  # keep the last finite state of a team that blew up
        for a in range(agents):
            for j in range(14):
                state[b, a, j] = previous[b, a, j]
        nonfinite[b] = True
    cos_max_tilt, thrust_lo, thrust_hi = cfg[CFG_LIMITS], cfg[CFG_LIMITS + 1], cfg[CFG_LIMITS + 2]
    max_rate, max_error, collision = cfg[CFG_LIMITS + 3], cfg[CFG_LIMITS + 4], cfg[CFG_LIMITS + 5]
    for a in range(agents):
        x = state[b, a]
        c1, s1 = np.cos(x[8]), np.sin(x[8])
        c2, s2 = np.cos(x[9]), np.sin(x[9])
        c3, s3 = np.cos(x[10]), np.sin(x[10])
        a0, a1, a2 = c1 * s2 * c3 + s1 * s3, c1 * s2 * s3 - s1 * c3, c1 * c2
        p0, p1, p2 = -s1 * s2 * c3 + c1 * s3, -s1 * s2 * s3 - c1 * c3, -s1 * c2
        t0, t1, t2 = c1 * c2 * c3, c1 * c2 * s3, -c1 * s2
        q0, q1 = -a1, a0
        zm, xm = x[6] / m, x[7] / m
        eta, beta, gamma = x[11], x[12], x[13]
        f = flat[b, a]
        for j in range(6):
            f[j] = x[j]
        f[6], f[7], f[8] = -zm * a0, -zm * a1, -zm * a2 + g
        f[9] = -xm * a0 - zm * (p0 * eta + t0 * beta + q0 * gamma)
        f[10] = -xm * a1 - zm * (p1 * eta + t1 * beta + q1 * gamma)
        f[11] = -xm * a2 - zm * (p2 * eta + t2 * beta)
        f[12], f[13] = x[10], x[13]
        bits = 0
        singular = not (abs(x[6]) >= zeta_floor) or not (abs(c1) >= cos_floor)
        for j in range(14):
            if not np.isfinite(x[j]):
                singular = True
        if singular:
            bits |= SINGULARITY
        cos_tilt = c1 * c2
        if cos_tilt < cos_max_tilt:
            bits |= TILT
        if x[6] < thrust_lo or x[6] > thrust_hi:
            bits |= THRUST
        if max(abs(eta), abs(beta), abs(gamma)) > max_rate:
            bits |= RATE
        tilt[b, a] = np.arccos(min(1.0, max(-1.0, cos_tilt)))
        if nonfinite[b]:
            bits |= NONFINITE
        flags[b, a] = bits
    leader = state[b, n]
    for i in range(n):
        x = state[b, i]
        d2 = 0.0
        v2 = 0.0
        for k in range(3):
            e = x[k] - leader[k] - offsets[i, k]
            slot_error[b, i, k] = e
            d2 += e * e
            v = x[3 + k] - leader[3 + k]
            v2 += v * v
        slot_distance[b, i] = np.sqrt(d2)
        velocity_distance[b, i] = np.sqrt(v2)
        if slot_distance[b, i] > max_error:
            flags[b, i] |= DIVERGENCE
        yaw_error[b, i] = _wrap(x[10] - leader[10])
    if collision > 0.0:
        for i in range(agents):
            for j in range(i + 1, agents):
                d2 = 0.0
                for k in range(3):
                    e = state[b, i, k] - state[b, j, k]
                    d2 += e * e
                if np.sqrt(d2) < collision:
                    flags[b, i] |= COLLISION
                    flags[b, j] |= COLLISION
    team_flags = 0
    for a in range(agents):
        team_flags |= flags[b, a]
    termination[b] = team_flags
    if cfg[CFG_WITH_REWARD] > 0.0:
        wp, wv, wpsi, wu, wt = cfg[CFG_REWARD], cfg[CFG_REWARD + 1], cfg[CFG_REWARD + 2], cfg[CFG_REWARD + 3], cfg[
            CFG_REWARD + 4]  # fmt: skip
        for i in range(n):
            effort = 0.0
            for k in range(4):
                effort += (commands[b, i, k] * cfg[CFG_INV_LIMITS + k]) ** 2
            cost = wp * slot_distance[b, i] + wv * velocity_distance[b, i] + wpsi * abs(yaw_error[b, i]) + wu * effort
            rewards[b, i] = -cfg[CFG_DT] * cost - (wt if team_flags != 0 else 0.0)
    # leader law (21): x/y feed-forward and tracking, z and ψ regulation
    fl = flat[b, n]
    for axis in range(2):
        value = ff[b, axis]
        for k in range(4):
            value -= lam_xy[k] * (fl[3 * k + axis] - ref[b, k, axis])
        leader_cmd[b, axis] = value
    value = -cfg[CFG_LAMBDA_Z] * (fl[2] - cfg[CFG_SETPOINT])
    for k in range(1, 4):
        value -= cfg[CFG_LAMBDA_Z + k] * fl[3 * k + 2]
    leader_cmd[b, 2] = value
    leader_cmd[b, 3] = -(cfg[CFG_LAMBDA_PSI] * (fl[12] - cfg[CFG_SETPOINT + 1]) + cfg[CFG_LAMBDA_PSI + 1] * fl[13])


@njit(cache=True)
def _allocate_refresh(batch, agents):
    n = agents - 1
    return (
        np.empty((batch, agents, 14)),
        np.empty((batch, 4)),
        np.empty((batch, n, 3)),
        np.empty((batch, n)),
        np.empty((batch, n)),
        np.empty((batch, n)),
        np.empty((batch, agents)),
        np.empty((batch, agents), dtype=np.int64),
        np.empty(batch, dtype=np.int64),
        np.zeros((batch, n)),
    )


# Each kernel exists as a serial and a parallel twin: numba's on-disk cache keys a function by
# its name and signature only, so one body compiled twice would load the wrong twin.
@njit(cache=True)
def _refresh_serial(state, previous, nonfinite, ff, ref, lam_xy, cfg, offsets, commands):
    out = _allocate_refresh(state.shape[0], state.shape[1])
    for b in range(state.shape[0]):
        _refresh_team(b, state, previous, nonfinite, ff, ref, lam_xy, cfg, offsets, commands, out)
    return out


@njit(cache=True, parallel=True)
def _refresh_parallel(state, previous, nonfinite, ff, ref, lam_xy, cfg, offsets, commands):
    out = _allocate_refresh(state.shape[0], state.shape[1])
    for b in prange(state.shape[0]):
        _refresh_team(b, state, previous, nonfinite, ff, ref, lam_xy, cfg, offsets, commands, out)
    return out


def refresh_teams(state, previous, nonfinite, ff, ref, lam_xy, cfg, offsets, commands):
    """Derived quantities of B teams in one call; see the module docstring.

    Args:
        state: (B, A, 14) new states (A = N + 1, leader last), rolled back in place where a
            team is not finite.
        previous: (B, A, 14) the states before the step.
        nonfinite: (B,) bool, updated in place.
        ff, ref, lam_xy: the leader reference's terms, (B, 2), (B, 4, 2), (4,).
        cfg: (CFG_SIZE,) configuration vector (see the ``CFG_*`` offsets).
        offsets: (N, 3) formation slots.
        commands: (B, N, 4) the followers' applied commands (for the effort term).

    Returns:
        ``(flat, leader_command, slot_error, slot_distance, velocity_distance, yaw_error, tilt,
        flags, termination, rewards)`` with the shapes of
        :class:`quadform_env.team.StepQuantities`; rewards (B, N) are zero unless enabled.
    """
    batch, agents = state.shape[0], state.shape[1]
    kernel = _refresh_parallel if batch > 1 and batch * agents >= PARALLEL_THRESHOLD else _refresh_serial
    return kernel(state, previous, nonfinite, ff, ref, lam_xy, cfg, offsets, commands)


@njit(cache=True)
def _observe_team(
    b, flat, follower_cmds, leader_cmd, index, weight, access, offsets, alpha_p, alpha_psi, law, obs, baseline
):  # fmt: skip
    n, degree = index.shape[0], index.shape[1]
    leader = flat[b, n]
    for i in range(n):
        o = obs[b, i]
        own = flat[b, i]
        for j in range(14):
            o[j] = own[j]
        for j in range(4):
            o[14 + j] = follower_cmds[b, i, j]
        consensus = np.zeros(14)  # C_i of every flat quantity
        feed = np.zeros(4)
        h = access[i]
        k_norm = h
        base = 18  # leader slot
        if h > 0.0:
            o[base], o[base + 1] = 1.0, h
            for j in range(14):
                rel = leader[j] - (own[j] - offsets[i, j]) if j < 3 else leader[j] - own[j]
                o[base + 2 + j] = rel
                consensus[j] -= h * rel
            for j in range(4):
                o[base + 16 + j] = leader_cmd[b, j]
                feed[j] += h * leader_cmd[b, j]
        else:
            for j in range(20):
                o[base + j] = 0.0
        for s in range(degree):
            base = 38 + 20 * s
            w = weight[i, s]
            if w > 0.0:
                other = flat[b, index[i, s]]
                o[base], o[base + 1] = 1.0, w
                for j in range(14):
                    if j < 3:
                        rel = (other[j] - offsets[index[i, s], j]) - (own[j] - offsets[i, j])
                    else:
                        rel = other[j] - own[j]
                    o[base + 2 + j] = rel
                    consensus[j] -= w * rel
                for j in range(4):
                    o[base + 16 + j] = follower_cmds[b, index[i, s], j]
                    feed[j] += w * follower_cmds[b, index[i, s], j]
                k_norm += w
            else:
                for j in range(20):
                    o[base + j] = 0.0
        if law != NO_BASELINE:
            for axis in range(3):
                fb = 0.0
                for k in range(4):
                    fb -= alpha_p[k] * consensus[3 * k + axis]
                if law == FEEDFORWARD:
                    baseline[b, i, axis] = (fb + feed[axis]) / k_norm
                else:
                    baseline[b, i, axis] = fb / k_norm
            fb = -(alpha_psi[0] * consensus[12] + alpha_psi[1] * consensus[13])
            if law == FEEDFORWARD:
                baseline[b, i, 3] = (fb + feed[3]) / k_norm
            else:  # eq. (10): H s²_L + Σ a s²_j = K s²_i − C_i(s²)
                baseline[b, i, 3] = (fb + k_norm * own[13] - consensus[13]) / k_norm


@njit(cache=True)
def _observe_serial(flat, follower_cmds, leader_cmd, index, weight, access, offsets, alpha_p, alpha_psi, law, obs,
                    baseline):  # fmt: skip
    for b in range(flat.shape[0]):
        _observe_team(b, flat, follower_cmds, leader_cmd, index, weight, access, offsets, alpha_p, alpha_psi, law,
                      obs, baseline)  # fmt: skip


@njit(cache=True, parallel=True)
def _observe_parallel(flat, follower_cmds, leader_cmd, index, weight, access, offsets, alpha_p, alpha_psi, law, obs,
                      baseline):  # fmt: skip
    for b in prange(flat.shape[0]):
        _observe_team(b, flat, follower_cmds, leader_cmd, index, weight, access, offsets, alpha_p, alpha_psi, law,
                      obs, baseline)  # fmt: skip


def observe_teams(flat, follower_cmds, leader_cmd, topology, offsets, gains, law: int = NO_BASELINE):
    """Observations (B, N, 18 + 20 (M + 1)) of B teams and, if ``law`` is
    :data:`FEEDFORWARD` or :data:`PRINTED`, that law's command (B, N, 4) (else ``None``)."""
    batch, agents = flat.shape[0], flat.shape[1]
    degree = topology.neighbour_index.shape[1]
    obs = np.empty((batch, agents - 1, 38 + 20 * degree))
    baseline = np.empty((batch, agents - 1, 4)) if law != NO_BASELINE else np.empty((1, 1, 4))
    kernel = _observe_parallel if batch > 1 and batch * agents >= PARALLEL_THRESHOLD else _observe_serial
    kernel(
        flat, follower_cmds, leader_cmd, topology.neighbour_index, topology.neighbour_weight, topology.leader_access,
        offsets, np.asarray(gains.position), np.asarray(gains.yaw), law, obs, baseline,
    )  # fmt: skip
    return obs, (baseline if law != NO_BASELINE else None)


# ------------------------------------------------------------------------- whole step
@njit(cache=True)
def _apply_actions(b, actions, baseline, leader_cmd, cfg, follower_cmds, effort, commands):
    """Commands of team b from its normalised actions (see quadform_env.task), into the
    followers' commands, their own part (effort) and the physics' command rows."""
    n = actions.shape[1]
    agents = n + 1
    residual = cfg[CFG_RESIDUAL] > 0.0
    for i in range(n):
        for k in range(4):
            a = min(1.0, max(-1.0, actions[b, i, k]))
            limit = cfg[CFG_COMMAND_LIMITS + k]
            if residual:
                value = min(limit, max(-limit, baseline[b, i, k] + a * (cfg[CFG_RESIDUAL_SCALE] * limit)))
                effort[b, i, k] = value - baseline[b, i, k]
            else:
                value = a * limit
                effort[b, i, k] = value
            follower_cmds[b, i, k] = value
            commands[b * agents + i, k] = value
    for k in range(4):
        commands[b * agents + n, k] = leader_cmd[b, k]


@njit(cache=True)
def _step_serial(
    state,
    previous,
    nonfinite,
    actions,
    follower_cmds,
    effort,
    leader_cmd,
    baseline,
    ff,
    ref,
    lam_xy,
    cfg,
    offsets,
    index,
    weight,
    access,
    alpha_p,
    alpha_psi,
    law,
    out,
    obs,
):
    batch, agents = state.shape[0], state.shape[1]
    commands = np.empty((batch * agents, 4))
    for b in range(batch):
        _apply_actions(b, actions, baseline, leader_cmd, cfg, follower_cmds, effort, commands)
    previous[:] = state
    flat_states = state.reshape(batch * agents, 14)
    n_total = batch * agents
    scratch = np.empty((8, 14, min(n_total, BLOCK)))
    for start in range(0, n_total, BLOCK):
        _rk4_block(
            flat_states, commands, start, min(n_total, start + BLOCK), cfg[CFG_DT], int(cfg[CFG_SUBSTEPS]), cfg, scratch
        )
    for b in range(batch):
        _refresh_team(b, state, previous, nonfinite, ff, ref, lam_xy, cfg, offsets, effort, out)
        _observe_team(
            b, out[0], follower_cmds, leader_cmd, index, weight, access, offsets, alpha_p, alpha_psi, law, obs, baseline
        )


@njit(cache=True, parallel=True)
def _step_parallel(
    state,
    previous,
    nonfinite,
    actions,
    follower_cmds,
    effort,
    leader_cmd,
    baseline,
    ff,
    ref,
    lam_xy,
    cfg,
    offsets,
    index,
    weight,
    access,
    alpha_p,
    alpha_psi,
    law,
    out,
    obs,
):
    batch, agents = state.shape[0], state.shape[1]
    commands = np.empty((batch * agents, 4))
    for b in prange(batch):
        _apply_actions(b, actions, baseline, leader_cmd, cfg, follower_cmds, effort, commands)
    previous[:] = state
    flat_states = state.reshape(batch * agents, 14)
    n_total = batch * agents
    blocks = (n_total + BLOCK - 1) // BLOCK
    for block in prange(blocks):
        scratch = np.empty((8, 14, BLOCK))
        _rk4_block(
            flat_states,
            commands,
            block * BLOCK,
            min(n_total, (block + 1) * BLOCK),
            cfg[CFG_DT],
            int(cfg[CFG_SUBSTEPS]),
            cfg,
            scratch,
        )
    for b in prange(batch):
        _refresh_team(b, state, previous, nonfinite, ff, ref, lam_xy, cfg, offsets, effort, out)
        _observe_team(
            b, out[0], follower_cmds, leader_cmd, index, weight, access, offsets, alpha_p, alpha_psi, law, obs, baseline
        )


def step_teams(
    state,
    previous,
    nonfinite,
    actions,
    follower_cmds,
    effort,
    leader_cmd,
    baseline,
    ff,
    ref,
    lam_xy,
    cfg,
    offsets,
    topology,
    alpha_p,
    alpha_psi,
    law,
    outputs,
    obs,
):
    """One whole control step of B teams in one compiled call, in place.

    From the normalised actions (B, N, 4) to the commands (snap or residual mode, per
    ``cfg``), the RK4 step of all B (N + 1) quadrotors in ``state``, the derived quantities
    and rewards into ``outputs`` (the arrays :func:`refresh_teams` returns, in its order) and
    the observations and residual ``baseline`` into ``obs`` (B, N, D). ``previous`` and
    ``effort`` are scratch buffers shaped like ``state`` and ``follower_cmds``. Same numbers as
    the numpy path.
    """
    batch, agents = state.shape[0], state.shape[1]
    kernel = _step_parallel if batch * agents >= PARALLEL_THRESHOLD else _step_serial
    kernel(
        state,
        previous,
        nonfinite,
        actions,
        follower_cmds,
        effort,
        leader_cmd,
        baseline,
        ff,
        ref,
        lam_xy,
        cfg,
        offsets,
        topology.neighbour_index,
        topology.neighbour_weight,
        topology.leader_access,
        alpha_p,
        alpha_psi,
        law,
        outputs,
        obs,
    )
