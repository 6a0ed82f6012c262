r"""The paper's quadrotor model (eq. 3, 4), its decoupling matrix (eq. 5) and flat outputs.

Pure, batched functions on arrays shaped ``(..., 14)`` (any leading shape, float64). The
frame is the paper's: z points down, gravity is ``+g e3``. The state layout is in
:mod:`quadform_env.physics.layout`.

The thrust direction is the third column of ``R = Rz(ψ) Ry(θ) Rx(φ)``:

.. math::

    a(φ, θ, ψ) = \begin{bmatrix} cφ sθ cψ + sφ sψ \\ cφ sθ sψ − sφ cψ \\ cφ cθ \end{bmatrix},
    \qquad J = [∂a/∂φ,\ ∂a/∂θ,\ ∂a/∂ψ].

The columns ``a``, ``∂a/∂φ`` and ``∂a/∂θ`` are orthogonal with norms 1, 1 and ``|cos φ|``,
and ``∂a/∂ψ = e3 × a``; this gives the inner loop in closed form.

**Singularities.** The decoupling matrix Δ is singular only at ζ = 0 and cos φ = 0
(det Δ = −ζ² cos φ / (M³ Ixx Iyy Izz)). :func:`inner_loop` divides by ζ and cos φ; where
``|ζ| < MIN_THRUST_FRACTION · M g`` or ``|cos φ| < MIN_COS_ROLL`` it divides by the floor
instead (keeping the sign), so the output stays finite but is no longer the exact inverse.
:func:`quadform_env.physics.singularity_flags` reports such states; the environments end
the episode there.
"""

from __future__ import annotations

import numpy as np

from . import layout as L
from .params import QuadrotorParams

DEFAULT_PARAMS = QuadrotorParams()

#: Below this fraction of the hover thrust the inner loop is treated as singular (ζ → 0).
MIN_THRUST_FRACTION = 1e-2
#: Below this value of |cos φ| the inner loop is treated as singular (φ → ±90°).
MIN_COS_ROLL = 1e-2


def _stack3(x, y, z):
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def _away_from_zero(x, floor):
    """``x`` with its magnitude raised to at least ``floor``, sign kept (0 maps to +floor)."""
    return np.where(np.abs(x) < floor, np.where(x < 0.0, -floor, floor), x)


class _Attitude:
    """Trigonometry of the Euler angles and the derivatives of the thrust direction a."""

    __slots__ = ("a", "a_phi", "a_psi", "a_theta", "c1", "c2", "c3", "e_theta", "s1", "s2", "s3")

    def __init__(self, state: np.ndarray) -> None:
        phi, theta, psi = state[..., L.ROLL], state[..., L.PITCH], state[..., L.YAW]
        c1, s1 = np.cos(phi), np.sin(phi)
        c2, s2 = np.cos(theta), np.sin(theta)
        c3, s3 = np.cos(psi), np.sin(psi)
        self.c1, self.s1, self.c2, self.s2, self.c3, self.s3 = c1, s1, c2, s2, c3, s3
        zero = np.zeros_like(c1)
        self.a = _stack3(c1 * s2 * c3 + s1 * s3, c1 * s2 * s3 - s1 * c3, c1 * c2)
        self.a_phi = _stack3(-s1 * s2 * c3 + c1 * s3, -s1 * s2 * s3 - c1 * c3, -s1 * c2)
        self.e_theta = _stack3(c2 * c3, c2 * s3, -s2)  # ∂a/∂θ = cos φ · e_θ, |e_θ| = 1
        self.a_theta = c1[..., None] * self.e_theta
        self.a_psi = _stack3(-self.a[..., 1], self.a[..., 0], zero)

    def jacobian_times(self, omega: np.ndarray) -> np.ndarray:
        """``J ω`` for ω of shape (..., 3) (Euler rates or any 3-vector)."""
        return self.a_phi * omega[..., 0:1] + self.a_theta * omega[..., 1:2] + self.a_psi * omega[..., 2:3]

    def hessian_form(self, omega: np.ndarray) -> np.ndarray:
        r"""``(dJ/dt) ω = Σ_kl ∂²a/∂α_k ∂α_l ω_k ω_l`` for the Euler rates ω = (η, β, γ)."""
        c1, s1, c2, s2, c3, s3 = self.c1, self.s1, self.c2, self.s2, self.c3, self.s3
        zero = np.zeros_like(c1)
        eta, beta, gamma = omega[..., 0:1], omega[..., 1:2], omega[..., 2:3]
        a_tt = _stack3(-c1 * s2 * c3, -c1 * s2 * s3, -c1 * c2)
        a_pt = _stack3(-s1 * c2 * c3, -s1 * c2 * s3, s1 * s2)
        a, a_phi, a_theta = self.a, self.a_phi, self.a_theta
        a_ss = _stack3(-a[..., 0], -a[..., 1], zero)  # ∂²a/∂ψ² = e3 × (e3 × a)
        a_ps = _stack3(-a_phi[..., 1], a_phi[..., 0], zero)  # e3 × ∂a/∂φ
        a_ts = _stack3(-a_theta[..., 1], a_theta[..., 0], zero)  # e3 × ∂a/∂θ
        # ∂²a/∂φ² = −a.
        return (
            -a * eta**2
            + a_tt * beta**2
            + a_ss * gamma**2
            + 2.0 * (a_pt * (eta * beta) + a_ps * (eta * gamma) + a_ts * (beta * gamma))
        )


def _rate_drift(state: np.ndarray, params: QuadrotorParams) -> np.ndarray:
    """Gyroscopic drift of the Euler rates in eq. (3): ``(k1 βγ, k2 ηγ, k3 ηβ)``, shape (..., 3)."""
    k1, k2, k3 = params.euler_coupling
    eta, beta, gamma = state[..., L.ROLL_RATE], state[..., L.PITCH_RATE], state[..., L.YAW_RATE]
    return np.stack([k1 * beta * gamma, k2 * eta * gamma, k3 * eta * beta], axis=-1)


def model(state: np.ndarray, U: np.ndarray, params: QuadrotorParams = DEFAULT_PARAMS) -> np.ndarray:
    r"""Time derivative Π' = F(Π) + Σ_k G^k(Π) u^k of eq. (3)/(4).

    .. math::

        ṗ = v,\quad v̇ = g e_3 − (ζ/M)\,a,\quad ζ̇ = ξ,\quad ξ̇ = ū_1,\quad
        (φ̇, θ̇, ψ̇) = (η, β, γ),

        η̇ = \frac{I_{yy} − I_{zz}}{I_{xx}} βγ + \frac{u_2}{I_{xx}},\quad
        β̇ = \frac{I_{zz} − I_{xx}}{I_{yy}} ηγ + \frac{u_3}{I_{yy}},\quad
        γ̇ = \frac{I_{xx} − I_{yy}}{I_{zz}} ηβ + \frac{u_4}{I_{zz}}.

    Args:
        state: Π, shape (..., 14), layout in :mod:`~quadform_env.physics.layout`.
        U: physical input (ū1 [N/s²], u2, u3, u4 [N m]), shape broadcastable to (..., 4).
        params: mass, inertia and gravity.

    Returns:
        Π', shape (..., 14), in the units of the state per second.
    """
    state = np.asarray(state, dtype=np.float64)
    U = np.asarray(U, dtype=np.float64)
    att = _Attitude(state)
    out = np.empty(np.broadcast_shapes(state.shape, U.shape[:-1] + (L.STATE_DIM,)))
    zeta = state[..., L.THRUST]
    out[..., L.POSITION] = state[..., L.VELOCITY]
    out[..., L.VELOCITY] = -(zeta / params.mass)[..., None] * att.a
    out[..., L.VELOCITY.stop - 1] += params.gravity
    out[..., L.THRUST] = state[..., L.THRUST_RATE]
    out[..., L.THRUST_RATE] = U[..., L.THRUST_ACCEL]
    out[..., L.ATTITUDE] = state[..., L.EULER_RATES]
    inertia = np.array([params.inertia_xx, params.inertia_yy, params.inertia_zz])
    out[..., L.EULER_RATES] = _rate_drift(state, params) + U[..., L.TORQUES] / inertia
    return out


def decoupling(state: np.ndarray, params: QuadrotorParams = DEFAULT_PARAMS):
    r"""Decoupling matrix Δ and drift b of eq. (5): ``(p'''', ψ'') = b(Π) + Δ(Π) U``.

    Differentiating the outputs (x, y, z, ψ), with ω = (η, β, γ) and f_ω the gyroscopic
    drift of eq. (3):

    .. math::

        p'' = g e_3 − \frac{ζ}{M} a,\qquad p''' = −\frac{ξ}{M} a − \frac{ζ}{M} J ω,

        \bar b = −\frac{2ξ}{M} J ω − \frac{ζ}{M}\left(\dot J ω + J f_ω\right),\qquad
        b_4 = \frac{I_{xx} − I_{yy}}{I_{zz}} ηβ,

        Δ = \begin{bmatrix} −\frac{a}{M} & −\frac{ζ}{M I_{xx}} \frac{∂a}{∂φ} &
        −\frac{ζ}{M I_{yy}} \frac{∂a}{∂θ} & −\frac{ζ}{M I_{zz}} \frac{∂a}{∂ψ} \\
        0 & 0 & 0 & \frac{1}{I_{zz}} \end{bmatrix},\qquad
        \det Δ = −\frac{ζ^2 \cos φ}{M^3 I_{xx} I_{yy} I_{zz}}.

    Args:
        state: Π, shape (..., 14).
        params: mass, inertia and gravity.

    Returns:
        ``(Delta, b)`` with shapes (..., 4, 4) and (..., 4); rows are (x, y, z, ψ), the
        columns of Δ are (ū1, u2, u3, u4). Units: b in m/s⁴ (rows 1-3) and rad/s² (row 4).
    """
    state = np.asarray(state, dtype=np.float64)
    att = _Attitude(state)
    m = params.mass
    zeta = state[..., L.THRUST, None]
    xi = state[..., L.THRUST_RATE, None]
    omega = state[..., L.EULER_RATES]
    f_omega = _rate_drift(state, params)
    b = np.empty(state.shape[:-1] + (4,))
    b[..., :3] = -(2.0 * xi / m) * att.jacobian_times(omega) - (zeta / m) * (
        att.hessian_form(omega) + att.jacobian_times(f_omega)
    )
    b[..., 3] = f_omega[..., 2]
    delta = np.zeros(state.shape[:-1] + (4, 4))
    delta[..., :3, 0] = -att.a / m
    delta[..., :3, 1] = -(zeta / (m * params.inertia_xx)) * att.a_phi
    delta[..., :3, 2] = -(zeta / (m * params.inertia_yy)) * att.a_theta
    delta[..., :3, 3] = -(zeta / (m * params.inertia_zz)) * att.a_psi
    delta[..., 3, 3] = 1.0 / params.inertia_zz
    return delta, b


def inner_loop(state: np.ndarray, r: np.ndarray, params: QuadrotorParams = DEFAULT_PARAMS) -> np.ndarray:
    r"""Feedback-linearising input U = Δ⁻¹(r − b) of eq. (5), in closed form.

    With w = r̄ − b̄ and w4 = r4 − b4, and w' = w + (ζ/M) (∂a/∂ψ) w4:

    .. math::

        u_4 = I_{zz} w_4,\quad ū_1 = −M\, a·w',\quad
        u_2 = −\frac{M I_{xx}}{ζ} \frac{∂a}{∂φ}·w',\quad
        u_3 = −\frac{M I_{yy}}{ζ \cos φ}\, e_θ·w',

    where e_θ = (∂a/∂θ)/cos φ is a unit vector. Applied to :func:`model` this gives
    p'''' = r̄ and ψ'' = r4 (the paper prints "p̈ = r̄" in eq. (6); four dots were lost).

    Near the singularities the divisions use floors (see the module docstring), so the
    result is always finite for a finite input.

    Args:
        state: Π, shape (..., 14).
        r: virtual input (snap r̄ [m/s⁴], yaw acceleration r4 [rad/s²]), broadcastable
            to (..., 4).
        params: mass, inertia and gravity.

    Returns:
        U = (ū1 [N/s²], u2, u3, u4 [N m]), shape (..., 4).
    """
    state = np.asarray(state, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    att = _Attitude(state)
    m = params.mass
    zeta = state[..., L.THRUST]
    xi = state[..., L.THRUST_RATE, None]
    omega = state[..., L.EULER_RATES]
    f_omega = _rate_drift(state, params)
    b_bar = -(2.0 * xi / m) * att.jacobian_times(omega) - (zeta[..., None] / m) * (
        att.hessian_form(omega) + att.jacobian_times(f_omega)
    )
    w = r[..., L.SNAP] - b_bar
    w4 = r[..., L.YAW_ACCEL] - f_omega[..., 2]
    w_prime = w + (zeta / m)[..., None] * att.a_psi * w4[..., None]
    zeta_safe = _away_from_zero(zeta, MIN_THRUST_FRACTION * params.hover_thrust)
    cos_phi_safe = _away_from_zero(att.c1, MIN_COS_ROLL)
    U = np.empty(w4.shape + (4,))
    U[..., L.THRUST_ACCEL] = -m * np.sum(att.a * w_prime, axis=-1)
    U[..., 1] = -(m * params.inertia_xx) * np.sum(att.a_phi * w_prime, axis=-1) / zeta_safe
    U[..., 2] = -(m * params.inertia_yy) * np.sum(att.e_theta * w_prime, axis=-1) / (zeta_safe * cos_phi_safe)
    U[..., 3] = params.inertia_zz * w4
    return U


def flat_outputs(state: np.ndarray, params: QuadrotorParams = DEFAULT_PARAMS):
    r"""Flat state used by every consensus law: ``S = [p, ṗ, p̈, p''']`` and ``s = [ψ, ψ̇]``.

    .. math::

        S^1 = p,\quad S^2 = v,\quad S^3 = g e_3 − \frac{ζ}{M} a,\quad
        S^4 = −\frac{ξ}{M} a − \frac{ζ}{M} J ω;\qquad s^1 = ψ,\quad s^2 = γ.

    (The paper's "S⁴ = ψ̈" is a misprint for p'''.)

    Args:
        state: Π, shape (..., 14).
        params: mass, inertia and gravity.

    Returns:
        ``(S, s)`` with shapes (..., 4, 3) [m, m/s, m/s², m/s³] and (..., 2) [rad, rad/s].
    """
    state = np.asarray(state, dtype=np.float64)
    att = _Attitude(state)
    m = params.mass
    zeta = state[..., L.THRUST, None]
    xi = state[..., L.THRUST_RATE, None]
    S = np.empty(state.shape[:-1] + (L.FLAT_ORDER, 3))
    S[..., 0, :] = state[..., L.POSITION]
    S[..., 1, :] = state[..., L.VELOCITY]
    S[..., 2, :] = -(zeta / m) * att.a
    S[..., 2, 2] += params.gravity
    S[..., 3, :] = -(xi / m) * att.a - (zeta / m) * att.jacobian_times(state[..., L.EULER_RATES])
    s = np.stack([state[..., L.YAW], state[..., L.YAW_RATE]], axis=-1)
    return S, s


def closed_loop_derivative(state: np.ndarray, r: np.ndarray, params: QuadrotorParams = DEFAULT_PARAMS):
    """Π' of the model driven by the inner loop, ``model(Π, inner_loop(Π, r))``, shape (..., 14)."""
    return model(state, inner_loop(state, r, params), params)


def plant_model(state: np.ndarray, U: np.ndarray, mass, inertia, force, gravity: float, thrust=None) -> np.ndarray:
    r"""Π' of a plant whose mass and inertia differ from the nominal ones, under a force.

    The robust world's plant (:mod:`quadform_env.sim.effects`): eq. (3)/(4) with the plant's own
    M_p, I_p, an external force F (world frame, z down) on the translational dynamics, and the
    thrust T that the rotors deliver (the controller's ζ unless an actuator model says otherwise),

    .. math::

        v̇ = g e_3 − \frac{T}{M_p} a + \frac{F}{M_p},\qquad
        η̇ = \frac{I_{yy,p} − I_{zz,p}}{I_{xx,p}} βγ + \frac{u_2}{I_{xx,p}}\ (\text{and cyclically}),

    the rest as in :func:`model`. With M_p = M, I_p = I and F = 0 this is :func:`model`.

    Args:
        state: Π, shape (..., 14).
        U: physical input (ū1, u2, u3, u4), shape (..., 4).
        mass: M_p [kg], shape (...,).
        inertia: (I_xx, I_yy, I_zz)_p [kg m²], shape (..., 3).
        force: F [N], shape (..., 3).
        gravity: g [m/s²].
        thrust: delivered thrust T [N], shape (...,) (default: the state's ζ).
    """
    att = _Attitude(state)
    mass = np.asarray(mass, dtype=np.float64)
    inertia = np.asarray(inertia, dtype=np.float64)
    out = np.empty(np.broadcast_shapes(state.shape, U.shape[:-1] + (L.STATE_DIM,)))
    zeta = state[..., L.THRUST] if thrust is None else thrust
    out[..., L.POSITION] = state[..., L.VELOCITY]
    out[..., L.VELOCITY] = (force - zeta[..., None] * att.a) / mass[..., None]
    out[..., L.VELOCITY.stop - 1] += gravity
    out[..., L.THRUST] = state[..., L.THRUST_RATE]
    out[..., L.THRUST_RATE] = U[..., L.THRUST_ACCEL]
    out[..., L.ATTITUDE] = state[..., L.EULER_RATES]
    ixx, iyy, izz = inertia[..., 0], inertia[..., 1], inertia[..., 2]
    eta, beta, gamma = state[..., L.ROLL_RATE], state[..., L.PITCH_RATE], state[..., L.YAW_RATE]
    out[..., L.ROLL_RATE] = ((iyy - izz) / ixx) * beta * gamma + U[..., 1] / ixx
    out[..., L.PITCH_RATE] = ((izz - ixx) / iyy) * eta * gamma + U[..., 2] / iyy
    out[..., L.YAW_RATE] = ((ixx - iyy) / izz) * eta * beta + U[..., 3] / izz
    return out
