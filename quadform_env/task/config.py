"""Keyword configuration shared by every environment adapter, with two presets.

``scenario="train"`` (default): six followers on the paper's ring (leader heard by followers
0 and 3), the paper's formation, a hovering leader at the origin, followers scattered up to
1.0 m around their slots, control period 0.05 s with two RK4 substeps, 600 cycles (30 s),
collision distance 0.2 m. The reference baseline brings the largest slot error from about
1 m to a few millimetres in that time.

``scenario="paper"``: the paper's section V exactly as :func:`~quadform_env.sim.scenario.paper_scenario`
(fixed initial state, constant-snap leader, 0.01 s, 10 000 cycles = 100 s).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from quadform_env._validation import check_count, check_memory, check_name, check_nonnegative
from quadform_env.control.formation import Formation
from quadform_env.control.graph import NAMED_TOPOLOGIES, Topology
from quadform_env.control.leader import REFERENCE_NAMES, Leader, LeaderReference
from quadform_env.control.leader import leader_reference as make_leader_reference
from quadform_env.sim.obstacles import OBSTACLE_HORIZON, OBSTACLE_PATH, FixedObstacles, ObstacleSensing, obstacle_layout
from quadform_env.sim.scenario import FixedStart, InitialState, RandomScatter, SafetyLimits, Scenario, paper_scenario

from .task import FormationTask, RewardWeights

SCENARIO_OPTIONS = (
    "scenario",
    "num_followers",
    "topology",
    "topology_seed",
    "formation",
    "leader_reference",
    "control_period",
    "substeps",
    "initial_state",
    "limits",
    "collision_distance",
    "disturbances",
    "obstacles",
    "obstacle_sensing",
)
TASK_OPTIONS = (
    "max_cycles",
    "action_period",
    "action_mode",
    "snap_limit",
    "yaw_accel_limit",
    "reward_weights",
    "baseline_variant",
    "residual_scale",
    "gain_box",
    "setpoint_bounds",
    "link_ages",
    "observation_dtype",
    "obstacle_block",
)
OPTIONS = SCENARIO_OPTIONS + TASK_OPTIONS


def training_scenario() -> Scenario:
    """The default training task (see the module docstring)."""
    return Scenario(
        leader=Leader(reference=make_leader_reference("hover"), altitude=0.0, heading=0.0),
        initial_state=RandomScatter(spread=1.0, yaw_spread=0.5, min_separation=0.5),
        control_period=0.05,
        substeps=2,
        horizon=30.0,
        limits=SafetyLimits(collision_distance=0.2),
        name="train",
    )


PRESETS = {"train": training_scenario, "paper": paper_scenario}
FORMATIONS = ("paper", "line", "wedge", "circle", "grid")
LEADER_REFERENCES = REFERENCE_NAMES
INITIAL_STATES = ("scatter", "paper")
#: Topology names drawn at random (from ``topology_seed``).
RANDOM_TOPOLOGIES = ("random", "geometric")
#: Bytes per follower of a scenario's graph, formation and tables, for the size estimate.
BYTES_PER_FOLLOWER = 4000


def build_scenario(
    scenario: str | Scenario = "train",
    num_followers: int | None = None,
    topology: str | Topology | None = None,
    topology_seed: int | None = None,
    formation: str | Formation | None = None,
    leader_reference: str | LeaderReference | None = None,
    control_period: float | None = None,
    substeps: int | None = None,
    initial_state: str | InitialState | None = None,
    limits: SafetyLimits | Mapping | None = None,
    collision_distance: float | None = None,
    disturbances=None,
    obstacles=None,
    obstacle_sensing: ObstacleSensing | Mapping | None = None,
) -> Scenario:
    """A :class:`Scenario` from a preset (or a given one) and keyword overrides.

    Every option is checked before anything is built, with an error that names it: names
    are non-empty strings from their lists, counts are integers (``TypeError`` for ``"6"``,
    ``6.0`` or ``True``), ``limits`` is a :class:`SafetyLimits` or a mapping of its fields,
    and sizes whose tables cannot fit in memory are refused from an estimate.

    ``topology="random"`` and ``"geometric"`` are drawn from ``topology_seed`` (an integer
    >= 0, default 0): the same options give the same graph, in training and in evaluation.

    ``obstacles`` (a layout name ``forest``, ``gate`` or ``crossing``, an ObstacleLayout, or a list
    of Sphere and Cylinder objects; :mod:`quadform_env.sim.obstacles`): with a layout and no
    ``leader_reference`` the leader flies the layouts' path
    (:data:`~quadform_env.sim.obstacles.OBSTACLE_PATH`, 24 m along x in 40 s) and the horizon is
    :data:`~quadform_env.sim.obstacles.OBSTACLE_HORIZON` (45 s); without ``topology`` the graph is
    then the ring with every follower hearing the leader (H_a = 1): the leader flies its path and
    does not yield, so a follower keeps clear of it only from the leader's link data.
    ``obstacle_sensing``: an ObstacleSensing or a mapping of its fields (``slots``, ``sensing_range``).
    """
    if isinstance(scenario, Scenario):
        base = scenario
    else:
        base = PRESETS[check_name(scenario, "scenario", PRESETS, "a Scenario")]()
    changes: dict = {}
    n = base.num_followers if num_followers is None else check_count(num_followers, "num_followers")
    check_memory(BYTES_PER_FOLLOWER * n, f"num_followers={n}")
    if topology_seed is not None:
        check_count(topology_seed, "topology_seed", minimum=0)
        if topology not in RANDOM_TOPOLOGIES:
            raise ValueError(
                f"topology_seed applies only to topology in {list(RANDOM_TOPOLOGIES)}, got topology={topology!r}"
            )
    if isinstance(topology, Topology):
        changes["topology"] = topology
    elif topology is not None or n != base.num_followers:
        name = "ring" if topology is None else check_name(topology, "topology", NAMED_TOPOLOGIES, "a Topology")
        changes["topology"] = Topology.named(name, n, seed=0 if topology_seed is None else topology_seed)
    if isinstance(formation, Formation):
        changes["formation"] = formation
    elif formation is not None or n != base.num_followers:
        name = "grid" if formation is None else check_name(formation, "formation", FORMATIONS, "a Formation")
        changes["formation"] = Formation.named(name, n, spacing=1.5)
    if leader_reference is not None:
        if isinstance(leader_reference, LeaderReference):
            reference = leader_reference
        else:
            reference = make_leader_reference(
                check_name(leader_reference, "leader_reference", LEADER_REFERENCES, "a LeaderReference")
            )
        old = base.leader
        changes["leader"] = Leader(reference, old.altitude, old.heading, old.gains)
    if control_period is not None:
        changes["control_period"] = control_period
    if substeps is not None:
        changes["substeps"] = substeps
    if initial_state is not None:
        changes["initial_state"] = _initial_state(initial_state)
    if limits is not None:
        changes["limits"] = safety_limits(limits)
    if collision_distance is not None:
        current = changes.get("limits", base.limits)
        distance = check_nonnegative(collision_distance, "collision_distance")
        changes["limits"] = dataclasses.replace(current, collision_distance=distance)
    if disturbances is not None:
        changes["disturbances"] = _disturbances(disturbances)
    if obstacles is not None:
        layout = changes["obstacles"] = obstacle_layout(obstacles)
        if leader_reference is None and not isinstance(layout, FixedObstacles):
            old = changes.get("leader", base.leader)
            changes["leader"] = Leader(OBSTACLE_PATH, old.altitude, old.heading, old.gains)
            changes["horizon"] = OBSTACLE_HORIZON
            if topology is None:  # every follower hears the leader, which flies its path and does not yield
                changes["topology"] = Topology.ring(n, informed=range(n))
    if obstacle_sensing is not None:
        if obstacles is None and base.obstacles is None:
            raise ValueError("obstacle_sensing applies only with obstacles")
        if isinstance(obstacle_sensing, Mapping):
            valid = [f.name for f in dataclasses.fields(ObstacleSensing)]
            unknown = sorted(str(key) for key in obstacle_sensing if key not in valid)
            if unknown:
                raise TypeError(f"unknown obstacle_sensing field(s) {unknown}; valid: {valid}")
            obstacle_sensing = ObstacleSensing(**obstacle_sensing)
        if not isinstance(obstacle_sensing, ObstacleSensing):
            raise TypeError(
                f"obstacle_sensing must be an ObstacleSensing or a mapping of its fields, got "
                f"{type(obstacle_sensing).__name__}"
            )
        changes["obstacle_sensing"] = obstacle_sensing
    return base.replace(**changes) if changes else base


def safety_limits(value) -> SafetyLimits:
    """``value`` as :class:`SafetyLimits`: one as given, or a mapping of its fields (validated
    by the class; unknown keys raise ``TypeError`` listing the valid ones)."""
    if isinstance(value, SafetyLimits):
        return value
    if isinstance(value, Mapping):
        valid = [f.name for f in dataclasses.fields(SafetyLimits)]
        unknown = sorted(str(key) for key in value if key not in valid)
        if unknown:
            raise TypeError(f"unknown limits field(s) {unknown}; valid: {valid}")
        return SafetyLimits(**value)
    raise TypeError(f"limits must be a SafetyLimits or a mapping of its fields, got {type(value).__name__}")


def _disturbances(value) -> tuple:
    """Effects from a preset name (see :mod:`quadform_env.disturbances.presets`), or a list of
    effects (and at most one EpisodeMixture) as given."""
    from ..disturbances import preset

    if isinstance(value, str):
        if not value:
            raise ValueError("disturbances must name a preset, got ''; pass [] for the nominal world")
        return preset(value)
    if isinstance(value, (list, tuple)):
        return tuple(value)
    raise TypeError(f"disturbances must be a preset name or a list of effects, got {type(value).__name__}")


def build_task(batch_size: int = 1, **options) -> FormationTask:
    """A :class:`FormationTask` of ``batch_size`` teams from keyword options.

    Options: ``scenario`` ("train", "paper" or a Scenario), ``num_followers``, ``topology``
    (name or Topology), ``formation`` (name or Formation), ``leader_reference`` ("hover",
    "constant_snap", "circle", "waypoints", "figure8", "random" — one of these five per episode,
    turned at random — or a LeaderReference), ``control_period`` [s],
    ``substeps``, ``max_cycles``, ``action_period`` (control steps one action is held, an
    int >= 1, default 1; see :class:`FormationTask`), ``initial_state`` ("scatter", "paper" or an InitialState),
    ``action_mode`` ("snap", "residual", "gains" or "setpoint"), ``snap_limit`` [m/s⁴], ``yaw_accel_limit``
    [rad/s²], ``reward_weights`` (RewardWeights or dict), ``baseline_variant``,
    ``residual_scale`` (fraction of the limits a residual action spans), ``gain_box`` (the
    ``gains`` mode's factor box), ``setpoint_bounds`` (the ``setpoint`` mode's (Δp, Δv, Δa, Δψ)),
    ``link_ages`` (observations with or without link ages; default: with link effects),
    ``observation_dtype`` ("float64", the task's default, or "float32"),
    ``limits`` (SafetyLimits or a mapping of its fields, e.g. ``{"max_tilt": 1.0}``),
    ``topology_seed`` (seed of ``random`` and ``geometric`` topologies, default 0),
    ``collision_distance`` [m], ``disturbances`` (a preset name of
    :mod:`quadform_env.disturbances` — ``wind``, ``mismatch``, ``rotors``, ``noise``, ``links``,
    ``combined``, ``robust`` — or a list of effects), ``obstacles`` and ``obstacle_sensing``
    (see :func:`build_scenario`). Unknown options raise ``TypeError``.
    """
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise TypeError(f"unknown option(s) {unknown}; valid options: {list(OPTIONS)}")
    task_options = {k: options.pop(k) for k in TASK_OPTIONS if k in options}
    weights = task_options.get("reward_weights")
    if isinstance(weights, Mapping):
        valid = [f.name for f in dataclasses.fields(RewardWeights)]
        unknown = sorted(str(key) for key in weights if key not in valid)
        if unknown:
            raise TypeError(f"unknown reward_weights field(s) {unknown}; valid: {valid}")
        task_options["reward_weights"] = RewardWeights(**weights)
    return FormationTask(build_scenario(**options), batch_size=batch_size, **task_options)


def _initial_state(value) -> InitialState:
    if isinstance(value, InitialState):
        return value
    name = check_name(value, "initial_state", INITIAL_STATES, "an InitialState")
    return RandomScatter() if name == "scatter" else FixedStart()


def explicit_layout(options: Mapping) -> dict:
    """``options`` with ``link_ages`` made explicit (what a task built from them resolves it to),
    so that a policy trained on them is evaluated on the same observation layout in worlds
    with and without link effects. Training records these options."""
    options = dict(options)
    if options.get("link_ages") is None:
        options["link_ages"] = build_task(**options).layout.link_age
    return options
