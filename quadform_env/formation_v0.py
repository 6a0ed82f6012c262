"""``formation_v0``: the PettingZoo formation environment, version 0.

``parallel_env(**kwargs)`` is the native parallel environment, ``env(**kwargs)`` its AEC
view through PettingZoo's conversion, ``raw_env`` the unwrapped parallel class. See
:class:`quadform_env.envs.FormationParallelEnv` for the documentation.
"""

from __future__ import annotations

from pettingzoo.utils import parallel_to_aec, wrappers

from quadform_env.envs.parallel import FormationParallelEnv

raw_env = FormationParallelEnv


class _CheckActionsAtTurn(wrappers.BaseWrapper):
    """Checks each action at its own agent's turn (PettingZoo's conversion only hands them to
    the parallel env at the last agent's turn): a bad action raises at once, naming its agent,
    and leaves the environment as it was."""

    def __init__(self, env, parallel: FormationParallelEnv) -> None:
        super().__init__(env)
        self._parallel = parallel

    def step(self, action) -> None:
        agent = self.agent_selection
        if not (self.terminations.get(agent) or self.truncations.get(agent)):
            self._parallel.check_action(agent, action)
        self.env.step(action)


def parallel_env(**kwargs) -> FormationParallelEnv:
    """The parallel environment (see :class:`~quadform_env.envs.FormationParallelEnv`)."""
    return FormationParallelEnv(**kwargs)


def env(**kwargs):
    """The AEC environment: the parallel one converted, with PettingZoo's order checks."""
    parallel = FormationParallelEnv(**kwargs)
    return wrappers.OrderEnforcingWrapper(_CheckActionsAtTurn(parallel_to_aec(parallel), parallel))


__doc__ += "\n\n" + (FormationParallelEnv.__doc__ or "")
