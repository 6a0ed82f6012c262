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

from quadform_env.control.formation import Formation
from quadform_env.control.graph import Topology
from quadform_env.control.leader import Leader, LeaderReference
from quadform_env.control.leader import leader_reference as make_leader_reference
from quadform_env.sim.scenario import FixedStart, InitialState, RandomScatter, SafetyLimits, Scenario, paper_scenario

from .task import FormationTask, RewardWeights

SCENARIO_OPTIONS = (
    "scenario",
    "num_followers",
    "topology",
    "formation",
    "leader_reference",
    "control_period",
    "substeps",
    "initial_state",
    "limits",
    "collision_distance",
    "disturbances",
)
TASK_OPTIONS = (
    "max_cycles",
    "action_mode",
    "snap_limit",
    "yaw_accel_limit",
    "reward_weights",
    "baseline_variant",
    "residual_scale",
    "gain_box",
    "setpoint_bounds",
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


def build_scenario(
    scenario: str | Scenario = "train",
    num_followers: int | None = None,
    topology: str | Topology | None = None,
    formation: str | Formation | None = None,
    leader_reference: str | LeaderReference | None = None,
    control_period: float | None = None,
    substeps: int | None = None,
    initial_state: str | InitialState | None = None,
    limits: SafetyLimits | None = None,
    collision_distance: float | None = None,
    disturbances=None,
) -> Scenario:
    """A :class:`Scenario` from a preset (or a given one) and keyword overrides."""
    if isinstance(scenario, Scenario):
        base = scenario
    elif scenario in PRESETS:
        base = PRESETS[scenario]()
    else:
        raise ValueError(f"unknown scenario {scenario!r}; choose one of {sorted(PRESETS)} or pass a Scenario")
    changes: dict = {}
    n = base.num_followers if num_followers is None else num_followers
    if isinstance(topology, Topology):
        changes["topology"] = topology
    elif topology is not None or n != base.num_followers:
        changes["topology"] = Topology.named(topology or "ring", n)
    if isinstance(formation, Formation):
        changes["formation"] = formation
    elif formation is not None or n != base.num_followers:
        changes["formation"] = Formation.named(formation or "grid", n, spacing=1.5)
    if leader_reference is not None:
        reference = (
            leader_reference
            if isinstance(leader_reference, LeaderReference)
            else make_leader_reference(leader_reference)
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
        changes["limits"] = limits
    if collision_distance is not None:
        current = changes.get("limits", base.limits)
        changes["limits"] = SafetyLimits(
            current.max_tilt, current.thrust_range, current.max_rate, current.max_formation_error, collision_distance
        )
    if disturbances is not None:
        changes["disturbances"] = _disturbances(disturbances)
    return base.replace(**changes) if changes else base


def _disturbances(value) -> tuple:
    """Effects from a preset name (see :mod:`quadform_env.disturbances.presets`), or a list of
    effects (and at most one EpisodeMixture) as given."""
    from ..disturbances import preset

    if isinstance(value, str):
        return preset(value)
    if isinstance(value, (list, tuple)):
        return tuple(value)
    raise TypeError(f"disturbances must be a preset name or a list of effects, got {type(value).__name__}")


def build_task(batch_size: int = 1, **options) -> FormationTask:
    """A :class:`FormationTask` of ``batch_size`` teams from keyword options.

    Options: ``scenario`` ("train", "paper" or a Scenario), ``num_followers``, ``topology``
    (name or Topology), ``formation`` (name or Formation), ``leader_reference`` ("hover",
    "constant_snap", "circle", "waypoints" or a LeaderReference), ``control_period`` [s],
    ``substeps``, ``max_cycles``, ``initial_state`` ("scatter", "paper" or an InitialState),
    ``action_mode`` ("snap", "residual", "gains" or "setpoint"), ``snap_limit`` [m/s⁴], ``yaw_accel_limit``
    [rad/s²], ``reward_weights`` (RewardWeights or dict), ``baseline_variant``,
    ``residual_scale`` (fraction of the limits a residual action spans), ``gain_box`` (the
    ``gains`` mode's factor box), ``setpoint_bounds`` (the ``setpoint`` mode's (Δp, Δv, Δa, Δψ)), ``limits``
    (SafetyLimits), ``collision_distance`` [m], ``disturbances`` (a preset name of
    :mod:`quadform_env.disturbances` — ``wind``, ``mismatch``, ``rotors``, ``noise``, ``links``,
    ``combined``, ``robust`` — or a list of effects). Unknown options raise ``TypeError``.
    """
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise TypeError(f"unknown option(s) {unknown}; valid options: {list(OPTIONS)}")
    task_options = {k: options.pop(k) for k in TASK_OPTIONS if k in options}
    weights = task_options.get("reward_weights")
    if isinstance(weights, dict):
        task_options["reward_weights"] = RewardWeights(**weights)
    return FormationTask(build_scenario(**options), batch_size=batch_size, **task_options)


def _initial_state(value) -> InitialState:
    if isinstance(value, InitialState):
        return value
    if value == "scatter":
        return RandomScatter()
    if value == "paper":
        return FixedStart()
    raise ValueError(f"unknown initial_state {value!r}; choose 'scatter', 'paper' or pass an InitialState")
