"""Regression tests of the defects of issue 32 (hardening, second pass): one test per defect,
each failing on the code before its fix."""

import importlib.util
import math

import gymnasium
import numpy as np
import pytest

import quadform_env  # noqa: F401 - registers the Gymnasium ids
from quadform_env import formation_v0
from quadform_env.control.certificate import consensus_spectrum, stability_certificate
from quadform_env.control.formation import Formation
from quadform_env.control.gains import FollowerGains
from quadform_env.control.graph import Topology
from quadform_env.control.leader import Circle, ConstantSnap, FigureEight, Waypoints
from quadform_env.envs.gym_team import FormationTeamEnv
from quadform_env.envs.sb3 import FormationVecEnv
from quadform_env.envs.vector import FormationVectorEnv
from quadform_env.sim.scenario import SafetyLimits
from quadform_env.sim.team import Termination
from quadform_env.task.config import build_task
from quadform_env.task.task import OUTPUT_BOUND

N = 6
#: The paper's ring (follower i listens to i − 1 and i + 1) with every link weight 1e308.
RING = np.roll(np.eye(N), 1, 1) + np.roll(np.eye(N), -1, 1)


# ------------------------------------------------------------------------------- defect 1
def test_a_partial_reset_judges_only_the_teams_reset_and_keeps_overflowed_teams_clipped():
    """The issue's reproducer: with wide-open limits, teams of 256 end step 20 with states near
    1e290 while another team (ended at step 19) is reset. The reset raised "initial
    observations of team(s) [...]" naming the blown teams at that step and every later one, and
    the refresh dropped their OVERFLOW bit (code 56 instead of 184). (Seed 77 gives the case
    with the per-team streams: teams 219 and 250 blown, team 174 reset.)"""
    limits = SafetyLimits(max_tilt=0.999 * math.pi, thrust_range=(1e-9, 1e9), max_rate=1e9, max_formation_error=1e9)
    env = gymnasium.make_vec("quadform/Formation-v0", num_envs=256, snap_limit=20.0, limits=limits)
    env.reset(seed=77)
    rng = np.random.default_rng(77)
    a = rng.choice([-1.0, 1.0], size=(256, 24)).astype(np.float32)
    for _ in range(21):
        a[rng.random(a.shape) < 0.05] *= -1
        obs, rewards, terminated, _, infos = env.step(a.copy())
    task = env.unwrapped.task
    blown = np.abs(task.team.state.reshape(256, -1)).max(axis=1) > 1e200
    assert np.flatnonzero(blown).tolist() == [219, 250]  # the reproducer's case: their states stay in the physics
    assert terminated[blown].all() and (infos["termination"][blown] & Termination.OVERFLOW).all()
    for values in (obs, rewards, *infos.values()):  # everything returned is within the bound
        assert np.isfinite(values).all() and np.abs(values).max() <= OUTPUT_BOUND
    assert np.abs(obs[blown]).max() == np.float32(OUTPUT_BOUND)  # returned clipped, not zeroed
    assert not terminated[174] and infos["time_s"][174] == 0.0  # team 174 was reset in this step
    obs, rewards, terminated, _, infos = env.step(a.copy())  # and the env goes on
    assert not terminated[blown].any() and (infos["time_s"][blown] == 0.0).all()  # 219 and 250 reset
    assert np.abs(obs[blown]).max() < 1e3 and np.abs(task.team.state[blown]).max() < 1e3


# ------------------------------------------------------------------------------- defect 3
def _steps(make, actions, seed=0):
    """The outputs of one reset and two steps of a fresh env from ``make()``, with ``actions``."""
    env = make()
    out = [env.reset(seed=seed) if not isinstance(env, FormationVecEnv) else env.reset()]
    for _ in range(2):
        out.append(env.step(actions))
    return out


def _assert_same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            _assert_same(a[key], b[key])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _assert_same(x, y)
    else:
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_big_endian_actions_are_converted_to_native_order_by_every_adapter():
    """``np.zeros((12, 4), ">f4")`` crashed numba (non-precise type pyobject) in
    FormationVecEnv.step and FormationTask.step; every adapter now steps a big-endian array
    bitwise as its native twin."""
    rng = np.random.default_rng(0)
    values = rng.uniform(-1.0, 1.0, (2, N, 4))
    for dtype in (">f4", ">f8", ">i4"):
        big = (values * (1 if dtype[1] == "f" else 0)).astype(dtype)
        native = big.astype(big.dtype.newbyteorder("="))
        assert not big.dtype.isnative and np.array_equal(big, native)

        def task_steps(actions):
            task = build_task(batch_size=2)
            task.reset(0)
            return [vars(task.step(actions)) for _ in range(2)]

        _assert_same(task_steps(big), task_steps(native))
        sb3 = lambda: FormationVecEnv(num_teams=2, seed=0)  # noqa: E731
        _assert_same(_steps(sb3, big.reshape(12, 4)), _steps(sb3, native.reshape(12, 4)))
        vector = lambda: FormationVectorEnv(num_envs=2)  # noqa: E731
        _assert_same(_steps(vector, big.reshape(2, 24)), _steps(vector, native.reshape(2, 24)))
        made = lambda: gymnasium.make_vec("quadform/Formation-v0", num_envs=2)  # noqa: E731
        _assert_same(_steps(made, big.reshape(2, 24)), _steps(made, native.reshape(2, 24)))
        _assert_same(_steps(FormationTeamEnv, big[0].reshape(24)), _steps(FormationTeamEnv, native[0].reshape(24)))
        agents = [f"follower_{i}" for i in range(N)]
        parallel = formation_v0.parallel_env
        _assert_same(
            _steps(parallel, dict(zip(agents, big[0], strict=True))),
            _steps(parallel, dict(zip(agents, native[0], strict=True))),
        )
        observed = []
        for actions in (big[0], native[0]):
            aec = formation_v0.env()
            aec.reset(seed=0)
            for action in actions:
                aec.step(action)
            observed.append([aec.observe(agent) for agent in agents])
        _assert_same(*observed)


# ------------------------------------------------------------------------------- defect 4
def test_leader_references_far_beyond_the_derivative_bound_give_the_clear_error_not_an_overflow():
    """``Circle(period=1e-300)`` raised OverflowError from ω**k in Python floats (any period
    below about 1e-154); it gets the ValueError of ``Circle(period=1e-6)``. So do the figure
    eight, and the constant snap beyond the same bound; a very long segment no longer overflows."""
    for period in (1e-6, 1e-155, 1e-300, 5e-324):
        with pytest.raises(ValueError, match=r"the circle period .* asks for a peak velocity of .* above 1e\+06"):
            Circle(period=period)
        with pytest.raises(ValueError, match=r"the figure eight period .* asks for a peak velocity"):
            FigureEight(period=period)
    with pytest.raises(ValueError, match=r"the circle period 1e-100 s asks for a peak"):
        Circle(radius=1e-300, period=1e-100)  # ω⁴ overflows, the radius does not make up for it
    with pytest.raises(ValueError, match=r"the constant snap \[1e\+308, 0.0\] m/s\^4 asks for a peak snap"):
        ConstantSnap((1e308, 0.0))
    assert Waypoints([[0.0, 0.0], [1.0, 0.0]], segment_time=1e200).segment_time == 1e200  # T**2 overflowed
    assert Circle(period=1e300).period == 1e300 and ConstantSnap((1e6, 0.0)).snap[0] == 1e6


# ------------------------------------------------------------------------------- defect 5
def test_link_weights_and_slot_offsets_beyond_the_output_bound_are_refused_at_construction():
    """They built, and ``reset()`` blamed initial_state and leader_reference; now the
    construction refuses them and names the option (the bound is OUTPUT_BOUND: every weight is
    returned in the observations, and so is each follower's position p_L + d_iL)."""
    with pytest.raises(ValueError, match=r"^topology: link weights must be at most 1e\+18 .* got 1e\+308"):
        formation_v0.parallel_env(topology=Topology(1e308 * RING, [1, 0, 0, 1, 0, 0]))
    with pytest.raises(ValueError, match=r"^topology: .* got 1e\+19 \(H_a of follower_3\)"):
        FormationVecEnv(num_teams=1, topology=Topology(RING, [1, 0, 0, 1e19, 0, 0]))
    with pytest.raises(ValueError, match=r"^formation: slot offsets must be at most 1e\+18 m .* got 1e\+19 m"):
        formation_v0.parallel_env(num_followers=2, formation=Formation([[1e19, 0, 0], [0, 1e19, 0]]))
    with pytest.raises(ValueError, match=r"^formation: .* got -2e\+18 m \(slot of follower_1, axis z\)"):
        FormationTeamEnv(num_followers=2, formation=Formation([[1.0, 0, 0], [0, 0, -2e18]]))
    env = formation_v0.parallel_env(topology=Topology(1e18 * RING, [1e18, 0, 0, 1, 0, 0]))  # at the bound: fine
    obs, _ = env.reset(seed=0)
    assert np.isfinite(obs["follower_0"]).all() and obs["follower_0"].max() == np.float32(1e18)


# ------------------------------------------------------------------------------- defect 6
def test_the_certificate_never_leaks_linalg_error_and_names_the_topology_weights(monkeypatch):
    """With weights of 1e308 the certificate's K overflowed to inf and numpy raised
    ``LinAlgError: Eigenvalues did not converge`` (also from ``action_mode="residual"``). The
    spectrum of K⁻¹(L + H̄) does not change when all weights scale together: it is computed from
    the weights over the largest, and an env refuses such weights by name."""
    with pytest.raises(ValueError, match=r"^topology: link weights"):
        formation_v0.parallel_env(topology=Topology(1e308 * RING, [1e308, 0, 0, 1e308, 0, 0]), action_mode="residual")
    huge = Topology(1e308 * RING, [1e308, 0, 0, 1e308, 0, 0])
    np.testing.assert_allclose(consensus_spectrum(huge), consensus_spectrum(Topology.paper()), rtol=1e-12)
    certificate, paper = stability_certificate(huge), stability_certificate(Topology.paper())
    assert certificate.stable and certificate.verdict == paper.verdict
    assert certificate.position.max_real_part == pytest.approx(paper.position.max_real_part, rel=1e-9)
    directed = Topology(1e308 * np.roll(np.eye(N), 1, 1), [1.0] + [0.0] * (N - 1))
    assert directed.directed  # the sums overflowed to inf, and the graph read as undirected

    def no_convergence(*args, **kwargs):
        raise np.linalg.LinAlgError("Eigenvalues did not converge")

    monkeypatch.setattr(np.linalg, "eigvalsh", no_convergence)
    with pytest.raises(ValueError, match=r"topology 'paper' cannot be computed .* check the topology's weights"):
        stability_certificate(Topology.paper())


# ------------------------------------------------------------------------------- defect 7
def _seeded_adapters():
    """(name, seed -> the adapter seeded with it) for every adapter that takes a seed."""
    yield "parallel", lambda seed: formation_v0.parallel_env().reset(seed=seed)
    yield "aec", lambda seed: formation_v0.env().reset(seed=seed)
    yield "team", lambda seed: FormationTeamEnv().reset(seed=seed)
    yield "vector", lambda seed: FormationVectorEnv(num_envs=2).reset(seed=seed)
    yield "vector list", lambda seed: FormationVectorEnv(num_envs=2).reset(seed=[seed, 1])
    yield "make_vec", lambda seed: gymnasium.make_vec("quadform/Formation-v0", num_envs=2).reset(seed=seed)
    yield "sb3", lambda seed: FormationVecEnv(num_teams=1, seed=seed)
    yield "sb3.seed", lambda seed: FormationVecEnv(num_teams=1).seed(seed)
    from training.rllib.envs import BatchedTeams

    yield "rllib", lambda seed: BatchedTeams(1, seed)
    yield "rllib.seed", lambda seed: BatchedTeams(1).seed(seed)
    if importlib.util.find_spec("torchrl") is not None:
        from quadform_env.envs.torchrl import FormationTorchRLEnv

        yield "torchrl", lambda seed: FormationTorchRLEnv(num_teams=1, seed=seed)
        yield "torchrl.set_seed", lambda seed: FormationTorchRLEnv(num_teams=1).set_seed(seed)


@pytest.mark.parametrize(
    ("seed", "error", "message"),
    [
        (-1, ValueError, r"seed(\[0\])? must be an integer >= 0, got -1"),
        (True, TypeError, r"seed(\[0\])? must be an integer >= 0, got True \(bool\)"),
        (1.0, TypeError, r"seed(\[0\])? must be an integer >= 0, got 1.0 \(float\)"),
        ("3", TypeError, r"seed(\[0\])? must be an integer >= 0, got '3' \(str\)"),
    ],
    ids=["negative", "bool", "float", "string"],
)
def test_seeds_are_checked_alike_by_every_adapter(seed, error, message):
    """``reset(seed=-1)`` gave numpy's message without naming the seed, ``reset(seed=True)``
    silently seeded with 1; every adapter now checks its seeds as FormationVecEnv(seed=...) did."""
    for name, seeded in _seeded_adapters():
        with pytest.raises(error, match=message):
            seeded(seed)
            pytest.fail(f"{name} took the seed {seed!r}")


def test_numpy_integer_seeds_seed_like_python_ints():
    first = formation_v0.parallel_env().reset(seed=np.int64(5))[0]["follower_0"]
    again = formation_v0.parallel_env().reset(seed=5)[0]["follower_0"]
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(FormationTeamEnv().reset(seed=np.uint8(5))[0], FormationTeamEnv().reset(seed=5)[0])


# ------------------------------------------------------------------------------- defect 8
def test_a_bool_in_an_action_list_is_refused_like_a_bool_array_naming_the_agent():
    """``{"follower_2": [True, 0, 0, 0]}`` was read as [1, 0, 0, 0] while bool arrays were refused."""
    parallel = formation_v0.parallel_env()
    parallel.reset(seed=0)
    actions = {agent: np.zeros(4) for agent in parallel.agents}
    for bad in ([True, 0, 0, 0], [0.0, 0.5, np.True_, 0.0], (0, 0, 0, False)):
        with pytest.raises(TypeError, match=r"^action of follower_2 must hold real numbers .* got a bool at entry"):
            parallel.step(actions | {"follower_2": bad})
    with pytest.raises(TypeError, match=r"^action of follower_2 must hold real numbers .* got dtype bool"):
        parallel.step(actions | {"follower_2": np.array([True, False, False, False])})  # alike
    aec = formation_v0.env()
    aec.reset(seed=0)
    with pytest.raises(TypeError, match=r"^action of follower_0 .* got a bool at entry 0"):
        aec.step([True, 0, 0, 0])
    team = FormationTeamEnv()
    team.reset(seed=0)
    with pytest.raises(TypeError, match=r"^action must hold real numbers .* got a bool at follower_1 entry 2"):
        team.step([0.0] * 6 + [False] + [0.0] * 17)
    vector = FormationVectorEnv(num_envs=2)
    vector.reset(seed=0)
    with pytest.raises(TypeError, match=r"got a bool at team 1, follower_0 entry 0"):
        vector.step([[0.0] * 24, [True] + [0.0] * 23])
    sb3 = FormationVecEnv(num_teams=1, seed=0)
    sb3.reset()
    with pytest.raises(TypeError, match=r"got a bool at team 0, follower_5 entry 3"):
        sb3.step_async([[0.0] * 4] * 5 + [[0.0, 0.0, 0.0, True]])
    with pytest.raises(TypeError, match=r"got a bool at team 0, follower_0 entry 1"):
        build_task(batch_size=1).step([[[0, np.bool_(True), 0, 0]] + [[0, 0, 0, 0]] * 5])
    parallel.step(actions | {"follower_2": [1, 0, 0, 0]})  # integers are numbers and stay accepted


# ------------------------------------------------------------------------------- defect 9
@pytest.mark.parametrize(
    ("build", "name"),
    [
        (lambda: build_task(action_mode="setpoint", setpoint_bounds="abcd"), "setpoint_bounds"),
        (lambda: build_task(action_mode="setpoint", setpoint_bounds=("1", "1", "1", "1")), "setpoint_bounds"),
        (lambda: build_task(action_mode="setpoint", setpoint_bounds={"dp": 1.0}), "setpoint_bounds"),
        (lambda: build_task(action_mode="gains", gain_box=[("a", "b")] * 6), "gain_box"),
        (lambda: build_task(action_mode="gains", gain_box=None), "gain_box"),
        (lambda: build_task(action_mode="gains", gain_box=True), "gain_box"),
        (lambda: Topology("abcd", [1.0]), "adjacency"),
        (lambda: Topology(RING, "abcdef"), "leader_access"),
        (lambda: Formation("abc"), "formation offsets"),
        (lambda: Waypoints("abcd"), "waypoints"),
        (lambda: ConstantSnap("ab"), "snap"),
        (lambda: FollowerGains(position="abcd"), r"FollowerGains.position \(alpha_p\)"),
    ],
)
def test_numeric_options_that_are_not_numbers_name_the_option(build, name):
    """``setpoint_bounds="abcd"`` said "could not convert string to float: 'abcd'" (numpy's
    words), and so did the gain box, the topology, the formation, the waypoints, the constant
    snap and the gains; strings of digits were silently converted."""
    with pytest.raises(ValueError, match=rf"^{name} must be real numbers, got "):
        build()
