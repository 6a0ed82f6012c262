"""Environment ids, registered with string entry points on ``import quadform_env``."""

from __future__ import annotations

import warnings

PETTINGZOO_ID = "quadform/formation-v0"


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


def register_all() -> None:
    register_pettingzoo()
