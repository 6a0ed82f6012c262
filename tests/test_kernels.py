"""The compiled kernels agree with the numpy reference."""

import numpy as np
import pytest
from conftest import random_states

from quadform_env.control.leader import Circle
from quadform_env.physics import hover_state, kernel, step, step_numpy
from quadform_env.sim.team import Termination
from quadform_env.task.config import build_scenario
from quadform_env.task.task import FormationTask

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason="numba is not installed")


@pytest.mark.parametrize("count", [1, 7, 300, kernel.PARALLEL_THRESHOLD + 37])
def test_physics_kernel_matches_numpy(rng, count):
    x = random_states(rng, count)
    r = rng.normal(size=(count, 4))
    np.testing.assert_allclose(step(x, r, 0.01, substeps=3), step_numpy(x, r, 0.01, substeps=3), rtol=1e-13, atol=1e-12)


def test_physics_kernel_along_a_trajectory(rng):
    a = b = random_states(rng, 7)
    for k in range(1000):
        r = 0.3 * np.sin(0.01 * k + np.arange(28).reshape(7, 4))
        a, b = step(a, r, 0.01, backend="numba"), step(b, r, 0.01, backend="numpy")
    np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-10)


def test_large_angles_fall_back_to_libm(rng):
    x = random_states(rng, 5)
    x[:, 10] = [1e6, -3e5, 2.5e5, np.pi * 1e4, 7.0]
    r = rng.normal(size=(5, 4))
    np.testing.assert_allclose(step(x, r, 0.01), step_numpy(x, r, 0.01), rtol=1e-13, atol=1e-12)


def test_float32_is_an_option_with_small_drift(rng):
    x = random_states(rng, 50)
    r = rng.normal(size=(50, 4))
    exact = step_numpy(x, r, 0.01)
    single = step(x.astype(np.float32), r.astype(np.float32), 0.01)
    assert single.dtype == np.float32
    relative = np.abs(single - exact) / np.maximum(1.0, np.abs(exact))
    assert 1e-9 < relative.max() < 1e-5


def test_broadcasting_and_shapes():
    x = hover_state([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    out = step(x, np.zeros(4), 0.01)
    assert out.shape == (2, 14)
    np.testing.assert_allclose(out, x, atol=1e-13)


@pytest.mark.parametrize("preset", ["train", "paper"])
@pytest.mark.parametrize("mode", ["snap", "residual"])
def test_fused_task_matches_numpy_task(preset, mode):
    scenario = build_scenario(preset, leader_reference=Circle() if preset == "train" else None)
    fused = FormationTask(scenario, batch_size=3, action_mode=mode, backend="numba")
    reference = FormationTask(scenario, batch_size=3, action_mode=mode, backend="numpy")
    np.testing.assert_allclose(
        fused.reset(np.random.default_rng(0)), reference.reset(np.random.default_rng(0)), atol=1e-12
    )
    rng = np.random.default_rng(1)
    for _ in range(150):
        actions = rng.uniform(-0.5, 0.5, (3, scenario.num_followers, 4))
        a, b = fused.step(actions), reference.step(actions)
        np.testing.assert_allclose(a.observations, b.observations, rtol=1e-12, atol=1e-11)
        np.testing.assert_allclose(a.rewards, b.rewards, rtol=1e-12, atol=1e-13)
        np.testing.assert_array_equal(a.terminated, b.terminated)
        for field in ("slot_distance", "velocity_distance", "yaw_error", "tilt"):
            np.testing.assert_allclose(
                getattr(fused.team.quantities, field), getattr(reference.team.quantities, field), atol=1e-11
            )
        np.testing.assert_array_equal(
            fused.team.quantities.agent_termination, reference.team.quantities.agent_termination
        )
        np.testing.assert_allclose(fused.team.leader_command, reference.team.leader_command, atol=1e-12)


def test_fused_task_matches_numpy_on_terminations():
    scenario = build_scenario("train", collision_distance=0.6)
    fused = FormationTask(scenario, batch_size=8, backend="numba", snap_limit=20.0)
    reference = FormationTask(scenario, batch_size=8, backend="numpy", snap_limit=20.0)
    fused.reset(np.random.default_rng(3))
    reference.reset(np.random.default_rng(3))
    rng = np.random.default_rng(4)
    seen = 0
    for _ in range(60):
        actions = rng.uniform(-1, 1, (8, 6, 4))
        a, b = fused.step(actions), reference.step(actions)
        np.testing.assert_array_equal(fused.team.quantities.termination, reference.team.quantities.termination)
        np.testing.assert_allclose(a.rewards, b.rewards, rtol=1e-8)  # strong random inputs: chaotic
        seen |= int(np.bitwise_or.reduce(fused.team.quantities.termination))
    assert seen & int(Termination.COLLISION)


def test_the_closed_loop_is_vectorised_across_quadrotors():
    """The closed-loop right-hand side compiles to packed double-precision arithmetic: divisions
    and multiplications on vectors of doubles in the LLVM IR (a fresh, uncached compile, since
    numba cannot inspect cached code). An inner loop, an aliasing check per row or Python's
    zero-division check would each leave the loop scalar."""
    import re

    from numba import njit

    from quadform_env.physics.params import QuadrotorParams

    fresh = njit(error_model="numpy")(kernel.closed_loop_rhs_lanes.py_func)
    scratch = np.zeros(kernel.SCRATCH_SIZE)
    rows = scratch.reshape(-1, kernel.BLOCK)
    rows[kernel.LANE_STAGE : kernel.LANE_STAGE + 14] = hover_state(np.zeros(3))[:, None]
    rows[kernel.LANE_COMMAND + 2] = 1.0  # snap of 1 m/s⁴ along z (down)
    fresh(scratch, kernel.BLOCK, kernel.constants(QuadrotorParams())[0])
    ir = next(iter(fresh.inspect_llvm().values()))
    # ζ/M, 2ξ/M, u2/ζ and u3/(ζ cos φ) per quadrotor
    assert len(re.findall(r"fdiv <\d+ x double>", ir)) >= 4
    assert len(re.findall(r"fmul <\d+ x double>", ir)) > 100
    from quadform_env.physics import layout

    derivative = rows[kernel.LANE_K : kernel.LANE_K + 14]
    params = QuadrotorParams()
    np.testing.assert_allclose(derivative[layout.THRUST_RATE], -params.mass)  # at hover ξ' = ū1 = −M r̄_z
    others = np.delete(derivative, layout.THRUST_RATE, axis=0)
    np.testing.assert_allclose(others, 0.0, atol=1e-12)
