r"""Time stepping of the closed loop: RK4 with the virtual input held over the step."""

from __future__ import annotations

import numbers

import numpy as np

from . import kernel
from . import layout as L
from .actuators import rotor_outputs
from .dynamics import DEFAULT_PARAMS, closed_loop_derivative, inner_loop, plant_model
from .params import QuadrotorParams


def _check_step_args(state: np.ndarray, r: np.ndarray, dt: float, substeps: int) -> None:
    if state.shape[-1:] != (L.STATE_DIM,):
        raise ValueError(f"state must have shape (..., {L.STATE_DIM}), got {state.shape}")
    if r.shape[-1:] != (L.INPUT_DIM,):
        raise ValueError(f"r must have shape (..., {L.INPUT_DIM}), got {r.shape}")
    if not (isinstance(dt, numbers.Real) and np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
    if isinstance(substeps, bool) or not isinstance(substeps, numbers.Integral) or substeps < 1:
        raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")


def step_numpy(
    state: np.ndarray,
    r: np.ndarray,
    dt: float,
    params: QuadrotorParams = DEFAULT_PARAMS,
    substeps: int = 1,
) -> np.ndarray:
    r"""Advance the closed loop by ``dt`` with classical RK4 (readable numpy reference).

    The virtual input r is held constant over ``dt`` (zero-order hold) and the inner loop
    U = Δ⁻¹(r − b) is evaluated inside every RK4 stage, so the nonlinear closed loop
    realises the integrator chains p'''' = r̄, ψ'' = r4 to RK4 accuracy (local error
    O(h⁵) with h = dt / substeps):

    .. math::

        k_1 = f(Π),\ k_2 = f(Π + \tfrac h2 k_1),\ k_3 = f(Π + \tfrac h2 k_2),\ k_4 = f(Π + h k_3),
        \quad Π ← Π + \tfrac h6 (k_1 + 2k_2 + 2k_3 + k_4),

    with f(Π) = model(Π, inner_loop(Π, r)).

    Args:
        state: Π, shape (..., 14).
        r: virtual input, shape broadcastable to (..., 4) (snap [m/s⁴], yaw accel [rad/s²]).
        dt: control period [s], > 0.
        params: mass, inertia and gravity.
        substeps: RK4 steps of ``dt / substeps`` each.

    Returns:
        The new state, shape (..., 14). A finite input gives a finite output unless the
        arithmetic itself overflows float64; check :func:`singularity_flags` after a step.
    """
    state = np.asarray(state, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    _check_step_args(state, r, dt, substeps)
    return _rk4(lambda x: closed_loop_derivative(x, r, params), state, dt, substeps)


def _rk4(derivative, x: np.ndarray, dt: float, substeps: int) -> np.ndarray:
    """Classical RK4 of x' = derivative(x) over ``dt`` in ``substeps`` steps."""
    h = dt / substeps
    for _ in range(int(substeps)):
        k1 = derivative(x)
        k2 = derivative(x + (0.5 * h) * k1)
        k3 = derivative(x + (0.5 * h) * k2)
        k4 = derivative(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def plant_derivative(state, thrusts, r, params: QuadrotorParams, plant) -> tuple[np.ndarray, np.ndarray]:
    r"""(Π', ḟ) of plants that differ from the nominal model the inner loop inverts.

    U = inner_loop(Π, r; ``params``) (the nominal model); the rotors turn its (ζ, u2, u3, u4)
    into the realised wrench (:func:`~quadform_env.physics.actuators.rotor_outputs`), which
    drives :func:`~quadform_env.physics.dynamics.plant_model` with the plant's own mass,
    inertia and external force. ``plant`` has the arrays ``mass`` (...,), ``inertia`` (..., 3),
    ``force`` (..., 3) and the rotor arrays of :class:`~quadform_env.sim.effects.World`;
    ``thrusts`` (..., 4) are the rotors' state.
    """
    U = inner_loop(state, r, params)
    wrench = np.concatenate([state[..., L.THRUST, None], U[..., 1:]], axis=-1)
    realised, rates = rotor_outputs(
        wrench, thrusts, plant.rotor_on, plant.rotor_arm, plant.rotor_yaw, plant.rotor_min, plant.rotor_max,
        plant.rotor_lag, plant.rotor_efficiency,
    )  # fmt: skip
    U = np.concatenate([U[..., :1], realised[..., 1:]], axis=-1)
    derivative = plant_model(state, U, plant.mass, plant.inertia, plant.force, params.gravity, realised[..., 0])
    return derivative, rates


def plant_step_numpy(state, thrusts, r, dt: float, params: QuadrotorParams, substeps: int, plant):
    r"""RK4 of plants and their rotors (:func:`plant_derivative`), with r and the force held
    over ``dt`` like the nominal step; returns the new (state, thrusts)."""
    h = dt / substeps
    x = np.asarray(state, dtype=np.float64)
    f = np.asarray(thrusts, dtype=np.float64)
    for _ in range(int(substeps)):
        k1, q1 = plant_derivative(x, f, r, params, plant)
        k2, q2 = plant_derivative(x + (0.5 * h) * k1, f + (0.5 * h) * q1, r, params, plant)
        k3, q3 = plant_derivative(x + (0.5 * h) * k2, f + (0.5 * h) * q2, r, params, plant)
        k4, q4 = plant_derivative(x + h * k3, f + h * q3, r, params, plant)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        f = f + (h / 6.0) * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
    return x, f


BACKENDS = ("auto", "numba", "numpy")


def step(
    state: np.ndarray,
    r: np.ndarray,
    dt: float,
    params: QuadrotorParams = DEFAULT_PARAMS,
    substeps: int = 1,
    backend: str = "auto",
) -> np.ndarray:
    """Advance the closed loop by ``dt``; see :func:`step_numpy` for the equations and shapes.

    Args:
        backend: ``auto`` (the compiled kernel of :mod:`~quadform_env.physics.kernel` when
            numba is available, else numpy), ``numba`` or ``numpy``. Both agree to ~1e-12.
            The numpy backend computes in float64; the kernel keeps float32 input in float32
            (half the memory; ~2e-7 relative drift per step; an option, never the default).
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {list(BACKENDS)}")
    if backend == "numpy" or (backend == "auto" and not kernel.AVAILABLE):
        return step_numpy(state, r, dt, params, substeps)
    if not kernel.AVAILABLE:
        raise RuntimeError("backend='numba' needs numba: pip install numba")
    state = np.asarray(state)
    r = np.asarray(r)
    _check_step_args(state, r, dt, substeps)
    return kernel.step_kernel(state, r, dt, params, substeps)


def hover_state(position, yaw=0.0, params: QuadrotorParams = DEFAULT_PARAMS) -> np.ndarray:
    """State of a quadrotor hovering at ``position`` [m] with heading ``yaw`` [rad].

    Hover: v = 0, ζ = M g, ξ = 0, φ = θ = 0, all rates 0. ``position`` has shape (..., 3)
    and ``yaw`` broadcasts against its leading shape; the result has shape (..., 14).
    """
    position = np.asarray(position, dtype=np.float64)
    if position.shape[-1:] != (3,):
        raise ValueError(f"position must have shape (..., 3), got {position.shape}")
    yaw = np.asarray(yaw, dtype=np.float64)
    shape = np.broadcast_shapes(position.shape[:-1], yaw.shape)
    state = np.zeros(shape + (L.STATE_DIM,))
    state[..., L.POSITION] = position
    state[..., L.THRUST] = params.hover_thrust
    state[..., L.YAW] = yaw
    if not np.all(np.isfinite(state)):
        raise ValueError("hover_state: position and yaw must be finite")
    return state
