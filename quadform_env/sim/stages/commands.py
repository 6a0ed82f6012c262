r"""Stage 1, actions → commands: the virtual inputs r (B, N, 4) the followers apply this step.

Each follower sends a ∈ [−1, 1]⁴, clipped elementwise to that box, then scaled by the limits
ℓ = (s_max, s_max, s_max, ψ̈_max) [m/s⁴, rad/s²]:

- :data:`SNAP`: r = ℓ ⊙ a (the virtual input itself); its own part is r;
- :data:`RESIDUAL`: r = sat_ℓ(r_base + ρ ℓ ⊙ a), with r_base the baseline law's command on the
  same observation and sat_ℓ clipping each component to ±ℓ; its own part is r − r_base;
- :data:`GAINS`: a ∈ [−1, 1]⁶ scales the law's gains by factors on a log scale inside the box
  [low_k, high_k] ∋ 1 (``gain_box``): f_k = high_k^{a_k} for a_k ≥ 0 and low_k^{−a_k} for a_k < 0;
  f₁ … f₄ multiply α_p¹ … α_p⁴ (all three axes alike), f₅, f₆ multiply α_ψ¹, α_ψ²;
  r = sat_ℓ(T₀ + Σ_k f_k T_k) with T the law's terms of this follower
  (:func:`~quadform_env.control.kernels.consensus_law_terms`); a = 0 is the law; its own part
  is r (the whole command, as in ``snap`` mode);
- :data:`SETPOINT`: a ∈ [−1, 1]¹⁰ moves the follower's own slot by δp = Δp a₁…₃ [m] and adds
  velocity and acceleration feed-forward δv = Δv a₄…₆ [m/s], δa = Δa a₇…₉ [m/s²] and a heading
  offset δψ = Δψ a₁₀ [rad], before the law: C_i(S¹) → C_i(S¹) − K_i δp (and S², S³, s¹ alike),
  which gives r = sat_ℓ(r_base + α_p¹ δp + α_p² δv + α_p³ δa, r⁴_base + α_ψ¹ δψ); its own part is r;
- :data:`DIRECT`: the "actions" are the commands themselves (the direct simulation of a law).

The leader's row of the commands (law (21)) was written by the previous step's
:mod:`~quadform_env.sim.stages.errors` stage.
"""

from __future__ import annotations

import numpy as np

from quadform_env._numba import COMPILED_ONLY, njit
from quadform_env.physics import layout as L

DIRECT, SNAP, RESIDUAL, GAINS, SETPOINT = 0, 1, 2, 3, 4
#: Mode codes of the action modes a task offers.
ACTION_MODE_CODES = {"snap": SNAP, "residual": RESIDUAL, "gains": GAINS, "setpoint": SETPOINT}
#: Entries of one follower's action in each mode.
ACTION_SIZES = {"snap": 4, "residual": 4, "gains": 6, "setpoint": 10}


def commands_numpy(actions: np.ndarray, mode: int, arrays, settings: np.ndarray) -> None:
    """numpy twin of :func:`commands_team` for all B teams; ``actions`` (B, N, 4)."""
    record = settings[0]["actions"]
    limits = record["limits"]
    n = arrays.own_part.shape[1]
    if mode == DIRECT:
        commands = own = actions
    elif mode in (GAINS, SETPOINT):
        clipped = np.minimum(np.maximum(actions, -1.0), 1.0)
        if mode == GAINS:
            factors = np.exp(clipped * np.where(clipped >= 0.0, record["gain_log_high"], -record["gain_log_low"]))
            terms = arrays.law_terms
            raw = terms[..., 0, :].copy()
            raw[..., :3] += np.einsum("bnk,bnkj->bnj", factors[..., :4], terms[..., 1:, :3])
            raw[..., 3] += factors[..., 4] * terms[..., 1, 3] + factors[..., 5] * terms[..., 2, 3]
        else:
            law = settings[0]["law"]
            alpha_p, alpha_psi = law["alpha_p"], law["alpha_psi"]
            offsets = clipped * np.repeat(record["setpoint_bounds"], [3, 3, 3, 1])
            raw = arrays.baseline.copy()
            raw[..., :3] += alpha_p[0] * offsets[..., 0:3] + alpha_p[1] * offsets[..., 3:6]
            raw[..., :3] += alpha_p[2] * offsets[..., 6:9]
            raw[..., 3] += alpha_psi[0] * offsets[..., 9]
        commands = own = np.minimum(np.maximum(raw, -limits), limits)
    else:
        clipped = np.minimum(np.maximum(actions, -1.0), 1.0)
        if mode == SNAP:
            commands = own = clipped * limits
        else:
            base = arrays.baseline
            commands = np.minimum(np.maximum(base + clipped * (record["residual_scale"] * limits), -limits), limits)
            own = commands - base
    arrays.commands[:, :n] = commands
    arrays.own_part[:] = own


@njit(**COMPILED_ONLY)
def commands_teams(lo, hi, actions, mode, arrays, settings):
    """Commands of teams ``lo`` … ``hi − 1`` from their actions (B, N, 4) in ``mode``
    (:data:`DIRECT`, :data:`SNAP` or :data:`RESIDUAL`; :data:`GAINS` and :data:`SETPOINT` go to
    :func:`_law_action_teams`), into ``arrays.commands`` and ``arrays.own_part`` (numpy twin:
    :func:`commands_numpy`), one call per range of teams (see
    :func:`~quadform_env.sim.stages.health.health_teams`)."""
    if mode == GAINS or mode == SETPOINT:
        _law_action_teams(lo, hi, actions, mode, arrays, settings)
        return
    s = settings[0].actions
    n = arrays.own_part.shape[1]
    for b in range(lo, hi):
        for i in range(n):
            for k in range(L.INPUT_DIM):
                if mode == DIRECT:
                    value = actions[b, i, k]
                    own = value
                else:
                    a = min(1.0, max(-1.0, actions[b, i, k]))
                    limit = s.limits[k]
                    if mode == RESIDUAL:
                        base = arrays.baseline[b, i, k]
                        value = min(limit, max(-limit, base + a * (s.residual_scale * limit)))
                        own = value - base
                    else:
                        value = a * limit
                        own = value
                arrays.commands[b, i, k] = value
                arrays.own_part[b, i, k] = own


@njit(**COMPILED_ONLY)
def _law_action_teams(lo, hi, actions, mode, arrays, settings):
    """The :data:`GAINS` and :data:`SETPOINT` modes of teams ``lo`` … ``hi − 1`` (module docstring)."""
    s, law = settings[0].actions, settings[0].law
    n = arrays.own_part.shape[1]
    raw = np.empty(L.INPUT_DIM)
    for b in range(lo, hi):
        for i in range(n):
            if mode == GAINS:
                terms = arrays.law_terms
                for j in range(L.INPUT_DIM):
                    raw[j] = terms[b, i, 0, j]
                for k in range(6):
                    a = min(1.0, max(-1.0, actions[b, i, k]))
                    f = np.exp(a * s.gain_log_high[k]) if a >= 0.0 else np.exp(-a * s.gain_log_low[k])
                    if k < 4:
                        for axis in range(3):
                            raw[axis] += f * terms[b, i, k + 1, axis]
                    else:
                        raw[3] += f * terms[b, i, k - 3, 3]
            else:
                for j in range(L.INPUT_DIM):
                    raw[j] = arrays.baseline[b, i, j]
                for level in range(3):
                    bound = s.setpoint_bounds[level]
                    for axis in range(3):
                        offset = bound * min(1.0, max(-1.0, actions[b, i, 3 * level + axis]))
                        raw[axis] += law.alpha_p[level] * offset
                raw[3] += law.alpha_psi[0] * s.setpoint_bounds[3] * min(1.0, max(-1.0, actions[b, i, 9]))
            for j in range(L.INPUT_DIM):
                limit = s.limits[j]
                value = min(limit, max(-limit, raw[j]))
                arrays.commands[b, i, j] = value
                arrays.own_part[b, i, j] = value
