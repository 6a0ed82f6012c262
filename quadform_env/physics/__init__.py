"""Batched physics of the paper's quadrotor: model, inner loop, flat outputs, RK4 step.

Pure functions on float64 arrays shaped ``(..., 14)``; no RNG, no rewards, no loops over
agents. A single quadrotor is a batch of one; many teams ``(B, N + 1, 14)`` step in one call.
"""

from . import layout
from .dynamics import (
    MIN_COS_ROLL,
    MIN_THRUST_FRACTION,
    closed_loop_derivative,
    decoupling,
    flat_outputs,
    inner_loop,
    model,
)
from .health import SingularityFlag, singularity_flags
from .integrate import hover_state, step, step_numpy
from .params import QuadrotorParams

__all__ = [
    "MIN_COS_ROLL",
    "MIN_THRUST_FRACTION",
    "QuadrotorParams",
    "SingularityFlag",
    "closed_loop_derivative",
    "decoupling",
    "flat_outputs",
    "hover_state",
    "inner_loop",
    "layout",
    "model",
    "singularity_flags",
    "step",
    "step_numpy",
]
