r"""The rotors between the inner loop and the dynamics: an X-configuration mixer with per-rotor
thrust bounds, motor lag and efficiency (numpy reference; the compiled twin is
:func:`quadform_env.physics.kernel.rotor_outputs`).

The inner loop asks for a thrust ζ [N] (its dynamically extended state) and torques
τ = (u2, u3, u4) [N m]. Four rotors at the corners of a square with arm length l, body
positions (x_k, y_k) = (l/√2)(±1, ±1), spinning in alternating directions σ_k = ±1, give

.. math::

    \begin{bmatrix} ζ \\ τ_x \\ τ_y \\ τ_z \end{bmatrix} = M f,\qquad
    M = \begin{bmatrix} 1 & 1 & 1 & 1 \\ −s & s & s & −s \\ s & −s & s & −s \\
    k_m & k_m & −k_m & −k_m \end{bmatrix},\quad s = l/\sqrt 2,

with the rotors at (s, s), (−s, −s), (s, −s), (−s, s) and k_m the yaw torque per unit thrust
[m]. The rows of M are orthogonal, so f_cmd = M⁻¹ (ζ, τ) = Mᵀ diag(1/4, 1/(4s²), 1/(4s²),
1/(4k_m²)) (ζ, τ):

.. math::

    f_{cmd} = \frac ζ4 + \frac{1}{4s}\begin{bmatrix} −τ_x + τ_y \\ τ_x − τ_y \\ τ_x + τ_y \\ −τ_x − τ_y
    \end{bmatrix} + \frac{τ_z}{4k_m}\begin{bmatrix} 1 \\ 1 \\ −1 \\ −1 \end{bmatrix}.

Each rotor delivers

.. math::

    f_k^* = η_k\, \mathrm{clip}(f_{cmd,k}, f_{min}, f_{max}),\qquad
    \dot f_k = (f_k^* − f_k)/τ_m \quad (f_k = f_k^* \text{ when } τ_m = 0),

with efficiency η_k ∈ (0, 1] and f_max = (T/W) M g / 4 from the thrust-to-weight ratio. The
plant then feels the realised (ζ, τ) = M f. **Saturation**: the clipping is per rotor, without
a priority between thrust and torques, so once a rotor saturates the realised thrust and all
three torques differ from what the inner loop asked for (a roll command that saturates one
side also loses thrust and adds yaw torque); within the bounds, with η = 1 and no lag,
M M⁻¹ = I and the rotors are exact.
"""

from __future__ import annotations

import numpy as np


def mixer(arm, yaw_coefficient) -> np.ndarray:
    """The mixer M (..., 4, 4) of the module docstring for arm lengths l and yaw
    coefficients k_m [m] of shape (...)."""
    s = np.asarray(arm, dtype=np.float64) / np.sqrt(2.0)
    k = np.asarray(yaw_coefficient, dtype=np.float64)
    one = np.ones_like(s)
    return np.stack(
        [
            np.stack([one, one, one, one], axis=-1),
            np.stack([-s, s, s, -s], axis=-1),
            np.stack([s, -s, s, -s], axis=-1),
            np.stack([k, k, -k, -k], axis=-1),
        ],
        axis=-2,
    )


def rotor_commands(wrench, arm, yaw_coefficient) -> np.ndarray:
    """f_cmd = M⁻¹ (ζ, τ) (..., 4) [N] for the wrench (ζ, τx, τy, τz) (..., 4), in closed form."""
    zeta, tx, ty, tz = (wrench[..., k] for k in range(4))
    s = np.asarray(arm, dtype=np.float64) / np.sqrt(2.0)
    k = np.asarray(yaw_coefficient, dtype=np.float64)
    base, yaw = zeta / 4.0, tz / (4.0 * k)
    return np.stack(
        [
            base + (-tx + ty) / (4.0 * s) + yaw,
            base + (tx - ty) / (4.0 * s) + yaw,
            base + (tx + ty) / (4.0 * s) - yaw,
            base + (-tx - ty) / (4.0 * s) - yaw,
        ],
        axis=-1,
    )


def rotor_targets(wrench, arm, yaw_coefficient, lower, upper, efficiency) -> np.ndarray:
    """f* (..., 4) [N]: the delivered thrusts for the commanded wrench (ζ, τ) (..., 4)."""
    command = rotor_commands(wrench, arm, yaw_coefficient)
    return efficiency * np.clip(command, lower[..., None], upper[..., None])


def rotor_outputs(wrench, thrusts, on, arm, yaw_coefficient, lower, upper, lag, efficiency):
    """The realised wrench (..., 4) and the rotors' thrust rates (..., 4) [N/s].

    ``wrench`` is the inner loop's (ζ, u2, u3, u4), ``thrusts`` the rotors' state f; where the
    rotor model is off (``on`` False) the wrench passes unchanged and the rates are zero.
    """
    on = np.asarray(on, dtype=bool)
    arm = np.where(on, arm, 1.0)  # any valid geometry where the model is off
    yaw_coefficient = np.where(on, yaw_coefficient, 1.0)
    target = rotor_targets(wrench, arm, yaw_coefficient, lower, upper, efficiency)
    lagged = lag > 0.0
    delivered = np.where(lagged[..., None], thrusts, target)
    rates = np.where(lagged[..., None], (target - thrusts) / np.where(lagged, lag, 1.0)[..., None], 0.0)
    realised = np.einsum("...ij,...j->...i", mixer(arm, yaw_coefficient), delivered)
    return np.where(on[..., None], realised, wrench), np.where(on[..., None], rates, 0.0)
