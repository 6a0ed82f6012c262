"""``formation_v0``: the PettingZoo formation environment, version 0.

``parallel_env(**kwargs)`` is the native parallel environment, ``env(**kwargs)`` its AEC
view through PettingZoo's conversion, ``raw_env`` the unwrapped parallel class. See
:class:`quadform_env.envs.FormationParallelEnv` for the documentation.
"""

from __future__ import annotations

from pettingzoo.utils import parallel_to_aec, wrappers

from quadform_env.envs.parallel import FormationParallelEnv

raw_env = FormationParallelEnv


def parallel_env(**kwargs) -> FormationParallelEnv:
    """The parallel environment (see :class:`~quadform_env.envs.FormationParallelEnv`)."""
    return FormationParallelEnv(**kwargs)


def env(**kwargs):
    """The AEC environment: the parallel one converted, with PettingZoo's order checks."""
    return wrappers.OrderEnforcingWrapper(parallel_to_aec(FormationParallelEnv(**kwargs)))


__doc__ += "\n\n" + (FormationParallelEnv.__doc__ or "")
