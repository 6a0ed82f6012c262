"""Environment ids, registered with Gymnasium and PettingZoo without importing them early.

Gymnasium (``gymnasium.make`` / ``gymnasium.make_vec``):

===========================================  ==============================================
id                                           what
===========================================  ==============================================
``quadform/Formation-v0``                    default training task, snap actions
``quadform/FormationResidual-v0``            training task, actions added to the baseline's
``quadform/FormationPaper-v0``               the paper's section V scenario (100 s)
``quadform/FormationRobust-v0``              training task in the robust world: the nominal
                                             world or one preset of
                                             :mod:`quadform_env.disturbances` per episode
``quadform/FormationRobustResidual-v0``      its residual twin
``quadform/FormationGains-v0``               training task, actions scale the law's gains
                                             inside the certified ``learning`` box (6 per
                                             follower, :data:`~quadform_env.control.gain_box.LEARNING_GAIN_BOX`); the
                                             leader flies one of five references per episode
                                             (``leader_reference="random"``)
``quadform/FormationSetpoint-v0``            the same, actions offset slot, velocity,
                                             acceleration and heading before the law (10)
``quadform/FormationRobustGains-v0``         the gains task in the robust world (one preset
                                             per episode) with random references
``quadform/FormationRobustSetpoint-v0``      its setpoint twin
``quadform/FormationObstacles-v0``           training task among obstacles: one layout of
                                             :mod:`quadform_env.sim.obstacles` (forest, gate,
                                             crossing) per episode, with its leader path
``quadform/FormationObstaclesResidual-v0``   its residual twin
===========================================  ==============================================

Each has a ``vector_entry_point``: ``gymnasium.make_vec(id, num_envs=B)`` steps B teams
natively. PettingZoo (≥ 1.27): ``pettingzoo.make("parallel" | "aec", "quadform/formation-v0")``.

``import quadform_env`` stays light (``import quadform_env.physics`` imports neither
library). The ids are registered once both ``quadform_env`` and the library are imported, in
either order: at once when the library is already imported, otherwise right after its own
import finishes, by a finder on ``sys.meta_path`` (:func:`install`). Entry points are strings,
so registering imports nothing of ours.
"""

from __future__ import annotations

import importlib.abc
import sys
import warnings

PETTINGZOO_ID = "quadform/formation-v0"

GYMNASIUM_IDS = {
    "quadform/Formation-v0": {},
    "quadform/FormationResidual-v0": {"action_mode": "residual"},
    "quadform/FormationPaper-v0": {"scenario": "paper"},
    "quadform/FormationRobust-v0": {"disturbances": "robust"},
    "quadform/FormationRobustResidual-v0": {"disturbances": "robust", "action_mode": "residual"},
    "quadform/FormationGains-v0": {"action_mode": "gains", "leader_reference": "random", "gain_box": "learning"},
    "quadform/FormationSetpoint-v0": {"action_mode": "setpoint", "leader_reference": "random"},
    "quadform/FormationRobustGains-v0": {
        "action_mode": "gains",
        "leader_reference": "random",
        "disturbances": "robust",
        "gain_box": "learning",
    },
    "quadform/FormationRobustSetpoint-v0": {
        "action_mode": "setpoint",
        "leader_reference": "random",
        "disturbances": "robust",
    },
    "quadform/FormationObstacles-v0": {"obstacles": "mixed"},
    "quadform/FormationObstaclesResidual-v0": {"obstacles": "mixed", "action_mode": "residual"},
}


def register_pettingzoo() -> None:
    """Register ``quadform/formation-v0`` (parallel and AEC) with PettingZoo's registry."""
    import pettingzoo

    register = getattr(pettingzoo, "register", None)
    if register is None:  # older PettingZoo: no registry, use quadform_env.formation_v0 directly
        return
    with warnings.catch_warnings():  # re-imports re-register the same ids
        warnings.simplefilter("ignore")
        register("parallel", PETTINGZOO_ID, entry_point="quadform_env.formation_v0:parallel_env")
        register("aec", PETTINGZOO_ID, entry_point="quadform_env.formation_v0:env")


def register_gymnasium() -> None:
    """Register :data:`GYMNASIUM_IDS` with Gymnasium (each with a native vector entry point)."""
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


_REGISTER = {"gymnasium": register_gymnasium, "pettingzoo": register_pettingzoo}


class _RegisteringLoader(importlib.abc.Loader):
    """Runs the library's own loader, then registers our ids with it."""

    def __init__(self, loader, library: str) -> None:
        self._loader = loader
        self._library = library

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module) -> None:
        module.__loader__ = module.__spec__.loader = self._loader
        self._loader.exec_module(module)
        _REGISTER[self._library]()
        for finder in sys.meta_path:
            if isinstance(finder, _AfterImportFinder):
                finder.pending.discard(self._library)


class _AfterImportFinder(importlib.abc.MetaPathFinder):
    """Finds nothing itself: it wraps the loader of a pending library on its first import."""

    def __init__(self) -> None:
        self.pending = set(_REGISTER)

    def find_spec(self, name, path, target=None):
        # pending until the library has really been imported: importlib.util.find_spec() (as
        # torchrl calls it to probe for PettingZoo) asks for a spec without executing it
        if name not in self.pending or name in sys.modules:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None:
                if spec.loader is not None:
                    spec.loader = _RegisteringLoader(spec.loader, name)
                return spec
        return None


def install() -> None:
    """Register with the libraries already imported; wait for the others (idempotent)."""
    finder = next((f for f in sys.meta_path if isinstance(f, _AfterImportFinder)), None)
    if finder is None:
        finder = _AfterImportFinder()
        sys.meta_path.insert(0, finder)
    for library in list(finder.pending):
        if library in sys.modules:
            finder.pending.discard(library)
            _REGISTER[library]()
