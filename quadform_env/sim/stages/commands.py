r"""Stage 1, actions → commands: the virtual inputs r (B, N, 4) the followers apply this step.

Each follower sends a ∈ [−1, 1]⁴, clipped elementwise to that box, then scaled by the limits
ℓ = (s_max, s_max, s_max, ψ̈_max) [m/s⁴, rad/s²]:

- :data:`SNAP`: r = ℓ ⊙ a (the virtual input itself); its own part is r;
- :data:`RESIDUAL`: r = sat_ℓ(r_base + ρ ℓ ⊙ a), with r_base the baseline law's command on the
  same observation and sat_ℓ clipping each component to ±ℓ; its own part is r − r_base;
- :data:`DIRECT`: the "actions" are the commands themselves (the direct simulation of a law).

The leader's row of the commands (law (21)) was written by the previous step's
:mod:`~quadform_env.sim.stages.errors` stage.
"""

from __future__ import annotations

import numpy as np

from quadform_env._numba import njit
from quadform_env.physics import layout as L

DIRECT, SNAP, RESIDUAL = 0, 1, 2
#: Mode codes of the action modes a task offers.
ACTION_MODE_CODES = {"snap": SNAP, "residual": RESIDUAL}


def commands_numpy(actions: np.ndarray, mode: int, arrays, settings: np.ndarray) -> None:
    """numpy twin of :func:`commands_team` for all B teams; ``actions`` (B, N, 4)."""
    record = settings[0]["actions"]
    limits = record["limits"]
    n = arrays.own_part.shape[1]
    if mode == DIRECT:
        commands = own = actions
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


@njit
def commands_team(b, actions, mode, arrays, settings):
    """Commands of team ``b`` from its actions (B, N, 4) in ``mode`` (:data:`DIRECT`,
    :data:`SNAP` or :data:`RESIDUAL`), into ``arrays.commands`` and ``arrays.own_part``
    (numpy twin: :func:`commands_numpy`)."""
    s = settings[0].actions
    n = arrays.own_part.shape[1]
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
