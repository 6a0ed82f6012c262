"""Detection of states where the inner loop is singular or ill-conditioned."""

from __future__ import annotations

import enum

import numpy as np

from . import layout as L
from .dynamics import DEFAULT_PARAMS, MIN_COS_ROLL, MIN_THRUST_FRACTION
from .params import QuadrotorParams


class SingularityFlag(enum.IntFlag):
    """Why a state is unfit for the inner loop (bits may combine)."""

    OK = 0
    NONFINITE = 1  #: a state entry is NaN or ±inf
    LOW_THRUST = 2  #: |ζ| below the thrust floor: Δ loses rank as ζ → 0
    ROLL_SINGULAR = 4  #: |cos φ| below the floor: Δ loses rank as φ → ±90°

    def describe(self) -> str:
        """Short reason, e.g. ``"thrust near zero"`` or ``"non-finite state, roll near ±90°"``."""
        if self == SingularityFlag.OK:
            return "ok"
        names = {
            SingularityFlag.NONFINITE: "non-finite state",
            SingularityFlag.LOW_THRUST: "thrust near zero",
            SingularityFlag.ROLL_SINGULAR: "roll near ±90°",
        }
        return ", ".join(text for flag, text in names.items() if flag in self)


def singularity_flags(
    state: np.ndarray,
    params: QuadrotorParams = DEFAULT_PARAMS,
    min_thrust: float | None = None,
    min_cos_roll: float = MIN_COS_ROLL,
) -> np.ndarray:
    """Flag the states where the inner loop U = Δ⁻¹(r − b) is singular or ill-conditioned.

    det Δ = −ζ² cos φ /(M³ Ixx Iyy Izz), so the flags are ``|ζ| < min_thrust`` and
    ``|cos φ| < min_cos_roll``, plus any non-finite entry. ``cos θ = 0`` is *not* a
    singularity of this model.

    Args:
        state: Π, shape (..., 14).
        params: mass, inertia and gravity.
        min_thrust: thrust floor [N]; default ``MIN_THRUST_FRACTION · M g`` (the floor
            :func:`inner_loop` uses, so every unflagged state is inverted exactly).
        min_cos_roll: floor on |cos φ| (default ``MIN_COS_ROLL``).

    Returns:
        ``int`` array of shape (...,) of :class:`SingularityFlag` bits (0 where fine).
    """
    state = np.asarray(state, dtype=np.float64)
    if state.shape[-1:] != (L.STATE_DIM,):
        raise ValueError(f"state must have shape (..., {L.STATE_DIM}), got {state.shape}")
    if min_thrust is None:
        min_thrust = MIN_THRUST_FRACTION * params.hover_thrust
    flags = np.zeros(state.shape[:-1], dtype=np.int64)
    with np.errstate(invalid="ignore"):
        flags |= np.where(~np.all(np.isfinite(state), axis=-1), int(SingularityFlag.NONFINITE), 0)
        flags |= np.where(~(np.abs(state[..., L.THRUST]) >= min_thrust), int(SingularityFlag.LOW_THRUST), 0)
        flags |= np.where(~(np.abs(np.cos(state[..., L.ROLL])) >= min_cos_roll), int(SingularityFlag.ROLL_SINGULAR), 0)
    return flags
