"""Environment ids, registered with string entry points on ``import quadform_env``.

Gymnasium (``gymnasium.make`` / ``gymnasium.make_vec``):

===============================  ===============================================
id                               what
===============================  ===============================================
``quadform/Formation-v0``        default training task, snap actions
``quadform/FormationResidual-v0`` training task, actions added to the baseline's
``quadform/FormationPaper-v0``   the paper's section V scenario (100 s)
===============================  ===============================================

Each has a ``vector_entry_point``: ``gymnasium.make_vec(id, num_envs=B)`` steps B teams
natively. PettingZoo (``pettingzoo.make("parallel" | "aec", "quadform/formation-v0")``).
"""

from __future__ import annotations

import warnings

PETTINGZOO_ID = "quadform/formation-v0"

GYMNASIUM_IDS = {
    "quadform/Formation-v0": {},
    "quadform/FormationResidual-v0": {"action_mode": "residual"},
    "quadform/FormationPaper-v0": {"scenario": "paper"},
}


def register_pettingzoo() -> None:
    """``pettingzoo.make("parallel" | "aec", "quadform/formation-v0")`` (PettingZoo ≥ 1.27)."""
    import pettingzoo

    register = getattr(pettingzoo, "register", None)
    if register is None:  # older PettingZoo: no registry, use quadform_env.formation_v0 directly
        return
    with warnings.catch_warnings():  # re-imports re-register the same ids
        warnings.simplefilter("ignore")
        register("parallel", PETTINGZOO_ID, entry_point="quadform_env.formation_v0:parallel_env")
        register("aec", PETTINGZOO_ID, entry_point="quadform_env.formation_v0:env")


def register_gymnasium() -> None:
    import gymnasium

    for env_id, kwargs in GYMNASIUM_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="quadform_env.envs.gym_team:FormationTeamEnv",
            vector_entry_point="quadform_env.envs.vector:FormationVectorEnv",
            kwargs=dict(kwargs),
        )


def register_all() -> None:
    register_pettingzoo()
    register_gymnasium()
