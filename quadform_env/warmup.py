"""Compile every kernel ahead of time (``quadform warmup``), so that no first step waits on numba.

The environments' step is one compiled call (the fused step of
:mod:`quadform_env.sim.engine`), specialised by numba for the types of its arguments: the form
(serial, or threaded from :data:`~quadform_env._numba.PARALLEL_THRESHOLD` quadrotors per call)
and the dtype of the observations (float32, what the adapters return, or float64, the task's
default). The nominal world has a step of its own; every world of built-in effects (each
disturbance preset of :mod:`quadform_env.disturbances`, the ``robust`` mixture, any list of
built-in effects) shares one, so the default plan (:func:`plan`) compiles the nominal world's
and the ``robust`` world's, one item per form and dtype; naming more worlds checks that they
find the shared step compiled. The plan also holds the standalone RK4 kernels of
:mod:`quadform_env.physics` (``step_kernel``, float64 and float32, serial and threaded) and the
finiteness check every adapter runs on its actions (float32 and float64), and the kernels of
the worlds with obstacles: the obstacle passes (:mod:`quadform_env.sim.obstacles`) and the CBF
filter's rows and QP (:mod:`baselines.safety`, :mod:`quadform_env.control.cbf`).

Each item runs what a user's first call runs: a :class:`~quadform_env.envs.vector.FormationVectorEnv`
of enough teams for the form is reset and stepped once with zero actions (the physics items
call ``step_kernel``). numba keeps what it compiles in its on-disk cache, so the environments
of every later process load it (about a second) instead of compiling it (20–60 s per item on 2
cores); a second warm-up compiles nothing and reports every item as taken from the cache.
Whether an item compiled is numba's own account: the ``numba:compile`` events it fired
(:class:`~quadform_env._first_compile.CompileCounter`).

Without a warm-up, the first compile of a process prints one line on stderr (what compiles,
about how long, that it happens once per machine, and where the cache is;
``QUADFORM_QUIET_COMPILE=1`` silences it): see :mod:`quadform_env._first_compile`.

Teams of more than :data:`~quadform_env.sim.engine.PIECE_AGENTS` agents run another form of the
step; the world ``large-teams`` (not in the default plan) compiles it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from quadform_env._first_compile import CompileCounter, cache_location, silenced
from quadform_env.disturbances import PRESETS

#: The worlds a plan may name: the nominal one, each preset, the robust mixture.
WORLDS = ("nominal", *PRESETS, "robust")
#: The default plan's worlds: the nominal step, and the one every world of built-in effects shares.
DEFAULT_WORLDS = ("nominal", "robust")
#: Worlds compiled only when asked for: the nominal step of teams above the piece size.
EXTRA_WORLDS = ("large-teams",)
FORMS = ("serial", "threaded")
OBSERVATION_DTYPES = ("float32", "float64")
PHYSICS_DTYPES = ("float64", "float32")
#: Followers of a ``large-teams`` item: one more agent than a piece holds (with the leader).
LARGE_TEAM_FOLLOWERS = 256


@dataclass(frozen=True)
class Item:
    """One kernel specialisation to compile: ``kind`` ``env`` (the fused step of ``world`` in
    ``form`` with ``dtype`` observations), ``physics`` (``step_kernel`` on ``dtype`` states in
    ``form``), ``safety`` (the obstacle passes, the CBF filter's rows and its QP) or ``checks``
    (the finiteness check of float32 and float64 actions)."""

    kind: str
    world: str = ""
    form: str = ""
    dtype: str = ""

    @property
    def label(self) -> str:
        if self.kind == "env":
            return f"{self.world} world, {self.form}, {self.dtype} observations"
        if self.kind == "physics":
            return f"physics RK4 kernel, {self.form}, {self.dtype} states"
        if self.kind == "safety":
            return "obstacle passes and the CBF filter (rows and QP)"
        return "finiteness check of actions, float32 and float64"


@dataclass(frozen=True)
class Outcome:
    """What warming ``item`` did: ``compilations`` numba started (0: everything came from the
    cache or was already loaded in this process) in ``seconds`` of wall time."""

    item: Item
    compilations: int
    seconds: float

    @property
    def compiled(self) -> bool:
        return self.compilations > 0


def plan(
    worlds: Sequence[str] = DEFAULT_WORLDS,
    forms: Sequence[str] = FORMS,
    observations: Sequence[str] = OBSERVATION_DTYPES,
    physics: bool = True,
    safety: bool = True,
) -> list[Item]:
    """The items of a warm-up, in order (see the module docstring); every name is checked."""
    _check_names(worlds, WORLDS + EXTRA_WORLDS, "worlds")
    _check_names(forms, FORMS, "forms")
    _check_names(observations, OBSERVATION_DTYPES, "observations")
    items = [Item("env", w, f, d) for w in _unique(worlds) for f in _unique(forms) for d in _unique(observations)]
    if physics:
        items += [Item("physics", "", f, d) for d in PHYSICS_DTYPES for f in _unique(forms)]
    if safety:
        items.append(Item("safety"))
    items.append(Item("checks"))
    return items


def _unique(names: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(names))


def _check_names(names: Sequence[str], valid: Sequence[str], what: str) -> None:
    if isinstance(names, str):
        raise TypeError(f"{what} must be a list of names, got the string {names!r}")
    if not names:
        raise ValueError(f"{what} must name at least one of {list(valid)}")
    unknown = [name for name in names if name not in valid]
    if unknown:
        raise ValueError(f"unknown {what} {unknown}; choose from {list(valid)}")


def _teams_for(form: str, agents: int) -> int:
    """Teams of ``agents`` agents whose step runs in ``form``."""
    from quadform_env._numba import PARALLEL_THRESHOLD

    return 1 if form == "serial" else max(1, math.ceil(PARALLEL_THRESHOLD / agents))


def _run_env(item: Item) -> None:
    from quadform_env.envs.vector import FormationVectorEnv

    options = {"observation_dtype": item.dtype}
    if item.world == "large-teams":
        options["num_followers"] = LARGE_TEAM_FOLLOWERS
        options["topology"] = "ring"
        options["formation"] = "grid"  # slots 1 m apart (a circle of 256 would collide)
    elif item.world != "nominal":
        options["disturbances"] = item.world
    probe = FormationVectorEnv(num_envs=1, **options)
    agents = probe.task.num_followers + 1
    env = probe if item.form == "serial" else FormationVectorEnv(num_envs=_teams_for(item.form, agents), **options)
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    env.close()


def _run_physics(item: Item) -> None:
    from quadform_env.physics import QuadrotorParams
    from quadform_env.physics.kernel import step_kernel

    dtype = np.dtype(item.dtype).type
    count = _teams_for(item.form, 1)
    states = np.zeros((count, 14), dtype=dtype)
    states[:, 2] = -1.0  # hovering 1 m up (z down)
    commands = np.zeros((count, 4), dtype=dtype)
    step_kernel(states, commands, 0.01, QuadrotorParams())


def _run_safety(item: Item) -> None:
    from baselines.safety import CBFFilter
    from quadform_env.task.config import build_task

    task = build_task(obstacles="gate")
    obs = task.reset(seed=0)
    actions, _ = CBFFilter(task=task).predict(obs.reshape(-1, obs.shape[-1]))
    task.step(actions.reshape(task.batch_size, task.num_followers, 4))


def _run_checks(item: Item) -> None:
    from quadform_env.task.task import all_finite

    for dtype in (np.float32, np.float64):
        if not all_finite(np.zeros(4, dtype=dtype)):
            raise RuntimeError(f"the finiteness check rejected zeros of {np.dtype(dtype).name}")


NOT_COMPILED = "numba is not available (not installed, or QUADFORM_DISABLE_NUMBA is set): nothing to compile"


def compiled() -> bool:
    """Whether this process runs compiled kernels (numba installed and not disabled)."""
    from quadform_env._numba import AVAILABLE

    return AVAILABLE


RUNNERS = {"env": _run_env, "physics": _run_physics, "safety": _run_safety, "checks": _run_checks}


def warm_up(
    items: Sequence[Item],
    on_item: Callable[[Outcome], None] | None = None,
    on_start: Callable[[Item], None] | None = None,
) -> list[Outcome]:
    """Run every item (the first-compile line silenced: the caller reports); ``on_start`` is
    told of each item as it starts, ``on_item`` of its outcome as it ends."""
    if not compiled():
        raise RuntimeError(NOT_COMPILED)
    outcomes = []
    with silenced():
        for item in items:
            if on_start is not None:
                on_start(item)
            counter = CompileCounter()
            start = time.perf_counter()
            with counter.counting():
                RUNNERS[item.kind](item)
            outcome = Outcome(item, counter.compilations, time.perf_counter() - start)
            outcomes.append(outcome)
            if on_item is not None:
                on_item(outcome)
    return outcomes


def where() -> str:
    """Where the warm-up's machine code is kept: the cache folder of the environments' step."""
    from quadform_env.sim.engine import fused_step_pieces

    return cache_location(fused_step_pieces.serial)


def summary(outcomes: Sequence[Outcome], seconds: float) -> list[str]:
    """The lines ``quadform warmup`` prints: one per item, then the totals and the cache."""
    width = max(len(o.item.label) for o in outcomes)
    lines = [
        f"  {o.item.label:<{width}}  {'compiled' if o.compiled else 'from the cache'} ({o.seconds:.1f} s)"
        for o in outcomes
    ]
    compiled = sum(o.compiled for o in outcomes)
    if compiled:
        head = f"compiled {compiled} of {len(outcomes)} kernels, {len(outcomes) - compiled} were in the cache"
    else:
        head = f"all {len(outcomes)} kernels were in the cache already: nothing compiled"
    return [*lines, f"{head}; {_duration(seconds)} in all", f"cache: {where()}"]


def _duration(seconds: float) -> str:
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, rest = divmod(round(seconds), 60)
    return f"{minutes} min {rest} s"


__all__ = [
    "DEFAULT_WORLDS",
    "EXTRA_WORLDS",
    "FORMS",
    "NOT_COMPILED",
    "OBSERVATION_DTYPES",
    "WORLDS",
    "Item",
    "Outcome",
    "compiled",
    "plan",
    "summary",
    "warm_up",
    "where",
]
