"""Observation bounds: their values follow the limits, and rollouts stay inside them."""

import math

import numpy as np
import pytest

from quadform_env import formation_v0
from quadform_env.envs.spaces import observation_bounds
from quadform_env.sim.scenario import SafetyLimits
from quadform_env.task.config import build_task

UNBOUNDED = {"x", "y", "z", "vx", "vy", "vz", "jx", "jy", "jz", "yaw"}


def _bounds_by_name(task):
    low, high = observation_bounds(task)
    names = task.layout.names()
    return {name: (lo, hi) for name, lo, hi in zip(names, low, high, strict=True)}


def test_bounds_follow_the_limits_and_the_graph():
    task = build_task(snap_limit=2.0, yaw_accel_limit=0.5)  # ring of six, leader heard by 0 and 3
    b = _bounds_by_name(task)
    g = 9.81
    close = lambda pair, lo, hi: pair == pytest.approx((lo, hi), rel=1e-8, abs=1e-8)  # noqa: E731
    assert close(b["own.ax"], -3 * g * math.sin(math.radians(60)), 3 * g * math.sin(math.radians(60)))
    assert close(b["own.az"], g - 3 * g, g - 0.1 * g * 0.5)  # thrust 0.1 … 3 M g, cos 60° = 0.5
    assert close(b["own.yaw_rate"], -10.0, 10.0)
    assert close(b["own.snap_x"], -2.0, 2.0) and close(b["own.yaw_accel"], -0.5, 0.5)
    assert close(b["leader.rel.x"], -100.0, 100.0) and close(b["neighbour1.rel.y"], -200.0, 200.0)
    assert close(b["leader.weight"], 0.0, 1.0) and close(b["neighbour2.mask"], 0.0, 1.0)
    width = g * 3 - g * 0.05
    assert close(b["neighbour2.rel.az"], -width, width)
    assert close(b["leader.rel.yaw_rate"], -20.0, 20.0)
    assert close(b["neighbour1.snap_z"], -2.0, 2.0)
    assert b["leader.snap_x"] == (-np.inf, np.inf)  # law (21) is not saturated
    infinite = {name for name, (lo, hi) in b.items() if not (np.isfinite(lo) and np.isfinite(hi))}
    expected = {f"own.{n}" for n in UNBOUNDED} | {f"leader.{c}" for c in ("snap_x", "snap_y", "snap_z", "yaw_accel")}
    for prefix in ("leader", "neighbour1", "neighbour2"):
        expected |= {f"{prefix}.rel.{n}" for n in UNBOUNDED - {"x", "y", "z"}}
    assert infinite == expected

    limits = SafetyLimits(max_tilt=math.radians(120), max_formation_error=5.0)  # past 90°: thrust axis may point up
    b = _bounds_by_name(build_task(limits=limits))
    assert close(b["own.ax"], -3 * g, 3 * g)
    assert close(b["own.az"], g - 3 * g, g + 3 * g * 0.5)  # cos 120° = −0.5 with the largest thrust
    assert close(b["leader.rel.z"], -5.0, 5.0)


@pytest.mark.parametrize("options", [{}, {"scenario": "paper", "max_cycles": 1500}, {"action_mode": "residual"}])
def test_every_observation_of_a_state_within_the_limits_is_inside_the_box(options):
    """Random actions (full and small) and the reference law (zero residual) on 32 teams."""
    task = build_task(batch_size=32, **options)
    low, high = observation_bounds(task)
    rng = np.random.default_rng(1)
    obs = task.reset(1)
    assert ((obs >= low) & (obs <= high)).all()
    live_seen = terminated_seen = 0
    for step in range(task.max_cycles):
        scale = 0.0 if options.get("action_mode") == "residual" else (1.0 if step % 3 else 0.2)
        result = task.step(scale * rng.uniform(-1.0, 1.0, (32, task.num_followers, 4)))
        inside = ((result.observations >= low) & (result.observations <= high)).all(axis=-1)
        live = ~result.terminated
        assert inside[live].all(), np.argwhere(~inside & live[:, None])[:3]
        live_seen += int(live.sum())
        terminated_seen += int(result.terminated.sum())
        done = result.terminated | result.truncated
        if done.any():
            task.reset(teams=done)
    assert live_seen > 1000
    if not options:
        assert terminated_seen > 0  # random snaps end episodes: the terminal states were checked too


def test_the_observation_that_ends_an_episode_may_leave_the_box():
    """The documented exception: a constant yaw acceleration of 50 rad/s² passes the 10 rad/s
    rate limit within one control step; that step's observation shows the rate."""
    task = build_task(yaw_accel_limit=50.0)
    low, high = observation_bounds(task)
    task.reset(0)
    action = np.zeros((1, task.num_followers, 4))
    action[..., 3] = 1.0
    for _ in range(10):
        result = task.step(action)
        if result.terminated[0]:
            break
    assert result.terminated[0] and task.describe_termination() == "angular rate limit"
    outside = (result.observations[0] < low) | (result.observations[0] > high)
    names = np.array(task.layout.names())
    assert set(names[outside.any(axis=0)]) == {"own.yaw_rate"}


def test_every_adapter_reports_the_bounds():
    from quadform_env.envs.sb3 import FormationVecEnv

    task = build_task()
    low, high = observation_bounds(task)
    env = formation_v0.parallel_env()
    low32, high32 = low.astype(np.float32), high.astype(np.float32)  # the default float32 spaces
    assert env.observation_space("follower_0").dtype == np.float32
    assert np.array_equal(env.observation_space("follower_0").low, low32)
    wide = formation_v0.parallel_env(observation_dtype="float64")
    assert np.array_equal(wide.observation_space("follower_0").low, low)
    assert np.array_equal(FormationVecEnv(num_teams=2).observation_space.high, high32)
    import gymnasium

    team = gymnasium.make("quadform/Formation-v0")
    assert np.array_equal(team.observation_space.low, np.tile(low32, 6))
    vector = gymnasium.make_vec("quadform/Formation-v0", num_envs=3)
    assert vector.observation_space.shape == (3, 6 * low.size)
    assert np.array_equal(vector.single_observation_space.high, np.tile(high32, 6))
