"""Angles: wrapping to [−π, π), for numpy arrays and, compiled, for scalars."""

from __future__ import annotations

import math

from quadform_env._numba import njit


def wrap_angle(angle):
    """Angle mapped to [−π, π) [rad]; works on numpy arrays and on floats."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


#: :func:`wrap_angle` compiled for scalars (inlined by the kernels that call it).
wrap_angle_scalar = njit(cache=True, inline="always")(wrap_angle)
