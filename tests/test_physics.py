"""The model, the inner loop and the RK4 step, checked numerically."""

import numpy as np
import pytest
from conftest import random_states
from scipy.integrate import solve_ivp

from quadform_env.physics import (
    QuadrotorParams,
    SingularityFlag,
    closed_loop_derivative,
    decoupling,
    flat_outputs,
    hover_state,
    inner_loop,
    layout,
    model,
    singularity_flags,
    step,
)

PARAMS = QuadrotorParams()


def flat_rate(state, U, params=PARAMS, h=1e-6):
    """d/dt of the flat outputs along the model flow, by central differences."""
    f = model(state, U, params)
    (Sp, sp), (Sm, sm) = flat_outputs(state + h * f, params), flat_outputs(state - h * f, params)
    return (Sp - Sm) / (2 * h), (sp - sm) / (2 * h)


def test_params_defaults_and_validation():
    assert (PARAMS.mass, PARAMS.inertia_xx, PARAMS.inertia_yy, PARAMS.inertia_zz, PARAMS.gravity) == (
        1.5,
        0.03,
        0.03,
        0.04,
        9.81,
    )
    assert PARAMS.hover_thrust == pytest.approx(14.715)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="mass"):
            QuadrotorParams(mass=bad)
    with pytest.raises(TypeError, match="inertia_zz"):
        QuadrotorParams(inertia_zz="0.04")
    with pytest.raises(AttributeError):
        PARAMS.mass = 2.0


def test_flat_outputs_are_time_derivatives_of_each_other(rng):
    x = random_states(rng, 300)
    U = rng.normal(size=(300, 4))
    S, s = flat_outputs(x)
    dS, ds = flat_rate(x, U)
    np.testing.assert_allclose(dS[:, :3], S[:, 1:], atol=1e-7)
    np.testing.assert_allclose(ds[:, 0], s[:, 1], atol=1e-7)


def test_decoupling_matches_finite_differences(rng):
    """p'''' = b̄ + Δ̄ U and ψ'' = b4 + Δ4 U at 300 random states, each column of Δ by FD."""
    x = random_states(rng, 300)
    delta, b = decoupling(x)
    dS0, ds0 = flat_rate(x, np.zeros((300, 4)))
    np.testing.assert_allclose(b[:, :3], dS0[:, 3], atol=2e-7, rtol=1e-7)
    np.testing.assert_allclose(b[:, 3], ds0[:, 1], atol=1e-8)
    for k in range(4):
        U = np.zeros((300, 4))
        U[:, k] = 1.0
        dS, ds = flat_rate(x, U)
        np.testing.assert_allclose(delta[:, :3, k], dS[:, 3] - dS0[:, 3], atol=5e-7, rtol=1e-6)
        np.testing.assert_allclose(delta[:, 3, k], ds[:, 1] - ds0[:, 1], atol=1e-8)


def test_decoupling_determinant_closed_form(rng):
    x = random_states(rng, 300)
    delta, _ = decoupling(x)
    m, ixx, iyy, izz = PARAMS.mass, PARAMS.inertia_xx, PARAMS.inertia_yy, PARAMS.inertia_zz
    expected = -(x[:, layout.THRUST] ** 2) * np.cos(x[:, layout.ROLL]) / (m**3 * ixx * iyy * izz)
    np.testing.assert_allclose(np.linalg.det(delta), expected, rtol=1e-12)


def test_inner_loop_inverts_decoupling(rng):
    x = random_states(rng, 300)
    r = rng.normal(size=(300, 4))
    delta, b = decoupling(x)
    U = inner_loop(x, r)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", delta, U) + b, r, atol=1e-12)
    np.testing.assert_allclose(U, np.linalg.solve(delta, (r - b)[..., None])[..., 0], rtol=1e-9, atol=1e-9)


def test_cos_theta_zero_is_not_singular():
    x = hover_state([0.0, 0.0, 0.0])
    x[layout.PITCH] = np.pi / 2
    delta, _b = decoupling(x)
    assert abs(np.linalg.det(delta)) > 1e5
    assert singularity_flags(x) == SingularityFlag.OK


def reference_snap(t):
    w = 1.5
    return np.array(
        [w**4 * np.cos(w * t), w**4 * np.sin(1.3 * w * t), 0.5 * w**4 * np.cos(0.7 * w * t), np.cos(0.9 * t)]
    )


def mean_rate_error(dt, horizon=4.0):
    """Largest |mean snap over a step − r̄| and |mean yaw acceleration − r4|, and the max tilt."""
    x = hover_state([0.0, 0.0, 0.0])
    snap_err = yaw_err = tilt = 0.0
    for k in range(round(horizon / dt)):
        r = reference_snap(k * dt)
        S0, s0 = flat_outputs(x)
        x = step(x, r, dt)
        S1, s1 = flat_outputs(x)
        snap_err = max(snap_err, np.abs((S1[3] - S0[3]) / dt - r[:3]).max())
        yaw_err = max(yaw_err, abs((s1[1] - s0[1]) / dt - r[3]))
        tilt = max(tilt, np.arccos(np.cos(x[layout.ROLL]) * np.cos(x[layout.PITCH])))
    return snap_err, yaw_err, tilt


def test_closed_loop_realises_integrator_chains():
    """Mean snap over each step equals r̄ (and ψ̈ equals r4); the error is O(dt⁴)."""
    snap_coarse, yaw_coarse, tilt = mean_rate_error(0.01)
    snap_fine, _yaw_fine, _ = mean_rate_error(0.005)
    assert np.degrees(tilt) > 45.0  # a trajectory far from hover
    assert snap_coarse < 1e-6 and yaw_coarse < 1e-6
    assert 12.0 < snap_coarse / snap_fine < 20.0


def test_hover_is_an_equilibrium():
    x = hover_state([1.0, -2.0, 3.0], yaw=0.7)
    np.testing.assert_allclose(closed_loop_derivative(x, np.zeros(4)), 0.0, atol=1e-14)
    np.testing.assert_allclose(step(x, np.zeros(4), 0.05, substeps=3), x, atol=1e-13)
    S, _s = flat_outputs(x)
    np.testing.assert_allclose(S[1:], 0.0, atol=1e-14)


def test_batch_equals_one_by_one(rng):
    x = random_states(rng, 24).reshape(2, 3, 4, 14)
    r = rng.normal(size=(2, 3, 4, 4))
    batched = step(x, r, 0.02, substeps=2)
    for idx in np.ndindex(2, 3, 4):
        np.testing.assert_allclose(batched[idx], step(x[idx], r[idx], 0.02, substeps=2), rtol=0, atol=1e-13)


def test_step_matches_solve_ivp(rng):
    """RK4 with the held input against DOP853 at tight tolerance on the nonlinear closed loop."""
    x0 = random_states(rng, 1)[0]
    dt = 0.01
    x_ref = x0.copy()
    x_rk = {2: x0.copy(), 4: x0.copy()}
    for k in range(200):
        r = 0.3 * reference_snap(k * dt)
        for substeps in x_rk:
            x_rk[substeps] = step(x_rk[substeps], r, dt, substeps=substeps)
        sol = solve_ivp(
            lambda t, y, r=r: closed_loop_derivative(y, r), (0.0, dt), x_ref, method="DOP853", rtol=1e-13, atol=1e-13
        )
        x_ref = sol.y[:, -1]
    err2, err4 = (np.abs(x_rk[n] - x_ref).max() for n in (2, 4))
    assert err2 < 1e-7
    assert 10.0 < err2 / err4 < 20.0  # fourth order: halving the substep cuts the error 16x


def test_step_rejects_bad_arguments():
    x = hover_state([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="state must have shape"):
        step(np.zeros(13), np.zeros(4), 0.01)
    with pytest.raises(ValueError, match="r must have shape"):
        step(x, np.zeros(3), 0.01)
    with pytest.raises(ValueError, match="dt"):
        step(x, np.zeros(4), -0.01)
    with pytest.raises(ValueError, match="substeps"):
        step(x, np.zeros(4), 0.01, substeps=0)
    with pytest.raises(ValueError, match="finite"):
        hover_state([0.0, np.nan, 0.0])


@pytest.mark.parametrize(
    "index, value, flag",
    [
        (layout.THRUST, 0.0, SingularityFlag.LOW_THRUST),
        (layout.THRUST, 1e-3 * PARAMS.hover_thrust, SingularityFlag.LOW_THRUST),
        (layout.THRUST, -1e-4, SingularityFlag.LOW_THRUST),
        (layout.ROLL, np.pi / 2, SingularityFlag.ROLL_SINGULAR),
        (layout.ROLL, np.pi / 2 - 1e-3, SingularityFlag.ROLL_SINGULAR),
        (layout.VELOCITY.start, np.nan, SingularityFlag.NONFINITE),
        (layout.YAW_RATE, np.inf, SingularityFlag.NONFINITE),
    ],
)
def test_singular_states_are_flagged_not_nan(index, value, flag):
    x = hover_state([0.0, 0.0, 0.0])
    x[index] = value
    x[layout.ROLL_RATE] = 0.3
    assert singularity_flags(x) & flag
    if flag != SingularityFlag.NONFINITE:
        assert np.all(np.isfinite(inner_loop(x, np.ones(4))))
        assert np.all(np.isfinite(step(x, np.ones(4), 0.01)))
        delta, b = decoupling(x)
        assert np.all(np.isfinite(delta)) and np.all(np.isfinite(b))


def test_regular_states_are_not_flagged(rng):
    x = random_states(rng, 100)
    assert not singularity_flags(x).any()
    assert SingularityFlag(3).describe() == "non-finite state, thrust near zero"
