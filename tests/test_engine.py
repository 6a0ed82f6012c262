"""The engine: both implementations agree on every stage and path; the extension point works."""

import functools

import numpy as np
import pytest
from effect_example import CountedBias, DragData, LinearDrag

from quadform_env._numba import AVAILABLE, PARALLEL_THRESHOLD
from quadform_env.control.formation import Formation
from quadform_env.control.graph import Topology
from quadform_env.physics import hover_state, layout
from quadform_env.sim.effects import Effect, register_effect
from quadform_env.sim.observation import ObservationLayout
from quadform_env.sim.scenario import PAIRWISE_MAX_AGENTS, RandomScatter, SafetyLimits, Scenario
from quadform_env.sim.stages.health import Termination
from quadform_env.sim.team import Team
from quadform_env.task.config import build_scenario
from quadform_env.task.task import FormationTask

needs_numba = pytest.mark.skipif(not AVAILABLE, reason="numba is not installed")


def run_both(scenario, batch, steps, mode="snap", seed=0, scale=0.5, **task_options):
    """Step a compiled and a numpy task side by side on the same actions; yield both each step."""
    tasks = [FormationTask(scenario, batch, action_mode=mode, backend=b, **task_options) for b in ("numba", "numpy")]
    first = [task.reset(seed) for task in tasks]
    yield tasks, first
    rng = np.random.default_rng(seed + 1)
    for _ in range(steps):
        actions = rng.uniform(-scale, scale, (batch, scenario.num_followers, tasks[0].action_size))
        yield tasks, [task.step(actions).observations for task in tasks]


def assert_same_quantities(a, b, atol=1e-11):
    for field in ("state", "flat", "slot_error", "slot_distance", "velocity_distance", "yaw_error", "tilt", "rewards"):
        np.testing.assert_allclose(getattr(a.team.arrays, field), getattr(b.team.arrays, field), rtol=1e-11, atol=atol)
    np.testing.assert_array_equal(a.team.arrays.agent_flags, b.team.arrays.agent_flags)
    np.testing.assert_allclose(a.team.leader_command, b.team.leader_command, atol=atol)


@needs_numba
@pytest.mark.parametrize("reference", ["circle", "random"])
def test_threaded_fused_step_matches_numpy(reference):
    """256 teams of 7 quadrotors: above the threading threshold, residual mode, moving leader
    (one reference, or one of five per team)."""
    scenario = build_scenario("train", leader_reference=reference)
    batch = 256
    assert batch * (scenario.num_followers + 1) >= PARALLEL_THRESHOLD
    for (fused, reference), (obs_a, obs_b) in run_both(scenario, batch, 40, mode="residual"):
        np.testing.assert_allclose(obs_a, obs_b, rtol=1e-11, atol=1e-11)
        assert_same_quantities(fused, reference)
    assert fused.team.arrays.state.std() > 0.1  # the teams really moved apart


@needs_numba
@pytest.mark.parametrize("mode", ["gains", "setpoint"])
@pytest.mark.parametrize("batch", [3, 256])  # 256 teams of 7: the threaded fused step
def test_law_action_modes_match_numpy(mode, batch):
    """The gains and setpoint modes (actions over the whole box, moving leader) on both engines."""
    scenario = build_scenario("train", leader_reference="circle")
    for (fused, reference), (obs_a, obs_b) in run_both(scenario, batch, 30 if batch < 10 else 12, mode=mode, scale=1.2):
        np.testing.assert_allclose(obs_a, obs_b, rtol=1e-11, atol=1e-11)
        assert_same_quantities(fused, reference)
        np.testing.assert_allclose(fused.team.arrays.own_part, reference.team.arrays.own_part, atol=1e-11)
    if mode == "gains":
        np.testing.assert_allclose(fused.team.arrays.law_terms, reference.team.arrays.law_terms, atol=1e-11)
        np.testing.assert_allclose(fused.team.arrays.law_terms.sum(axis=2), fused.team.arrays.baseline, atol=1e-12)
    assert fused.team.arrays.state.std() > 0.1


@needs_numba
def test_large_team_with_collisions_matches_numpy():
    """A team above the pairwise collision size: collisions found by k-d tree on both engines,
    with the termination penalty in the rewards."""
    n = PAIRWISE_MAX_AGENTS + 6
    scenario = Scenario(
        topology=Topology.ring(n),
        formation=Formation.grid(n, 0.8),
        initial_state=RandomScatter(spread=0.2, min_separation=0.3),
        control_period=0.05,
        limits=SafetyLimits(collision_distance=0.35),
    )
    batch = 3
    collided = False
    for (fused, reference), (obs_a, obs_b) in run_both(scenario, batch, 25, scale=1.0, snap_limit=30.0):
        np.testing.assert_allclose(obs_a, obs_b, rtol=1e-9, atol=1e-9)
        np.testing.assert_array_equal(fused.team.arrays.termination, reference.team.arrays.termination)
        np.testing.assert_allclose(fused.team.rewards, reference.team.rewards, rtol=1e-9, atol=1e-9)
        hit = (fused.team.arrays.termination & Termination.COLLISION) != 0
        if hit.any():
            collided = True
            assert np.all(fused.team.rewards[hit] <= -fused.reward_weights.termination)
            break
    assert collided


@pytest.mark.skipif(not AVAILABLE, reason="needs numba")
@pytest.mark.parametrize(("followers", "spacing", "teams"), [(6, 1.2, 1), (6, 0.6, 5), (3, 0.5, 64)])
def test_the_compiled_random_scatter_is_the_numpy_one_to_the_bit(monkeypatch, followers, spacing, teams):
    """The compiled placement of a random start draws, places and rejects as the numpy one: the
    same states and the generator left in the same place (tight formations: many redraws)."""
    import quadform_env.sim.scenario as scenario_module

    scatter = RandomScatter(spread=1.0, yaw_spread=0.5, min_separation=0.5)
    formation = Formation.grid(followers, spacing)
    params = build_scenario("train").params
    redraws = 0
    for seed in range(40):
        drawn = {}
        for compiled in (True, False):
            monkeypatch.setattr(scenario_module, "COMPILED", compiled)
            rng = np.random.Generator(np.random.Philox(key=seed))
            drawn[compiled] = scatter.sample(rng, formation, params, (teams,)), rng.random()
        np.testing.assert_array_equal(drawn[True][0], drawn[False][0])
        assert drawn[True][1] == drawn[False][1]
        fresh = np.random.Generator(np.random.Philox(key=seed))
        fresh.normal(size=(teams, followers, 3)), fresh.random((teams, followers, 1))
        redraws += fresh.uniform(-0.5, 0.5, (teams, followers))[0, 0] != drawn[True][0][0, 0, layout.YAW]
    assert redraws > 0  # some starts were redrawn: the rejection path ran
    gaps = np.linalg.norm(drawn[True][0][:, :, None, :3] - drawn[True][0][:, None, :, :3], axis=-1)
    assert gaps[:, ~np.eye(followers + 1, dtype=bool)].min() >= 0.5


def test_observation_layout_names():
    layout = ObservationLayout(2)
    names = layout.names()
    assert len(names) == layout.size == 78 and len(set(names)) == layout.size
    assert names[:3] == ["own.x", "own.y", "own.z"] and names[13] == "own.yaw_rate" and names[17] == "own.yaw_accel"
    assert names[18:20] == ["leader.mask", "leader.weight"] and names[20] == "leader.rel.x"
    assert names[38] == "neighbour1.mask" and names[-1] == "neighbour2.yaw_accel"
    # the names follow the packing: the own flat block holds the flat vector
    scenario = build_scenario("paper")
    task = FormationTask(scenario)
    obs = task.reset(0)[0]
    own = dict(zip(task.layout.names(), obs[1], strict=True))
    np.testing.assert_allclose([own["own.x"], own["own.y"], own["own.z"]], [3.5, -1.0, -1.5])
    assert own["leader.mask"] == 0.0 and own["neighbour1.mask"] == 1.0  # follower 1 does not hear the leader


# --------------------------------------------------------------------- the extension point
def drag_scenario(coefficient=0.3, leader=False, **changes):
    return build_scenario("train", leader_reference="circle").replace(
        disturbances=(LinearDrag(coefficient, leader),), **changes
    )


@needs_numba
@pytest.mark.parametrize("batch", [3, 128])
def test_example_effect_agrees_between_engines(batch):
    for (fused, reference), (obs_a, obs_b) in run_both(drag_scenario(leader=True), batch, 60, mode="residual"):
        np.testing.assert_allclose(obs_a, obs_b, rtol=1e-11, atol=1e-11)
        assert_same_quantities(fused, reference)
        np.testing.assert_allclose(fused.team.effects.world.force, reference.team.effects.world.force, atol=1e-12)


@needs_numba
def test_a_step_over_effects_that_may_not_be_cached_leaves_the_cached_stages_alone():
    """An effect from outside the package (not cached, by default) runs in a fused step compiled
    once per process, whose sensor and link path is an uncached twin: an overload of the cached
    ``sensors_and_links_teams`` over the effect's data would enter numba's cache index, which a
    process loads whole, and a later process that could not import the effect's module failed
    to load it (``ModuleNotFoundError``, at the first step of any world with sensor effects)."""
    from quadform_env.sim.stages import links

    task = FormationTask(build_scenario("train").replace(disturbances=(CountedBias(0.02),)), 2)
    task.reset(0)
    task.step(np.zeros((2, 6, 4)))

    def over_the_effect(dispatcher):
        return [signature for signature in dispatcher.overloads if "BiasData" in str(signature)]

    assert over_the_effect(links.sensors_and_links_uncached)  # the step ran the twin over it
    assert over_the_effect(links.sensors_and_links_teams) == []


@needs_numba
def test_a_per_team_sensor_stage_runs_for_the_teams_that_step_or_start_only():
    """The fused step calls a stage for a range of teams; a per-team stage (the form of
    ``register_effect`` without ``teams=True``) is called for each team of the range, and in
    the sensor and link slots only for the teams that step or start an episode."""
    scenario = build_scenario("train").replace(disturbances=(CountedBias(0.02),))
    tasks = [FormationTask(scenario, 4, action_mode="residual", backend=b) for b in ("numba", "numpy")]
    rng = np.random.default_rng(3)
    for task in tasks:
        task.reset(0)
    for k in range(8):
        actions = rng.uniform(-0.3, 0.3, (4, 6, 4))
        obs = [task.step(actions).observations for task in tasks]
        np.testing.assert_allclose(obs[0], obs[1], rtol=1e-11, atol=1e-11)
        if k == 4:  # teams 1 and 3 start new episodes: only they are measured by that refresh
            obs = [task.reset(1, teams=np.array([1, 3])) for task in tasks]
            np.testing.assert_allclose(obs[0], obs[1], rtol=1e-11, atol=1e-11)
    calls = [task.team.effects.data[0].calls for task in tasks]
    np.testing.assert_array_equal(calls[0], [9, 10, 9, 10])  # the first reset, 8 steps, one more reset
    np.testing.assert_array_equal(calls[1], calls[0])
    measured = tasks[0].team.effects.world.measured
    flat = tasks[0].team.arrays.flat
    np.testing.assert_allclose(measured[..., 0] - flat[..., 0], 0.02, atol=1e-12)
    np.testing.assert_array_equal(measured[..., 1:], flat[..., 1:])


def test_example_effect_is_the_physics_it_claims():
    """Over one short step from a state with velocity v, the drag changes the velocity by
    −c v dt / M relative to the nominal world (to O(dt²)), and it spares the leader."""
    c, dt = 0.3, 1e-4
    nominal = build_scenario("train").replace(control_period=dt, substeps=1)
    dragged = nominal.replace(disturbances=(LinearDrag(c),))
    teams = [Team(s) for s in (nominal, dragged)]
    v = np.array([1.0, -2.0, 0.5])
    for team in teams:
        team.reset(0)
        team.state[:, :, layout.VELOCITY] = v
        team.advance(np.zeros((1, 6, 4)))
    difference = teams[1].state[0, :, layout.VELOCITY] - teams[0].state[0, :, layout.VELOCITY]
    mass = nominal.params.mass
    np.testing.assert_allclose(difference[:-1], np.broadcast_to(-c * v * dt / mass, (6, 3)), rtol=1e-3)
    np.testing.assert_allclose(difference[-1], 0.0, atol=1e-15)


@needs_numba
def test_zero_effect_is_the_nominal_world():
    """With c = 0 the plant path integrates the same closed loop as the nominal kernel."""
    nominal = build_scenario("train", leader_reference="circle")
    zero = nominal.replace(disturbances=(LinearDrag(0.0, leader=True),))
    tasks = [FormationTask(s, 4, action_mode="residual") for s in (nominal, zero)]
    for task in tasks:
        task.reset(7)
    rng = np.random.default_rng(8)
    for _ in range(100):
        actions = rng.uniform(-0.3, 0.3, (4, 6, 4))
        a, b = (task.step(actions) for task in tasks)
        np.testing.assert_allclose(a.observations, b.observations, rtol=1e-12, atol=1e-12)


def test_registration_is_validated():
    class NotAnEffect:
        slot = "force"

    with pytest.raises(TypeError, match="Effect subclass"):
        register_effect(NotAnEffect, DragData, None)
    with pytest.raises(ValueError, match="already registered"):
        register_effect(LinearDrag, DragData, None)

    class Sideways(LinearDrag):
        slot = "sideways"

    with pytest.raises(ValueError, match="slot must be one of"):
        register_effect(Sideways, DragData, None)
    with pytest.raises(TypeError, match="teams must be True or False"):
        register_effect(LinearDrag, DragData, None, teams="yes")


def test_unregistered_effect_and_bad_disturbances_are_refused():
    class Unregistered(Effect):
        slot = "force"

        def bind(self, scenario, batch_size):
            return (np.ones(batch_size, dtype=bool),)

        def numpy_stage(self, data, world, arrays, settings):
            pass

    with pytest.raises(TypeError, match="no registered stage"):
        Team(build_scenario("train").replace(disturbances=(Unregistered(),)))
    with pytest.raises(TypeError, match=r"Scenario\.disturbances must hold Effect or EpisodeMixture objects"):
        build_scenario("train").replace(disturbances=("wind",))


def test_step_before_reset_is_a_clear_error():
    team = Team(build_scenario("train"))
    with pytest.raises(RuntimeError, match="reset"):
        team.advance(np.zeros((1, 6, 4)))
    hover = hover_state(np.zeros(3))
    assert hover.shape == (14,)


@needs_numba
def test_cached_entry_points_follow_the_types_of_observations_and_copies():
    """The compiled engine calls a team's compiled overload directly after the first call. The
    team hands the kernel float64 C-ordered actions whatever it is given (one overload for
    every action dtype and layout); observation buffers of another dtype or layout must get
    their own overload, with the same numbers, and a copy of the team (pickle) must find its
    own again."""
    import pickle
    from types import SimpleNamespace

    from quadform_env.sim.engine import COMPILED_ENTRIES, fused_step_nominal

    scenario = build_scenario("train")
    teams = [Team(scenario, 2, backend=b) for b in ("numba", "numpy")]
    tasks = [SimpleNamespace(team=team) for team in teams]
    for team in teams:
        team.reset(0)
    rng = np.random.default_rng(1)
    float64 = rng.uniform(-1, 1, (2, 6, 4))
    float32 = float64.astype(np.float32)
    strided = np.asfortranarray(float64)
    for actions in (float64, float32, strided, float64):
        for team in teams:
            team.step(actions)
        assert_same_quantities(*tasks)
    assert len(teams[0].__dict__[COMPILED_ENTRIES]) == 1  # no observations asked: the placeholder's
    action_types = {str(signature[4]) for signature in fused_step_nominal.serial.signatures}
    assert action_types == {"array(float64, 3d, C)"}
    size = teams[0].layout.size
    for buffer in (np.empty, lambda shape: np.empty(shape, np.float32), lambda shape: np.empty(shape, order="F")):
        obs = [buffer((2, 6, size)) for _ in teams]
        for team, out in zip(teams, obs, strict=True):
            team.step(float64, out)
        assert_same_quantities(*tasks)
        tolerance = 1e-6 if obs[0].dtype == np.float32 else 1e-11
        np.testing.assert_allclose(obs[0], obs[1], rtol=tolerance, atol=tolerance)
    assert len(teams[0].__dict__[COMPILED_ENTRIES]) == 4  # and float64, float32, F-ordered observations
    copy = pickle.loads(pickle.dumps(teams[0]))
    assert COMPILED_ENTRIES not in copy.__dict__
    for team in (copy, teams[0], teams[1]):
        team.step(float64)
    np.testing.assert_array_equal(copy.arrays.state, teams[0].arrays.state)
    assert_same_quantities(*tasks)


OUTPUT_FIELDS = ("commands", "slot_distance", "velocity_distance", "yaw_error", "tilt", "rewards", "state")


@functools.cache
def _python_entry(stage, arity: int):
    """A compiled function of ``arity`` arguments that calls ``stage`` (one per stage, compiled
    once): the engine's stages are compiled only for compiled callers (``COMPILED_ONLY``) and
    have no Python entry point."""
    from numba import njit

    callers = {
        4: lambda a, b, c, d: stage(a, b, c, d),
        5: lambda a, b, c, d, e: stage(a, b, c, d, e),
    }
    return njit(callers[arity])


@needs_numba
@pytest.mark.parametrize("field", OUTPUT_FIELDS)
@pytest.mark.parametrize("value", [np.nan, 2e3])
def test_output_bound_stage_sees_every_output(field, value):
    """Stage 7: the compiled checks (in pieces of several teams, as both steps run them, and in
    pieces of a team's agents, as the threaded one checks a large team) and their numpy twin flag
    exactly the team with a NaN, or a number beyond the bound, in any one returned array;
    nothing without it."""
    from quadform_env.sim.stages import outputs

    outputs_beyond_numpy = outputs.outputs_beyond_numpy
    outputs_within_rows = _python_entry(outputs.outputs_within_rows, 5)
    outputs_within_teams = _python_entry(outputs.outputs_within_teams, 4)

    team = Team(build_scenario("train"), 3)
    team.reset(0)
    arrays, bound = team.arrays, 1e3

    def pieces(b):  # agents 0-2 and 3-6 (the leader)
        return [outputs_within_rows(arrays, bound, b, start, stop) for start, stop in ((0, 3), (3, 7))]

    def teams(lo, hi):  # whole teams lo … hi − 1
        return outputs_within_teams(arrays, bound, lo, hi)

    assert all(pieces(0) + pieces(1) + pieces(2)) and teams(0, 3)
    assert not outputs_beyond_numpy(arrays, None, bound).any()
    getattr(arrays, field)[1].reshape(-1)[-1] = value  # the last entry of team 1's rows: the leader's or follower 5's
    assert pieces(0) == [True, True] and pieces(1) == [True, False] and pieces(2) == [True, True]
    assert teams(0, 1) and not teams(0, 2) and not teams(1, 3) and teams(2, 3)
    assert outputs_beyond_numpy(arrays, None, bound).tolist() == [False, True, False]


@needs_numba
@pytest.mark.parametrize("disturbances", [None, "noise"])
@pytest.mark.parametrize("batch", [3, 256])  # serial, threaded
def test_observation_stages_check_the_rows_they_write(disturbances, batch):
    """Two neighbours 1.2 km apart, each 600 m from its slot: under a 1 km output bound every
    state, metric and command is within it, but the observed relative position is not; the
    observation stages of both engines, nominal and with sensor noise, say so."""
    from quadform_env.sim.settings import configure_output_bound
    from quadform_env.sim.stages import outputs

    outputs_beyond_numpy = outputs.outputs_beyond_numpy
    outputs_within_teams = _python_entry(outputs.outputs_within_teams, 4)

    scenario = build_scenario("train", topology="ring", disturbances=disturbances, limits={"max_formation_error": 1e4})
    for backend in ("numba", "numpy"):
        team = Team(scenario, batch, backend=backend)
        configure_output_bound(team.settings, 1e3)
        obs = np.empty((batch, 6, team.layout.size))
        team.reset(0, observations=obs)
        assert not team.beyond_bound
        team.arrays.state[1, 0, layout.POSITION_X] += 600.0
        team.arrays.state[1, 1, layout.POSITION_X] -= 600.0  # follower 1 is follower 0's neighbour on the ring
        team.step(np.zeros((batch, 6, 4)), obs)  # a step: with sensors, a refresh measures nothing new
        assert team.beyond_bound, backend
        assert outputs_within_teams(team.arrays, 1e3, 0, batch)  # only the observations are beyond
        assert outputs_beyond_numpy(team.arrays, obs, 1e3).tolist() == [b == 1 for b in range(batch)]


@needs_numba
# serial; threaded with 256 teams of 7 (36 teams per piece); threaded with two teams of 701 (3 pieces each)
@pytest.mark.parametrize(("batch", "followers"), [(3, 6), (256, 6), (2, 700)])
def test_both_engines_report_outputs_beyond_the_bound(batch, followers):
    """A team whose follower is 2 km from its slot returns numbers beyond a 1 km output bound:
    both engines say so after a step, and not before; the task ends exactly that team's
    episode with OVERFLOW and returns it clipped."""
    from quadform_env.sim.settings import configure_output_bound

    scenario = build_scenario(
        "train", num_followers=followers, topology="ring", limits={"max_formation_error": 1e4}
    )  # no divergence at 2 km
    tasks = [FormationTask(scenario, batch, backend=b) for b in ("numba", "numpy")]
    far = followers - 1  # the last follower: in the last piece of a large team
    for task in tasks:
        configure_output_bound(task.team.settings, 1e3)
        task.reset(0)
        assert not task.team.beyond_bound
        task.step(np.zeros((batch, followers, 4)))
        assert not task.team.beyond_bound
        task.team.arrays.state[1, far, layout.POSITION_X] += 2e3
        task.team.step(np.zeros((batch, followers, 4)))
        assert task.team.beyond_bound
        task.team.arrays.state[1, far, layout.POSITION_X] -= 2e3
        result = task.step(np.zeros((batch, followers, 4)))
        assert not task.team.beyond_bound and not result.terminated.any()
        task.team.arrays.state[1, far, layout.POSITION_X] += 2e3
        result = task.step(np.zeros((batch, followers, 4)))
        ended = np.flatnonzero(result.terminated)
        assert ended.tolist() == [1], ended
        assert task.team.arrays.termination[1] == Termination.OVERFLOW
        assert np.abs(result.observations[1]).max() == 1e3  # clipped to the bound
        assert np.abs(result.observations[0]).max() < 1e3


@needs_numba
@pytest.mark.filterwarnings("ignore:the feedforward baseline behind residual actions is unstable")  # 12 steps
def test_a_large_team_observes_through_its_sensors_and_links_on_both_engines():
    """A team of more than PIECE_AGENTS agents (the staged form of the fused step) in a world of
    sensor noise, delayed and lossy links and wind: the compiled engine's observations are the
    numpy engine's, finite, at every step (the staged form once built them only in its uncached
    variant, and a cached step returned whatever the buffer held: NaN and 1e308 here)."""
    from quadform_env.sim.engine import PIECE_AGENTS, _runs_staged

    scenario = build_scenario(
        "train", num_followers=PIECE_AGENTS + 44, topology="ring", disturbances="combined",
        limits={"max_formation_error": 1e4},
    )  # fmt: skip
    steps = 0
    for (fused, reference), (obs_a, obs_b) in run_both(scenario, 1, 12, mode="residual", scale=0.05):
        assert _runs_staged(fused.team) and fused.team.effects.link_world
        assert np.isfinite(obs_a).all()
        np.testing.assert_allclose(obs_a, obs_b, rtol=1e-11, atol=1e-11)
        assert_same_quantities(fused, reference)
        steps += 1
    assert steps == 13
    noisy = reference.team.effects.world.noise
    assert np.abs(noisy).max() > 0.0  # the observations hold measurements, not the true states


@needs_numba
def test_the_step_data_share_the_world_and_a_copy_gets_its_own():
    """The fused step of a world of effects reads the world and the built-in data through one
    ``StructRef`` over the same arrays: a write from Python (here the wind's state) is what the
    step integrates, and a pickled or deep-copied team builds its own over its own arrays
    (stepping the copy leaves the original's world as it was, and both then agree bitwise)."""
    import copy
    import pickle

    from quadform_env.disturbances import Wind
    from quadform_env.sim.effects import BoundEffects

    scenario = build_scenario("train", disturbances=(Wind(mean=(0.5, 0.0, 0.0), wind_at_20ft=1.5),))
    team = Team(scenario, 3, backend="numba")
    team.reset(0)
    step_data = team.bound.step_arguments[0]
    assert team.bound.step_arguments[0] is step_data  # built once
    for copier in (lambda t: pickle.loads(pickle.dumps(t)), copy.deepcopy):
        twin = copier(team)
        assert BoundEffects._STEP_ARGUMENTS not in twin.bound.__dict__
        before = team.bound.world.force.copy(), team.arrays.state.copy()
        twin.step(np.zeros((3, 6, 4)))
        assert twin.bound.step_arguments[0] is not step_data
        np.testing.assert_array_equal(team.bound.world.force, before[0])
        np.testing.assert_array_equal(team.arrays.state, before[1])
        assert np.abs(twin.bound.world.force).max() > 0.0
        team.step(np.zeros((3, 6, 4)))
        np.testing.assert_array_equal(team.arrays.state, twin.arrays.state)
        team.reset(0)
    still = copy.deepcopy(team)
    team.bound.builtin.wind.active[1] = False  # written from Python: the step reads it
    for t in (team, still):
        t.step(np.zeros((3, 6, 4)))
    assert np.all(team.bound.world.force[1] == 0.0) and np.abs(still.bound.world.force[1]).max() > 0.0
    np.testing.assert_array_equal(team.bound.world.force[[0, 2]], still.bound.world.force[[0, 2]])
    # the world inside the step is one StructRef over the same arrays (a tuple of 28 arrays
    # costs a reference to each at every stage call), and the plant's RK4 is compiled for it
    from numba.core import types

    from quadform_env.physics.kernel import plant_rk4_team_block
    from quadform_env.sim.engine import world_type_of

    world_type = world_type_of(team.bound)
    assert isinstance(world_type, types.StructRef) and len(world_type.field_dict) == len(team.bound.world)
    assert any(signature[1] == world_type for signature in plant_rk4_team_block.signatures)


@needs_numba
def test_a_team_runs_the_form_of_the_fused_step_for_its_size():
    """Teams of at most ``PIECE_AGENTS`` agents run the piece form (without effects in the
    nominal world), larger teams the staged one, serial or threaded by size: each team's
    compiled entry point is an overload of that function and not of the others."""
    from quadform_env.sim.engine import COMPILED_ENTRIES, PIECE_AGENTS, _runs_staged
    from quadform_env.sim.engine import fused_step_pieces as pieces
    from quadform_env.sim.engine import fused_step_staged as staged

    def entry_of(scenario, batch):
        task = FormationTask(scenario, batch, backend="numba")
        task.reset(0)
        (entry,) = task.team.__dict__[COMPILED_ENTRIES].values()
        return entry

    def entries(kernel):
        return {overload.entry_point for overload in kernel.overloads.values()}

    small = build_scenario("train", topology="ring", limits={"max_formation_error": 1e4})
    large = build_scenario("train", num_followers=700, topology="ring", limits={"max_formation_error": 1e4})
    from quadform_env.sim.engine import fused_step_nominal as nominal

    noisy = build_scenario("train", disturbances="noise")
    assert entry_of(small, 3) in entries(nominal.serial) - entries(pieces.serial) - entries(staged.serial)
    assert entry_of(small, 256) in entries(nominal.parallel) - entries(pieces.parallel) - entries(staged.parallel)
    assert entry_of(noisy, 3) in entries(pieces.serial) - entries(staged.serial)
    assert entry_of(large, 2) in entries(staged.parallel) - entries(pieces.parallel)
    assert 700 + 1 > PIECE_AGENTS
    assert not _runs_staged(Team(build_scenario("train", disturbances="noise"), 3))
    assert not _runs_staged(Team(small, 3))
    assert _runs_staged(Team(large, 1))


@needs_numba
def test_every_world_of_built_in_effects_runs_one_specialisation():
    """Every preset, the robust mixture and a user list of built-in effects (one option's longer
    outage schedule than another's included) call the same compiled overload of the fused
    step, serial and threaded: switching worlds compiles nothing. The nominal world runs the
    step without effects (``fused_step_nominal``), and a second effect of one type in a world
    (outside the built-in layout) gets its own."""
    from quadform_env.disturbances import PRESETS, LinkOutage, SwitchingTopology, Wind
    from quadform_env.sim.effects import EpisodeMixture
    from quadform_env.sim.engine import COMPILED_ENTRIES, fused_step_nominal
    from quadform_env.sim.engine import fused_step_pieces as pieces

    user = [Wind(mean=(1.0, 0.0, 0.0)), SwitchingTopology(schedule=(LinkOutage(0.1, 0.2, 0, "leader"),))]
    mixture = EpisodeMixture(options=((), (SwitchingTopology(),), tuple(user)), names=("a", "b", "c"))
    worlds = [*PRESETS, "robust", user, [mixture]]

    def entry(world, batch):
        scenario = build_scenario("train", **({} if world is None else {"disturbances": world}))
        task = FormationTask(scenario, batch, backend="numba")
        task.reset(0)
        task.step(np.zeros((batch, task.num_followers, 4)))
        return set(task.team.__dict__[COMPILED_ENTRIES].values())

    for batch in (3, 120):  # serial, and threaded (840 quadrotors)
        before = len(pieces.serial.overloads) + len(pieces.parallel.overloads)
        found = set().union(*(entry(world, batch) for world in worlds))
        assert len(found) == 1, found
        assert len(pieces.serial.overloads) + len(pieces.parallel.overloads) <= before + 1
        nominal = entry(None, batch)
        assert nominal.isdisjoint(found)
        kernel = fused_step_nominal.pick(batch * 7)
        assert nominal <= {overload.entry_point for overload in kernel.overloads.values()}
    twice = entry([Wind(), Wind(drag=0.3)], 3)
    assert twice.isdisjoint(entry("wind", 3))


@needs_numba
def test_one_team_a_batch_a_copy_and_read_only_actions_share_one_specialisation():
    """numba types a read-only array apart from a writeable one. A single team's constant
    reference (a broadcast, read-only), a copy's link tables (an unpickled array is writeable)
    and read-only actions must not each compile the fused step again: every team below calls
    the one overload of the first, in the nominal world and with effects."""
    import pickle

    from quadform_env.sim.engine import COMPILED_ENTRIES

    for options in ({}, {"disturbances": "robust"}):
        scenario = build_scenario("paper", **options)
        single, batch = Team(scenario, 1, backend="numba"), Team(scenario, 3, backend="numba")
        frozen = np.zeros((3, scenario.num_followers, 4))
        frozen.flags.writeable = False
        for team in (single, batch):
            team.reset(0)
            team.step(np.zeros((team.batch_size, team.num_followers, 4)))
        copy = pickle.loads(pickle.dumps(batch))
        assert all(not table.flags.writeable for table in copy.links)
        copy.step(frozen)
        entries = {entry for team in (single, batch, copy) for entry in team.__dict__[COMPILED_ENTRIES].values()}
        assert len(entries) == 1, options
        assert all(term.flags.writeable for term in single.reference_terms())


@needs_numba
def test_the_bound_is_exact_for_float32_values():
    """float32 entries are compared in float32 against the largest float32 at most the bound:
    0.1 rounds up in float32, so float32(0.1) is beyond a bound of 0.1 and the float32 below it
    within; 1e18 rounds down, so float32(1e18) is within 1e18."""
    from quadform_env.sim.stages.outputs import values_within

    tenth = np.float32(0.1)
    assert float(tenth) > 0.1
    assert not values_within(np.array([tenth]), 0.1)
    assert values_within(np.array([np.nextafter(tenth, np.float32(0))]), 0.1)
    assert values_within(np.array([np.float32(1e18)]), 1e18) == (float(np.float32(1e18)) <= 1e18)
    assert not values_within(np.array([np.float32(np.nan), 0.0], np.float32), np.inf)
    assert not values_within(np.array([np.float32(np.inf)]), 1e18)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_reset_refuses_initial_observations_beyond_the_bound(backend):
    """reset() raises, naming the teams, when the first observations are beyond the output
    bound (here 1 m, which every scattered start exceeds), and not under the default bound."""
    from quadform_env.sim.settings import configure_output_bound

    task = FormationTask(build_scenario("train"), 2, backend=backend)
    task.reset(0)
    configure_output_bound(task.team.settings, 1.0)
    with pytest.raises(ValueError, match=r"team\(s\) \[0, 1\] are not finite or exceed 1"):
        task.reset(0)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("world", [None, "robust"])
@pytest.mark.parametrize("batch", [80, 90])  # three pieces: serial, and threaded (630 quadrotors)
def test_a_partial_reset_into_the_steps_observations_is_the_full_reset(backend, world, batch):
    """``reset(teams=…, out=obs)`` (what the vector adapters' autoreset calls) returns what a
    reset without ``out`` returns, to the bit, and both batches go on to the same steps; the
    compiled engine recomputes, in each piece of teams (36 teams of 7 agents), only the run from
    its first to its last team reset, and leaves the other rows of ``out`` as they are, unless
    the last step went beyond the output bound (then the whole batch, as without ``out``). A
    wrong ``out`` is refused."""
    from quadform_env.sim.engine import PIECE_AGENTS

    scenario = build_scenario("train", **({} if world is None else {"disturbances": world}))
    tasks = [FormationTask(scenario, batch, backend=backend) for _ in range(2)]
    for task in tasks:
        task.reset(7)
    rng = np.random.default_rng(3)
    per_piece = PIECE_AGENTS // 7
    ended = np.zeros(batch, bool)
    ended[[3, 5, batch - 2]] = True  # in the first and the last piece
    untouched = [0, 6, per_piece + 1, batch - 1]  # outside the runs 3 … 5 and batch − 2 (a piece without one)
    for k in range(12):
        actions = rng.uniform(-1, 1, (batch, 6, 4))
        results = [task.step(actions) for task in tasks]
        np.testing.assert_array_equal(results[0].observations, results[1].observations)
        if k in (4, 9):
            out = results[0].observations
            markers = out[untouched + [4]].copy()
            out[untouched + [4]] = 7.0  # rows of teams not reset, team 4 inside the run 3 … 5
            into = tasks[0].reset(teams=ended, out=out)
            assert into is out
            skipped = backend == "numba"
            assert [(out[b] == 7.0).all() for b in untouched] == [skipped] * len(untouched)
            np.testing.assert_array_equal(out[4], markers[-1])  # recomputed, to what the step made
            out[untouched] = markers[:-1]
            np.testing.assert_array_equal(out, tasks[1].reset(teams=ended))
    out = tasks[0].step(np.zeros((batch, 6, 4))).observations
    tasks[1].step(np.zeros((batch, 6, 4)))
    tasks[0].team.beyond_bound = True  # as after a step beyond the bound: every row is recomputed
    out[per_piece + 1] = 7.0
    np.testing.assert_array_equal(tasks[0].reset(teams=ended, out=out), tasks[1].reset(teams=ended))
    with pytest.raises(ValueError, match="out must be"):
        tasks[0].reset(teams=ended, out=out[:, :3])
    with pytest.raises(ValueError, match="out must be"):
        tasks[0].reset(teams=ended, out=out.astype(np.float64 if out.dtype == np.float32 else np.float32))
