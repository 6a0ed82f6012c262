r"""Time stepping of the closed loop: RK4 with the virtual input held over the step."""

from __future__ import annotations

import numbers

import numpy as np

from . import kernel
from . import layout as L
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
    h = dt / substeps
    x = state
    for _ in range(int(substeps)):
        k1 = closed_loop_derivative(x, r, params)
        k2 = closed_loop_derivative(x + (0.5 * h) * k1, r, params)
        k3 = closed_loop_derivative(x + (0.5 * h) * k2, r, params)
        k4 = closed_loop_derivative(x + h * k3, r, params)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def plant_step_numpy(
    state: np.ndarray,
    r: np.ndarray,
    dt: float,
    params: QuadrotorParams,
    substeps: int,
    mass: np.ndarray,
    inertia: np.ndarray,
    force: np.ndarray,
) -> np.ndarray:
    r"""RK4 of plants that differ from the nominal model the inner loop inverts.

    As :func:`step_numpy`, with f(Π) = plant_model(Π, inner_loop(Π, r; ``params``), M_p, I_p, F)
    (:func:`~quadform_env.physics.dynamics.plant_model`): the inner loop keeps the nominal
    ``params`` while the plant has its own ``mass`` (...,) [kg] and ``inertia`` (..., 3)
    [kg m²] and feels ``force`` (..., 3) [N], held over ``dt`` like r.
    """
    h = dt / substeps
    x = np.asarray(state, dtype=np.float64)

    def derivative(y):
        return plant_model(y, inner_loop(y, r, params), mass, inertia, force, params.gravity)

    for _ in range(int(substeps)):
        k1 = derivative(x)
        k2 = derivative(x + (0.5 * h) * k1)
        k3 = derivative(x + (0.5 * h) * k2)
        k4 = derivative(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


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
