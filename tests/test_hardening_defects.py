"""Regression tests of the defects of issue 32 (hardening, second pass): one test per defect,
each failing on the code before its fix."""

import math

import gymnasium
import numpy as np
import pytest

import quadform_env  # noqa: F401 - registers the Gymnasium ids
from quadform_env.sim.scenario import SafetyLimits
from quadform_env.sim.team import Termination
from quadform_env.task.task import OUTPUT_BOUND


# ------------------------------------------------------------------------------- defect 1
def test_a_partial_reset_judges_only_the_teams_reset_and_keeps_overflowed_teams_clipped():
    """The issue's reproducer: with wide-open limits, teams 146 and 232 of 256 end step 20 with
    states near 1e290 while team 68 (ended at step 19) is reset. The reset raised "initial
    observations of team(s) [146, 232]" at that step and every later one, and the refresh
    dropped their OVERFLOW bit (code 56 instead of 184)."""
    limits = SafetyLimits(max_tilt=0.999 * math.pi, thrust_range=(1e-9, 1e9), max_rate=1e9, max_formation_error=1e9)
    env = gymnasium.make_vec("quadform/Formation-v0", num_envs=256, snap_limit=20.0, limits=limits)
    env.reset(seed=73)
    rng = np.random.default_rng(73)
    a = rng.choice([-1.0, 1.0], size=(256, 24)).astype(np.float32)
    for _ in range(21):
        a[rng.random(a.shape) < 0.05] *= -1
        obs, rewards, terminated, truncated, infos = env.step(a.copy())
    task = env.unwrapped.task
    blown = np.abs(task.team.state.reshape(256, -1)).max(axis=1) > 1e200
    assert np.flatnonzero(blown).tolist() == [146, 232]  # the reproducer's case: their states stay in the physics
    assert terminated[blown].all() and (infos["termination"][blown] & Termination.OVERFLOW).all()
    for values in (obs, rewards, *infos.values()):  # everything returned is within the bound
        assert np.isfinite(values).all() and np.abs(values).max() <= OUTPUT_BOUND
    assert np.abs(obs[blown]).max() == np.float32(OUTPUT_BOUND)  # returned clipped, not zeroed
    assert not terminated[68] and infos["time_s"][68] == 0.0  # team 68 was reset in this step
    obs, rewards, terminated, truncated, infos = env.step(a.copy())  # and the env goes on
    assert not terminated[blown].any() and (infos["time_s"][blown] == 0.0).all()  # 146 and 232 reset
    assert np.abs(obs[blown]).max() < 1e3 and np.abs(task.team.state[blown]).max() < 1e3
