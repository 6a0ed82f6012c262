r"""Compiled physics (numba): the scalar mathematics written once, and the batched RK4 step.

The numpy code of :mod:`quadform_env.physics.dynamics` stays the readable reference; the
tests check that both agree to ~1e-12. This module holds

- the **scalar helpers** every compiled stage calls (inlined): :func:`sincos`,
  :func:`thrust_direction` (a, ∂a/∂φ, e_θ), :func:`inner_loop_terms` (w = r − b of eq. 5 and
  the gyroscopic drift), :func:`flat_vector_of` (the flat outputs of one quadrotor) and
  :func:`flat_vectors_teams` (those of whole teams, their sines and cosines vectorised);
- the **nominal RK4 step** of the closed loop in structure-of-arrays blocks
  (:data:`rk4`, numpy twin :func:`~quadform_env.physics.integrate.step_numpy`): 1,292 flops
  and 12 sine/cosine pairs per quadrotor per RK4 step (counted by
  :mod:`quadform_env.benchmarks.flops`), no temporaries;
- its **float32 lanes** (:data:`rk4_float32`, taken by :func:`step_kernel` for float32 states):
  the same code compiled again with float32 constants (:data:`FLOAT32_CONSTANTS`) and a
  float32 sine/cosine (:func:`sincos_float32`), so that every operation is float32, 8
  quadrotors per 256-bit vector; ~1e-7 from float64 per step (relative).

Layout of the RK4 step: the quadrotors of a call are processed in blocks of :data:`BLOCK` in
structure-of-arrays form, one lane row per state entry, all rows in one flat scratch at
constant offsets (:data:`LANE_STATE` …), so the loops over quadrotors run on contiguous memory
and the compiler vectorises them (packed AVX2 arithmetic, divisions included; checked in the
generated LLVM IR by ``tests/test_kernels.py``). The sines and cosines are computed in their own loop with a polynomial
(fdlibm's kernels after a three-part Cody–Waite reduction, within 1 ulp of libm for
|angle| < 10⁵ rad; larger angles fall back to libm), which the compiler vectorises; libm's
scalar calls were 70 % of the step's time.

Physical constants reach compiled code as one structured record (:data:`PHYSICS_RECORD`,
fields named as in :class:`~quadform_env.physics.QuadrotorParams`), never as a bare vector.
"""

from __future__ import annotations

import functools
import types

import numpy as np

from quadform_env._numba import AVAILABLE, COMPILED_ONLY, PARALLEL_THRESHOLD, Batched, batched, njit

from . import layout as L
from .dynamics import MIN_COS_ROLL, MIN_THRUST_FRACTION
from .params import QuadrotorParams

#: Quadrotors per structure-of-arrays block.
BLOCK = 64
#: Beyond this |angle| [rad] the polynomial sine/cosine gives way to libm.
POLY_TRIG_LIMIT = 1.0e5
#: The numbers written in the functions that have float32 twins (:data:`FLOAT32_CONSTANTS`),
#: by name: a float literal is a float64 constant, which would promote float32 arithmetic.
ZERO, HALF, TWO, SIX = 0.0, 0.5, 2.0, 6.0
#: The float type of the lanes: a cast that changes nothing in float64.
FLOAT = np.float64
#: Lane rows of an RK4 block's flat scratch, each :data:`BLOCK` long: the state (14 rows), the
#: held command (4), the stage state (14), its derivative k (14), the running sum
#: k1 + 2 k2 + 2 k3 (14) and the trigonometry (6).
LANE_STATE, LANE_COMMAND, LANE_STAGE, LANE_K, LANE_SUM, LANE_TRIG = 0, 14, 18, 32, 46, 60
#: Length of an RK4 block's flat scratch (66 rows of :data:`BLOCK`).
SCRATCH_SIZE = (LANE_TRIG + 6) * BLOCK
#: A block of n quadrotors integrates ⌈n / 8⌉ · 8 lanes (:func:`padded_lanes`), the float64
#: vector width of AVX-512: the compiler runs the lanes past the last whole vector one by one,
#: about four times the cost of a lane in a vector (a plant block of 31 quadrotors took 6.5 µs,
#: one of 32 took 3.7 µs; a nominal block of 63 took 7.2 µs, one of 64 took 5.1 µs).
LANE_MULTIPLE = 8

#: Fields of the physical-constants record: M [kg], I_xx, I_yy, I_zz [kg m²], g [m/s²], the
#: gyroscopic coefficients k = ((I_yy−I_zz)/I_xx, (I_zz−I_xx)/I_yy, (I_xx−I_yy)/I_zz), and the
#: inner loop's floors on |ζ| [N] and |cos φ|.
PHYSICS_FIELDS = (
    "mass",
    "inertia_xx",
    "inertia_yy",
    "inertia_zz",
    "gravity",
    "k1",
    "k2",
    "k3",
    "thrust_floor",
    "cos_floor",
)


def physics_record_dtype(dtype=np.float64) -> np.dtype:
    """Structured dtype of the physical constants (:data:`PHYSICS_FIELDS`) in ``dtype``."""
    return np.dtype([(name, dtype) for name in PHYSICS_FIELDS], align=True)


PHYSICS_RECORD = physics_record_dtype(np.float64)


def fill_physics(record, params: QuadrotorParams) -> None:
    """Write ``params`` (and the inner loop's floors) into a physics record in place."""
    k1, k2, k3 = params.euler_coupling
    values = {
        "mass": params.mass,
        "inertia_xx": params.inertia_xx,
        "inertia_yy": params.inertia_yy,
        "inertia_zz": params.inertia_zz,
        "gravity": params.gravity,
        "k1": k1,
        "k2": k2,
        "k3": k3,
        "thrust_floor": MIN_THRUST_FRACTION * params.hover_thrust,
        "cos_floor": MIN_COS_ROLL,
    }
    for name in PHYSICS_FIELDS:
        record[name] = values[name]


@functools.lru_cache(maxsize=64)
def _constants(params: QuadrotorParams, dtype: type) -> np.ndarray:
    array = np.zeros(1, dtype=physics_record_dtype(dtype))
    fill_physics(array[0], params)
    array.flags.writeable = False
    return array


def constants(params: QuadrotorParams, dtype=np.float64) -> np.ndarray:
    """The physics record of ``params`` as a cached, read-only array of one record."""
    return _constants(params, np.dtype(dtype).type)


# fdlibm: π/2 in three parts, and the minimax polynomials of sin and cos on [−π/4, π/4]
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_TWO_OVER_PI = 6.36619772367581382433e-01
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit(cache=True, inline="always")
def sincos(x):
    """(sin x, cos x) within 1 ulp for |x| < 1e5, branch-free so that loops vectorise."""
    k = np.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
    q = k - 4.0 * np.floor(0.25 * k)  # quadrant 0 … 3
    odd = (q == 1.0) | (q == 3.0)
    a = c if odd else s
    b = s if odd else c
    return (-a if q >= 2.0 else a), (-b if (q == 1.0) | (q == 2.0) else b)


@njit(cache=True, inline="always")
def thrust_direction(s1, c1, s2, c2, s3, c3):
    r"""The thrust direction a = R e3 and its derivatives (numpy twin: ``dynamics._Attitude``).

    From the sines and cosines of (φ, θ, ψ): a, ∂a/∂φ and e_θ = (∂a/∂θ)/cos φ, nine scalars;
    ∂a/∂ψ = e3 × a = (−a_y, a_x, 0).
    """
    a0, a1, a2 = c1 * s2 * c3 + s1 * s3, c1 * s2 * s3 - s1 * c3, c1 * c2
    p0, p1, p2 = -s1 * s2 * c3 + c1 * s3, -s1 * s2 * s3 - c1 * c3, -s1 * c2
    e0, e1, e2 = c2 * c3, c2 * s3, -s2
    return a0, a1, a2, p0, p1, p2, e0, e1, e2


@njit(cache=True, inline="always")
def jacobian_times(a0, a1, p0, p1, p2, t0, t1, t2, w0, w1, w2):
    """J w = (∂a/∂φ) w0 + (∂a/∂θ) w1 + (∂a/∂ψ) w2 with ∂a/∂θ = t = cos φ e_θ, as three scalars."""
    return p0 * w0 + t0 * w1 - a1 * w2, p1 * w0 + t1 * w1 + a0 * w2, p2 * w0 + t2 * w1


@njit(cache=True, inline="always")
def inner_loop_terms(zeta, xi, eta, beta, gamma, r0, r1, r2, r3, s1, c1, s2, c2, s3, c3, c):
    r"""The inner loop's working quantities (numpy twin: :func:`~quadform_env.physics.inner_loop`).

    With ω = (η, β, γ), f_ω = (k1 βγ, k2 ηγ, k3 ηβ) and w4 = r4 − b4:

    .. math::

        w' = r̄ + \frac{2ξ}{M} J ω + \frac{ζ}{M}\big(\dot J ω + J f_ω\big) + \frac{ζ}{M}\frac{∂a}{∂ψ} w_4,

    so that the closed-form inverse is ū1 = −M a·w', u2 = −M I_xx (∂a/∂φ)·w'/ζ,
    u3 = −M I_yy e_θ·w'/(ζ cos φ), u4 = I_zz w4. Returns (w'_x, w'_y, w'_z, w4, f_ω (3), and the
    nine scalars of :func:`thrust_direction`).
    """
    m, k1, k2, k3 = c.mass, c.k1, c.k2, c.k3
    a0, a1, a2, p0, p1, p2, e0, e1, e2 = thrust_direction(s1, c1, s2, c2, s3, c3)
    t0, t1, t2 = c1 * e0, c1 * e1, c1 * e2
    f0, f1, f2 = k1 * beta * gamma, k2 * eta * gamma, k3 * eta * beta
    jw0, jw1, jw2 = jacobian_times(a0, a1, p0, p1, p2, t0, t1, t2, eta, beta, gamma)
    jf0, jf1, jf2 = jacobian_times(a0, a1, p0, p1, p2, t0, t1, t2, f0, f1, f2)
    ee, bb, gg = eta * eta, beta * beta, gamma * gamma
    eb, eg, bg = eta * beta, eta * gamma, beta * gamma
    # (dJ/dt) ω
    h0 = -a0 * ee + (-c1 * s2 * c3) * bb + (-a0) * gg + TWO * ((-s1 * c2 * c3) * eb + (-p1) * eg + (-t1) * bg)
    h1 = -a1 * ee + (-c1 * s2 * s3) * bb + (-a1) * gg + TWO * ((-s1 * c2 * s3) * eb + p0 * eg + t0 * bg)
    h2 = -a2 * ee + (-c1 * c2) * bb + TWO * ((s1 * s2) * eb)
    zm, xm = zeta / m, TWO * xi / m
    w4 = r3 - f2
    w0 = r0 + xm * jw0 + zm * (h0 + jf0) + zm * (-a1) * w4
    w1 = r1 + xm * jw1 + zm * (h1 + jf1) + zm * a0 * w4
    w2 = r2 + xm * jw2 + zm * (h2 + jf2)
    return w0, w1, w2, w4, f0, f1, f2, a0, a1, a2, p0, p1, p2, e0, e1, e2


@njit(cache=True, inline="always")
def away_from_zero(x, floor):
    """``x`` with its magnitude raised to at least ``floor``, sign kept (0 maps to +floor)."""
    if abs(x) < floor:
        return -floor if x < ZERO else floor
    return x


@njit(cache=True, inline="always")
def flat_vector_of(states, b, a, c, flat, s1, c1, s2, c2, s3, c3):
    r"""The flat vector [p, ṗ, p̈, p''', ψ, ψ̇] of quadrotor ``a`` of team ``b``, from ``states``
    (B, A, 14) and the sines and cosines of its roll, pitch and yaw (``s1``, ``c1`` …), into
    ``flat`` (B, A, 14) (numpy twin: :func:`~quadform_env.physics.flat_outputs`):
    p̈ = g e3 − (ζ/M) a, p''' = −(ξ/M) a − (ζ/M) J ω. Indexed in place, without array views
    (each view costs a reference count taken and dropped, atomically)."""
    a0, a1, a2, p0, p1, p2, _, _, _ = thrust_direction(s1, c1, s2, c2, s3, c3)
    zm, xm = states[b, a, L.THRUST] / c.mass, states[b, a, L.THRUST_RATE] / c.mass
    # ∂a/∂θ as (cφ cθ) cψ, (cφ cθ) sψ, −cφ sθ: the operation order of the released kernels
    jw0, jw1, jw2 = jacobian_times(
        a0, a1, p0, p1, p2, a2 * c3, a2 * s3, -c1 * s2,
        states[b, a, L.ROLL_RATE], states[b, a, L.PITCH_RATE], states[b, a, L.YAW_RATE],
    )  # fmt: skip
    for k in range(3):
        flat[b, a, L.FLAT_POSITION + k] = states[b, a, L.POSITION_X + k]
        flat[b, a, L.FLAT_VELOCITY + k] = states[b, a, L.VELOCITY_X + k]
    flat[b, a, L.FLAT_ACCELERATION] = -zm * a0
    flat[b, a, L.FLAT_ACCELERATION + 1] = -zm * a1
    flat[b, a, L.FLAT_ACCELERATION + 2] = -zm * a2 + c.gravity
    flat[b, a, L.FLAT_JERK] = -xm * a0 - zm * jw0
    flat[b, a, L.FLAT_JERK + 1] = -xm * a1 - zm * jw1
    flat[b, a, L.FLAT_JERK + 2] = -xm * a2 - zm * jw2
    flat[b, a, L.FLAT_YAW], flat[b, a, L.FLAT_YAW_RATE] = states[b, a, L.YAW], states[b, a, L.YAW_RATE]


@njit(cache=True, inline="always")
def _at(row, i):
    """Index of entry ``i`` of lane row ``row`` in a flat RK4 scratch (rows of :data:`BLOCK`)."""
    return row * BLOCK + i


@njit(inline="always")
def padded_lanes(n, block):
    """The lanes a block of ``n`` ≥ 1 quadrotors computes: n rounded up to a multiple of
    :data:`LANE_MULTIPLE`, at most ``block``; the lanes past n hold copies of quadrotor n − 1
    and are not written back (every lane is computed on its own, so they change nothing)."""
    return min(block, (n + LANE_MULTIPLE - 1) // LANE_MULTIPLE * LANE_MULTIPLE)


#: Compiler flags of the RK4 kernel's right-hand side. error_model="numpy": a division compiles
#: without Python's zero-division check, whose branch would keep the loops scalar (every divisor
#: is floored away from zero anyway). fastmath "contract" only: a product and a sum may fuse into
#: one multiply–add, rounded once instead of twice (no reassociation, no finite-math
#: assumptions); 6–17 % faster, and the agreement with numpy stays at ~1e-12.
LANE_FLAGS = {"error_model": "numpy", "fastmath": {"contract"}}


@njit(cache=True, inline="always", **LANE_FLAGS)
def trig_rows(s, n, angles, trig, block):
    """Rows ``trig`` … +5 of a flat lane scratch ``s`` (rows of ``block``) ← sin, cos of the
    three angle rows from ``angles`` (φ, θ, ψ): :func:`sincos`, libm beyond
    :data:`POLY_TRIG_LIMIT` (and for NaN). Inlined with constant rows, so that the loops
    vectorise without overlap checks."""
    for row in range(3):
        angle, sin_row, cos_row = angles + row, trig + 2 * row, trig + 2 * row + 1
        for i in range(n):
            sine, cosine = sincos(s[angle * block + i])
            s[sin_row * block + i] = sine
            s[cos_row * block + i] = cosine
        for i in range(n):
            if not abs(s[angle * block + i]) < POLY_TRIG_LIMIT:  # also NaN
                s[sin_row * block + i] = np.sin(s[angle * block + i])
                s[cos_row * block + i] = np.cos(s[angle * block + i])


#: Lane rows of :func:`flat_vectors_teams`' scratch, each :data:`BLOCK` long: the angles (3)
#: and their sines and cosines (6).
FLAT_ANGLES, FLAT_TRIG = 0, 3


@njit(cache=True, **COMPILED_ONLY, **LANE_FLAGS)
def flat_vectors_teams(states, lo, hi, c, flat):
    """:func:`flat_vector_of` for every quadrotor of teams ``lo`` … ``hi − 1``, in blocks of
    :data:`BLOCK` quadrotors numbered team by team: each block's roll, pitch and yaw gathered
    into lane rows, their sines and cosines by :func:`trig_rows` (vectorised, libm beyond
    :data:`POLY_TRIG_LIMIT`; over :func:`padded_lanes`), then each quadrotor's flat vector.
    The errors stage of 1 024 teams of 7 on one thread took 0.64–0.73 ms with a sine/cosine
    per quadrotor; it takes 0.44–0.46 ms this way (alternating runs)."""
    agents = states.shape[1]
    total = (hi - lo) * agents
    s = np.empty((FLAT_TRIG + 6) * BLOCK)
    t = FLAT_TRIG
    b, a = lo, 0  # the block's first quadrotor, counted on rather than divided out
    for start in range(0, total, BLOCK):
        n = min(BLOCK, total - start)
        gather_b, gather_a = b, a
        for i in range(n):
            for j in range(3):
                s[_at(FLAT_ANGLES + j, i)] = states[gather_b, gather_a, L.ROLL + j]
            gather_a += 1
            if gather_a == agents:
                gather_b, gather_a = gather_b + 1, 0
        lanes = padded_lanes(n, BLOCK)
        for j in range(3):
            for i in range(n, lanes):
                s[_at(FLAT_ANGLES + j, i)] = s[_at(FLAT_ANGLES + j, n - 1)]
        trig_rows(s, lanes, FLAT_ANGLES, t, BLOCK)
        for i in range(n):
            flat_vector_of(
                states, b, a, c, flat, s[_at(t, i)], s[_at(t + 1, i)], s[_at(t + 2, i)], s[_at(t + 3, i)],
                s[_at(t + 4, i)], s[_at(t + 5, i)],
            )  # fmt: skip
            a += 1
            if a == agents:
                b, a = b + 1, 0


@njit(cache=True, inline="always", **LANE_FLAGS)
def rk4_update_rows(s, n, q, h, rows, x, stage, k, total, block):
    """After stage ``q`` (0 … 3) of an RK4 substep of length ``h``: with k_q in the rows ``k``
    … of a flat lane scratch ``s`` (rows of ``block``), update the running sum k1 + 2 k2 + 2 k3
    (rows ``total`` …) and the next stage state (rows ``stage`` …), or for q = 3 the state
    (rows ``x`` …), for ``rows`` entries: x + (h/6)(k1 + 2 k2 + 2 k3 + k4) in that order."""
    if q == 0:
        for j in range(rows):
            for i in range(n):
                s[(total + j) * block + i] = s[(k + j) * block + i]
                s[(stage + j) * block + i] = s[(x + j) * block + i] + HALF * h * s[(k + j) * block + i]
    elif q < 3:
        weight = HALF * h if q == 1 else h
        for j in range(rows):
            for i in range(n):
                s[(total + j) * block + i] = s[(total + j) * block + i] + TWO * s[(k + j) * block + i]
                s[(stage + j) * block + i] = s[(x + j) * block + i] + weight * s[(k + j) * block + i]
    else:
        for j in range(rows):
            for i in range(n):
                s[(x + j) * block + i] = s[(x + j) * block + i] + (h / SIX) * (
                    s[(total + j) * block + i] + s[(k + j) * block + i]
                )


@njit(cache=True, **COMPILED_ONLY, **LANE_FLAGS)
def closed_loop_rhs_lanes(s, n, c):
    """Rows :data:`LANE_K` … +13 of the scratch ``s`` ← model(x, inner_loop(x, r)) for the n
    quadrotors whose states are the rows :data:`LANE_STAGE` … +13 and whose commands are the
    rows :data:`LANE_COMMAND` … +3 (numpy twin:
    :func:`~quadform_env.physics.closed_loop_derivative`); rows :data:`LANE_TRIG` … +5 receive
    sin φ, cos φ, sin θ, cos θ, sin ψ, cos ψ.

    Every access is the one buffer at a constant distance of whole rows, so the compiler needs
    no aliasing checks and vectorises the loops across quadrotors (with one array per row it
    cannot: hundreds of runtime overlap checks). Fixed rows also mean one compiled body."""
    x, k, t, r = LANE_STAGE, LANE_K, LANE_TRIG, LANE_COMMAND
    trig_rows(s, n, x + L.ROLL, t, BLOCK)
    m, g = c.mass, c.gravity
    for i in range(n):  # no inner loop here: only innermost loops are vectorised
        zeta, xi = s[_at(x + L.THRUST, i)], s[_at(x + L.THRUST_RATE, i)]
        eta, beta, gamma = s[_at(x + L.ROLL_RATE, i)], s[_at(x + L.PITCH_RATE, i)], s[_at(x + L.YAW_RATE, i)]
        s1, c1, s2, c2 = s[_at(t, i)], s[_at(t + 1, i)], s[_at(t + 2, i)], s[_at(t + 3, i)]
        s3, c3 = s[_at(t + 4, i)], s[_at(t + 5, i)]
        w0, w1, w2, w4, f0, f1, f2, a0, a1, a2, p0, p1, p2, e0, e1, e2 = inner_loop_terms(
            zeta, xi, eta, beta, gamma, s[_at(r, i)], s[_at(r + 1, i)], s[_at(r + 2, i)], s[_at(r + 3, i)],
            s1, c1, s2, c2, s3, c3, c,
        )  # fmt: skip
        zm = zeta / m
        zeta_safe = away_from_zero(zeta, c.thrust_floor)
        cos_safe = away_from_zero(c1, c.cos_floor)
        s[_at(k + L.POSITION_X, i)] = s[_at(x + L.VELOCITY_X, i)]
        s[_at(k + L.POSITION_X + 1, i)] = s[_at(x + L.VELOCITY_X + 1, i)]
        s[_at(k + L.POSITION_X + 2, i)] = s[_at(x + L.VELOCITY_X + 2, i)]
        s[_at(k + L.VELOCITY_X, i)] = -zm * a0
        s[_at(k + L.VELOCITY_X + 1, i)] = -zm * a1
        s[_at(k + L.VELOCITY_X + 2, i)] = g - zm * a2
        s[_at(k + L.THRUST, i)] = xi
        s[_at(k + L.THRUST_RATE, i)] = -m * (a0 * w0 + a1 * w1 + a2 * w2)  # ū1
        s[_at(k + L.ROLL, i)] = eta
        s[_at(k + L.PITCH, i)] = beta
        s[_at(k + L.YAW, i)] = gamma
        s[_at(k + L.ROLL_RATE, i)] = f0 - m * (p0 * w0 + p1 * w1 + p2 * w2) / zeta_safe  # f + u2/Ixx
        s[_at(k + L.PITCH_RATE, i)] = f1 - m * (e0 * w0 + e1 * w1 + e2 * w2) / (zeta_safe * cos_safe)  # f + u3/Iyy
        s[_at(k + L.YAW_RATE, i)] = f2 + w4  # f + u4/Izz


@njit(cache=True, **COMPILED_ONLY, **LANE_FLAGS)
def rk4_lanes(n, dt, substeps, c, s):
    """RK4 of the n quadrotors held in the flat scratch ``s`` (:data:`SCRATCH_SIZE`,): states in
    rows :data:`LANE_STATE` … +13 (advanced in place), commands in rows :data:`LANE_COMMAND` … +3
    (held over ``dt``, zero-order hold); the other rows are work space. The stages keep the
    sum k1 + 2 k2 + 2 k3 as they go, in the order of x + (h/6)(k1 + 2 k2 + 2 k3 + k4)."""
    h = FLOAT(dt / substeps)
    x, stage, k, total = LANE_STATE, LANE_STAGE, LANE_K, LANE_SUM
    for _ in range(substeps):
        for j in range(L.STATE_DIM):
            for i in range(n):
                s[_at(stage + j, i)] = s[_at(x + j, i)]
        # one call site for k1 … k4: each call site would be a copy of the inlined derivative
        # that LLVM optimises again in every caller (cold-start compile time)
        for q in range(4):
            closed_loop_rhs_lanes(s, n, c)
            rk4_update_rows(s, n, q, h, L.STATE_DIM, x, stage, k, total, BLOCK)


@njit(cache=True, **COMPILED_ONLY)
def rk4_block(states, commands, start, stop, dt, substeps, c, scratch):
    """RK4 of quadrotors start … stop−1 (at most :data:`BLOCK`) of ``states`` (n, 14) in place
    with the commands (n, 4) held; ``scratch`` is a flat (:data:`SCRATCH_SIZE`,) work array
    (:func:`padded_lanes` of it)."""
    n = stop - start
    lanes = padded_lanes(n, BLOCK)
    for j in range(L.STATE_DIM):
        for i in range(lanes):
            scratch[_at(LANE_STATE + j, i)] = states[start + min(i, n - 1), j]
    for j in range(L.INPUT_DIM):
        for i in range(lanes):
            scratch[_at(LANE_COMMAND + j, i)] = commands[start + min(i, n - 1), j]
    rk4_lanes(lanes, dt, substeps, c, scratch)
    for j in range(L.STATE_DIM):
        for i in range(n):
            states[start + i, j] = scratch[_at(LANE_STATE + j, i)]


@njit(cache=True, inline="always")
def team_quadrotor(teams, k, agents):
    """(b, a): quadrotor k of a block numbered team by team down ``teams`` (k = t A + a for
    agent a of team ``teams[t]``)."""
    t = k // agents
    return teams[t], k - t * agents


@njit(cache=True, **COMPILED_ONLY)
def rk4_team_block(states, commands, teams, start, stop, dt, substeps, c, scratch):
    """:func:`rk4_block` for the quadrotors of the teams listed in ``teams`` (int64) of B teams,
    ``states`` (B, A, 14) and ``commands`` (B, A, 4), numbered team by team down the list
    (k = t A + a for agent a of team ``teams[t]``): the fused step's blocks span teams, and the
    teams of a piece that integrate the nominal model go in one call however they interleave
    with the others, without reshaping the arrays (numba's reshape compiles its error path,
    seconds of cold start); :func:`padded_lanes` of the scratch."""
    n, agents = stop - start, states.shape[1]
    lanes = padded_lanes(n, BLOCK)
    for i in range(lanes):
        b, a = team_quadrotor(teams, start + min(i, n - 1), agents)
        for j in range(L.STATE_DIM):
            scratch[_at(LANE_STATE + j, i)] = states[b, a, j]
        for j in range(L.INPUT_DIM):
            scratch[_at(LANE_COMMAND + j, i)] = commands[b, a, j]
    rk4_lanes(lanes, dt, substeps, c, scratch)
    for i in range(n):
        b, a = team_quadrotor(teams, start + i, agents)
        for j in range(L.STATE_DIM):
            states[b, a, j] = scratch[_at(LANE_STATE + j, i)]


#: Quadrotors per block of the plant RK4 (its 99 lane rows of 32 fit the first-level cache).
PLANT_BLOCK = 32
#: Lane rows of a plant block's flat scratch, each :data:`PLANT_BLOCK` long: the integrated
#: state (the 14 states and the 4 rotor thrusts), the held command (4), the stage state (18),
#: its derivative (18), the running sum (18), the trigonometry (6) and the plant (17:
#: :data:`PLANT_FIELDS`).
PLANT_STATE, PLANT_COMMAND, PLANT_STAGE, PLANT_K, PLANT_SUM, PLANT_TRIG, PLANT_PARAMS = 0, 18, 22, 40, 58, 76, 82
#: Rows of the integrated plant state: Π (14) and the rotor thrusts f (4).
PLANT_ROWS = L.STATE_DIM + 4
#: The plant's rows from :data:`PLANT_PARAMS`, in the forms the right-hand side multiplies by
#: (a division per use took a third of the plant's cost over the nominal model): 1/M_p [1/kg],
#: 1/I_p (3) [1/(kg m²)], the gyroscopic coefficients ((I_yy − I_zz)/I_xx, (I_zz − I_xx)/I_yy,
#: (I_xx − I_yy)/I_zz)_p, the external force (3) [N], the rotor model (on, l/√2 [m], k_m [m],
#: f_min, f_max [N], 1/τ_m [1/s] (0: no lag), 1/(4 l/√2) [1/m], 1/(4 k_m) [1/m]) and the rotors'
#: efficiencies (4).
PLANT_INVERSE_MASS, PLANT_INVERSE_INERTIA, PLANT_GYRO, PLANT_FORCE, PLANT_ROTOR, PLANT_EFFICIENCY = 0, 1, 4, 7, 10, 18
#: Length of a plant block's flat scratch (104 rows of :data:`PLANT_BLOCK`).
PLANT_SCRATCH_SIZE = (PLANT_PARAMS + 22) * PLANT_BLOCK


@njit(cache=True, inline="always")
def _plant_at(row, i):
    """Index of entry ``i`` of lane row ``row`` in a flat plant scratch (rows of :data:`PLANT_BLOCK`)."""
    return row * PLANT_BLOCK + i


@njit(cache=True, inline="always", **LANE_FLAGS)
def rotor_thrust(command, efficiency, lower, upper, inverse_lag, thrust):
    """One rotor: its target f* = efficiency · clip(command, f_min, f_max), the thrust it
    delivers (its state f with a lag, 1/τ_m > 0, else f*) and its rate (f* − f)/τ_m (0 without
    lag), both branches computed and one selected, so that the loop vectorises."""
    target = efficiency * min(upper, max(lower, command))
    lagged = inverse_lag > 0.0
    return (thrust if lagged else target), ((target - thrust) * inverse_lag if lagged else 0.0)


def _plant_rhs(rotors: bool):
    """The right-hand side of the plant lanes, with the rotor model (``rotors``) or without it
    (a closure constant: the branch not taken is pruned)."""

    def rhs(s, n, c):
        r"""Rows :data:`PLANT_K` … +17 of a plant scratch ``s`` ← (Π', ḟ) of the n plants whose
        stage states are the rows :data:`PLANT_STAGE` … +17 (without the rotor model: rows
        … +13 ← Π' from the rows … +13), for plants that differ from the nominal model the
        inner loop inverts (numpy twin: :func:`~quadform_env.physics.integrate.plant_derivative`).

        U = inner_loop(Π, r; nominal) as in the nominal kernel; with the rotor model on, the
        rotors turn (ζ, u2, u3, u4) into the realised wrench: commands f_cmd = M⁻¹ (ζ, τ) of the
        X configuration (base ζ/4, roll–pitch (±u2 ± u3)/(4 l/√2), yaw ±u4/(4 k_m)), each rotor
        through :func:`rotor_thrust`, then T = Σ f, τx = (l/√2)(−f0 + f1 + f2 − f3), τy =
        (l/√2)(f0 − f1 + f2 − f3), τz = k_m (f0 + f1 − f2 − f3); with it off, the wrench passes
        and ḟ = 0. The plant: v̇ = (F − T a)/M_p + g e3, ω̇ = f_ω(I_p) + τ/I_p. Each division by a
        plant parameter is a product with its reciprocal from the plant rows (:data:`PLANT_PARAMS`
        …), which the team block computes once per step (:func:`body_reciprocals`,
        :func:`rotor_reciprocals`)."""
        x, t, r, p, k = PLANT_STAGE, PLANT_TRIG, PLANT_COMMAND, PLANT_PARAMS, PLANT_K
        trig_rows(s, n, x + L.ROLL, t, PLANT_BLOCK)
        m = c.mass
        for i in range(n):
            zeta, xi = s[_plant_at(x + L.THRUST, i)], s[_plant_at(x + L.THRUST_RATE, i)]
            eta, beta = s[_plant_at(x + L.ROLL_RATE, i)], s[_plant_at(x + L.PITCH_RATE, i)]
            gamma = s[_plant_at(x + L.YAW_RATE, i)]
            s1, c1, s2, c2 = s[_plant_at(t, i)], s[_plant_at(t + 1, i)], s[_plant_at(t + 2, i)], s[_plant_at(t + 3, i)]
            s3, c3 = s[_plant_at(t + 4, i)], s[_plant_at(t + 5, i)]
            w0, w1, w2, w4, _, _, _, a0, a1, a2, p0, p1, p2, e0, e1, e2 = inner_loop_terms(
                zeta, xi, eta, beta, gamma, s[_plant_at(r, i)], s[_plant_at(r + 1, i)], s[_plant_at(r + 2, i)],
                s[_plant_at(r + 3, i)], s1, c1, s2, c2, s3, c3, c,
            )  # fmt: skip
            zeta_safe = away_from_zero(zeta, c.thrust_floor)
            cos_safe = away_from_zero(c1, c.cos_floor)
            u1 = -m * (a0 * w0 + a1 * w1 + a2 * w2)
            u2 = -(m * c.inertia_xx) * (p0 * w0 + p1 * w1 + p2 * w2) / zeta_safe
            u3 = -(m * c.inertia_yy) * (e0 * w0 + e1 * w1 + e2 * w2) / (zeta_safe * cos_safe)
            u4 = c.inertia_zz * w4
            if rotors:
                rotor = p + PLANT_ROTOR
                on = s[_plant_at(rotor, i)] > 0.5
                half, yaw = s[_plant_at(rotor + 1, i)], s[_plant_at(rotor + 2, i)]
                lower, upper = s[_plant_at(rotor + 3, i)], s[_plant_at(rotor + 4, i)]
                inverse_lag = s[_plant_at(rotor + 5, i)]
                inverse_s4, inverse_k4 = s[_plant_at(rotor + 6, i)], s[_plant_at(rotor + 7, i)]
                base, twist = 0.25 * zeta, u4 * inverse_k4
                f = x + L.STATE_DIM  # the rotor thrusts' rows
                e = p + PLANT_EFFICIENCY
                d0, q0 = rotor_thrust(
                    base + (-u2 + u3) * inverse_s4 + twist,
                    s[_plant_at(e, i)],
                    lower,
                    upper,
                    inverse_lag,
                    s[_plant_at(f, i)],
                )
                d1, q1 = rotor_thrust(
                    base + (u2 - u3) * inverse_s4 + twist, s[_plant_at(e + 1, i)], lower, upper, inverse_lag,
                    s[_plant_at(f + 1, i)],
                )  # fmt: skip
                d2, q2 = rotor_thrust(
                    base + (u2 + u3) * inverse_s4 - twist, s[_plant_at(e + 2, i)], lower, upper, inverse_lag,
                    s[_plant_at(f + 2, i)],
                )  # fmt: skip
                d3, q3 = rotor_thrust(
                    base + (-u2 - u3) * inverse_s4 - twist, s[_plant_at(e + 3, i)], lower, upper, inverse_lag,
                    s[_plant_at(f + 3, i)],
                )  # fmt: skip
                thrust = (d0 + d1 + d2 + d3) if on else zeta
                torque_x = half * (-d0 + d1 + d2 - d3) if on else u2
                torque_y = half * (d0 - d1 + d2 - d3) if on else u3
                torque_z = yaw * (d0 + d1 - d2 - d3) if on else u4
            else:  # the wrench the inner loop asks for
                thrust, torque_x, torque_y, torque_z = zeta, u2, u3, u4
            inverse_mass = s[_plant_at(p + PLANT_INVERSE_MASS, i)]
            inverse_ixx, inverse_iyy = (
                s[_plant_at(p + PLANT_INVERSE_INERTIA, i)],
                s[_plant_at(p + PLANT_INVERSE_INERTIA + 1, i)],
            )
            inverse_izz = s[_plant_at(p + PLANT_INVERSE_INERTIA + 2, i)]
            gyro_x, gyro_y, gyro_z = (
                s[_plant_at(p + PLANT_GYRO, i)],
                s[_plant_at(p + PLANT_GYRO + 1, i)],
                s[_plant_at(p + PLANT_GYRO + 2, i)],
            )
            s[_plant_at(k + L.POSITION_X, i)] = s[_plant_at(x + L.VELOCITY_X, i)]  # no inner loop: see
            s[_plant_at(k + L.POSITION_X + 1, i)] = s[_plant_at(x + L.VELOCITY_X + 1, i)]  # closed_loop_rhs_lanes
            s[_plant_at(k + L.POSITION_X + 2, i)] = s[_plant_at(x + L.VELOCITY_X + 2, i)]
            force = p + PLANT_FORCE
            s[_plant_at(k + L.VELOCITY_X, i)] = (s[_plant_at(force, i)] - thrust * a0) * inverse_mass
            s[_plant_at(k + L.VELOCITY_X + 1, i)] = (s[_plant_at(force + 1, i)] - thrust * a1) * inverse_mass
            s[_plant_at(k + L.VELOCITY_X + 2, i)] = (
                s[_plant_at(force + 2, i)] - thrust * a2
            ) * inverse_mass + c.gravity
            s[_plant_at(k + L.THRUST, i)] = xi
            s[_plant_at(k + L.THRUST_RATE, i)] = u1
            s[_plant_at(k + L.ROLL, i)] = eta
            s[_plant_at(k + L.PITCH, i)] = beta
            s[_plant_at(k + L.YAW, i)] = gamma
            s[_plant_at(k + L.ROLL_RATE, i)] = gyro_x * beta * gamma + torque_x * inverse_ixx
            s[_plant_at(k + L.PITCH_RATE, i)] = gyro_y * eta * gamma + torque_y * inverse_iyy
            s[_plant_at(k + L.YAW_RATE, i)] = gyro_z * eta * beta + torque_z * inverse_izz
            if rotors:
                s[_plant_at(k + L.STATE_DIM, i)] = q0 if on else 0.0
                s[_plant_at(k + L.STATE_DIM + 1, i)] = q1 if on else 0.0
                s[_plant_at(k + L.STATE_DIM + 2, i)] = q2 if on else 0.0
                s[_plant_at(k + L.STATE_DIM + 3, i)] = q3 if on else 0.0

    rhs.__name__ = rhs.__qualname__ = "plant_rhs_lanes" if rotors else "rigid_rhs_lanes"
    return njit(cache=True, **COMPILED_ONLY, **LANE_FLAGS)(rhs)


#: :func:`_plant_rhs` with the rotor model: rows :data:`PLANT_K` … +17.
plant_rhs_lanes = _plant_rhs(True)
#: :func:`_plant_rhs` of plants without rotors (their wrench is the inner loop's): rows
#: :data:`PLANT_K` … +13, from the plant rows up to :data:`PLANT_ROTOR`; for each lane the
#: numbers :data:`plant_rhs_lanes` computes for a lane with its rotor model off.
rigid_rhs_lanes = _plant_rhs(False)


def _plant_rk4_lanes(rotors: bool):
    """RK4 of the plant lanes with the rotor model (``rotors``: 18 integrated rows) or without
    it (the 14 states), a closure constant like :func:`_plant_rhs`."""
    rows = PLANT_ROWS if rotors else L.STATE_DIM

    def lanes(n, dt, substeps, c, s):
        """RK4 of the n plants (and their rotors, with the rotor model) held in a flat plant
        scratch ``s`` (:data:`PLANT_SCRATCH_SIZE`,), like :func:`rk4_lanes`: the integrated
        rows advanced in place, the command and the plant (its force included) held over
        ``dt`` (numpy twin: :func:`~quadform_env.physics.integrate.plant_step_numpy`)."""
        h = dt / substeps
        x, stage, k, total = PLANT_STATE, PLANT_STAGE, PLANT_K, PLANT_SUM
        for _ in range(substeps):
            for j in range(rows):
                for i in range(n):
                    s[_plant_at(stage + j, i)] = s[_plant_at(x + j, i)]
            for q in range(4):
                if rotors:
                    plant_rhs_lanes(s, n, c)
                else:
                    rigid_rhs_lanes(s, n, c)
                rk4_update_rows(s, n, q, h, rows, x, stage, k, total, PLANT_BLOCK)

    lanes.__name__ = lanes.__qualname__ = "plant_rk4_lanes" if rotors else "rigid_rk4_lanes"
    return njit(cache=True, **COMPILED_ONLY, **LANE_FLAGS)(lanes)


#: The plant lanes' RK4 with the rotor model (the 14 states and the 4 rotor thrusts).
plant_rk4_lanes = _plant_rk4_lanes(True)
#: The plant lanes' RK4 without rotors (the 14 states).
rigid_rk4_lanes = _plant_rk4_lanes(False)


@njit(cache=True, error_model="numpy")
def body_reciprocals(n, s):
    """The body rows of a plant scratch ``s`` in the forms :func:`plant_rhs_lanes` multiplies
    by, in place, for its first n lanes: M_p → 1/M_p, I_p → 1/I_p and the gyroscopic
    coefficients; a pass over contiguous rows of its own, which the compiler vectorises, where
    the gather of each lane from its team did not."""
    p = PLANT_PARAMS
    for i in range(n):
        s[_plant_at(p + PLANT_INVERSE_MASS, i)] = 1.0 / s[_plant_at(p + PLANT_INVERSE_MASS, i)]
        ixx, iyy = s[_plant_at(p + PLANT_INVERSE_INERTIA, i)], s[_plant_at(p + PLANT_INVERSE_INERTIA + 1, i)]
        izz = s[_plant_at(p + PLANT_INVERSE_INERTIA + 2, i)]
        s[_plant_at(p + PLANT_INVERSE_INERTIA, i)] = 1.0 / ixx
        s[_plant_at(p + PLANT_INVERSE_INERTIA + 1, i)] = 1.0 / iyy
        s[_plant_at(p + PLANT_INVERSE_INERTIA + 2, i)] = 1.0 / izz
        s[_plant_at(p + PLANT_GYRO, i)] = (iyy - izz) / ixx
        s[_plant_at(p + PLANT_GYRO + 1, i)] = (izz - ixx) / iyy
        s[_plant_at(p + PLANT_GYRO + 2, i)] = (ixx - iyy) / izz


@njit(cache=True, error_model="numpy")
def rotor_reciprocals(n, s):
    """The rotor rows of a plant scratch ``s`` (on, l, k_m, f_min, f_max, τ_m) → (on, l/√2, k_m,
    f_min, f_max, 1/τ_m or 0, 1/(4 l/√2) or 0, 1/(4 k_m) or 0) in place, for its first n lanes,
    like :func:`body_reciprocals` (the numpy error model: a division by zero gives inf, and the
    branch not taken drops it)."""
    rotor = PLANT_PARAMS + PLANT_ROTOR
    for i in range(n):
        on = s[_plant_at(rotor, i)] > 0.5
        half = s[_plant_at(rotor + 1, i)] / np.sqrt(2.0)
        yaw, lag = s[_plant_at(rotor + 2, i)], s[_plant_at(rotor + 5, i)]
        s[_plant_at(rotor + 1, i)] = half
        s[_plant_at(rotor + 5, i)] = 1.0 / lag if lag > 0.0 else 0.0
        s[_plant_at(rotor + 6, i)] = 1.0 / (4.0 * half) if on else 0.0
        s[_plant_at(rotor + 7, i)] = 1.0 / (4.0 * yaw) if on else 0.0


def _plant_team_block(rotors: bool):
    """The plant RK4 of a block of quadrotors with the rotor model (``rotors``) or without it,
    a closure constant like :func:`_plant_rhs`."""

    def block(states, world, commands, teams, start, stop, dt, substeps, c, scratch):
        """RK4 of the plants start … stop−1 (at most :data:`PLANT_BLOCK`) of the teams listed in
        ``teams``, numbered down the list like :func:`rk4_team_block`: ``states`` (B, A, 14),
        ``commands`` (B, A, 4) held, the plant arrays of ``world`` (a
        :class:`~quadform_env.sim.step_data.WorldStruct`, its arrays bound to local names: a
        ``StructRef``'s fields are reloaded at each use in a loop that writes) and, with the
        rotor model, the rotor arrays and the rotor thrusts ``world.rotor_thrust`` (B, A, 4) in
        place. Gathers each lane (:func:`padded_lanes` of them), then the reciprocals
        (:func:`body_reciprocals`, :func:`rotor_reciprocals`)."""
        n, agents = stop - start, states.shape[1]
        lanes = padded_lanes(n, PLANT_BLOCK)
        thrusts, efficiency, force, mass, inertia = (
            world.rotor_thrust,
            world.rotor_efficiency,
            world.force,
            world.mass,
            world.inertia,
        )
        rotor_on, arm, yaw, lag, lower, upper = (
            world.rotor_on,
            world.rotor_arm,
            world.rotor_yaw,
            world.rotor_lag,
            world.rotor_min,
            world.rotor_max,
        )
        p = PLANT_PARAMS
        rotor = p + PLANT_ROTOR
        for i in range(lanes):
            b, a = team_quadrotor(teams, start + min(i, n - 1), agents)
            for j in range(L.STATE_DIM):
                scratch[_plant_at(PLANT_STATE + j, i)] = states[b, a, j]
            for j in range(4):
                scratch[_plant_at(PLANT_COMMAND + j, i)] = commands[b, a, j]
            scratch[_plant_at(p + PLANT_INVERSE_MASS, i)] = mass[b, a]
            for j in range(3):
                scratch[_plant_at(p + PLANT_INVERSE_INERTIA + j, i)] = inertia[b, a, j]
                scratch[_plant_at(p + PLANT_FORCE + j, i)] = force[b, a, j]
            if rotors:
                for j in range(4):
                    scratch[_plant_at(PLANT_STATE + L.STATE_DIM + j, i)] = thrusts[b, a, j]
                    scratch[_plant_at(p + PLANT_EFFICIENCY + j, i)] = efficiency[b, a, j]
                scratch[_plant_at(rotor, i)] = 1.0 if rotor_on[b, a] else 0.0
                scratch[_plant_at(rotor + 1, i)] = arm[b, a]
                scratch[_plant_at(rotor + 2, i)] = yaw[b, a]
                scratch[_plant_at(rotor + 3, i)] = lower[b, a]
                scratch[_plant_at(rotor + 4, i)] = upper[b, a]
                scratch[_plant_at(rotor + 5, i)] = lag[b, a]
        body_reciprocals(lanes, scratch)
        if rotors:
            rotor_reciprocals(lanes, scratch)
            plant_rk4_lanes(lanes, dt, substeps, c, scratch)
        else:
            rigid_rk4_lanes(lanes, dt, substeps, c, scratch)
        for i in range(n):
            b, a = team_quadrotor(teams, start + i, agents)
            for j in range(L.STATE_DIM):
                states[b, a, j] = scratch[_plant_at(PLANT_STATE + j, i)]
            if rotors:
                for j in range(4):
                    thrusts[b, a, j] = scratch[_plant_at(PLANT_STATE + L.STATE_DIM + j, i)]

    block.__name__ = block.__qualname__ = "plant_rk4_team_block" if rotors else "rigid_rk4_team_block"
    return njit(cache=True, **COMPILED_ONLY)(block)


#: The plant RK4 of a block of quadrotors with the rotor model.
plant_rk4_team_block = _plant_team_block(True)
#: The plant RK4 of a block of quadrotors of teams without rotors (their thrusts left alone): for
#: each quadrotor the numbers :data:`plant_rk4_team_block` computes with its rotor model off.
rigid_rk4_team_block = _plant_team_block(False)


def _rk4(loop, parallel):
    @njit(cache=True, parallel=parallel)
    def rk4(states, commands, dt, substeps, constants):
        """RK4 step of (n, 14) states in place with (n, 4) held commands."""
        n = states.shape[0]
        for block in loop((n + BLOCK - 1) // BLOCK):
            start, stop = block * BLOCK, min(n, (block + 1) * BLOCK)
            scratch = np.empty(SCRATCH_SIZE, dtype=states.dtype)
            rk4_block(states, commands, start, stop, dt, substeps, constants[0], scratch)

    return rk4


#: The batched RK4 step, serial and threaded (see :mod:`quadform_env._numba`).
rk4 = batched(_rk4)


# --------------------------------------------------------------------------- float32 lanes
# Cephes' sinf/cosf: π/2 in three float32 parts (the first of 8 bits, so that k times it is
# exact for |k| < 2¹⁶), and the minimax polynomials of sin and cos on [−π/4, π/4] in float32.
_F32 = np.float32
_PIO2_1F, _PIO2_2F, _PIO2_3F = _F32(1.5703125), _F32(4.837512969970703125e-4), _F32(7.54978995489188216e-8)
_TWO_OVER_PI_F = _F32(6.36619772367581382433e-01)
_S1F, _S2F, _S3F = _F32(-1.6666654611e-1), _F32(8.3321608736e-3), _F32(-1.9515295891e-4)
_C1F, _C2F, _C3F = _F32(4.166664568298827e-2), _F32(-1.388731625493765e-3), _F32(2.443315711809948e-5)
_ZERO_F, _QUARTER_F, _HALF_F, _ONE_F, _TWO_F, _THREE_F, _FOUR_F = (_F32(v) for v in (0, 0.25, 0.5, 1, 2, 3, 4))
#: Beyond this |angle| [rad] the float32 polynomial gives way to libm (Cephes' bound for sinf).
POLY_TRIG_LIMIT_FLOAT32 = 8192.0


@njit(cache=True, inline="always", **LANE_FLAGS)
def sincos_float32(x):
    """(sin x, cos x) of a float32 ``x`` in float32 arithmetic, branch-free like :func:`sincos`:
    within 1.2e-7 of the exact values (about one float32 ulp of 1) for |x| <
    :data:`POLY_TRIG_LIMIT_FLOAT32` (tested), and within 1.5 ulps of each value for |x| < 10."""
    k = np.floor(x * _TWO_OVER_PI_F + _HALF_F)
    r = ((x - k * _PIO2_1F) - k * _PIO2_2F) - k * _PIO2_3F
    z = r * r
    s = r + r * z * (_S1F + z * (_S2F + z * _S3F))
    c = (_ONE_F - _HALF_F * z) + z * z * (_C1F + z * (_C2F + z * _C3F))
    q = k - _FOUR_F * np.floor(_QUARTER_F * k)  # quadrant 0 … 3
    odd = (q == _ONE_F) | (q == _THREE_F)
    a = c if odd else s
    b = s if odd else c
    return (-a if q >= _TWO_F else a), (-b if (q == _ONE_F) | (q == _TWO_F) else b)


#: What the float32 twins of the lane functions see instead of the float64 names: the numbers
#: they write by name, the lanes' float type, and the float32 sine/cosine and its bound.
FLOAT32_CONSTANTS = {
    "ZERO": _ZERO_F,
    "HALF": _HALF_F,
    "TWO": _TWO_F,
    "SIX": _F32(6.0),
    "FLOAT": np.float32,
    "sincos": sincos_float32,
    "POLY_TRIG_LIMIT": _F32(POLY_TRIG_LIMIT_FLOAT32),
}


def _float32_twin(dispatcher, cache=True, python_entry=False, **names):
    """The float32 twin of a compiled lane function: the same Python code, compiled with the
    same options, reading :data:`FLOAT32_CONSTANTS` and ``names`` (the twins of the functions it
    calls) instead of the float64 globals; its own name (``…_float32``) keeps its machine code
    apart in numba's cache (``cache=False``: a fresh compile, whose IR can be inspected;
    ``python_entry``: callable from Python even where the original is compiled-only)."""
    source = dispatcher.py_func
    namespace = dict(source.__globals__, **FLOAT32_CONSTANTS, **names)
    twin = types.FunctionType(
        source.__code__, namespace, source.__name__ + "_float32", source.__defaults__, source.__closure__
    )
    twin.__qualname__ = source.__qualname__ + "_float32"
    twin.__doc__ = f"float32 twin of :func:`{source.__name__}` (see :func:`_float32_twin`)."
    dropped = ("nopython", "boundscheck") + (tuple(COMPILED_ONLY) if python_entry else ())
    options = {key: value for key, value in dispatcher.targetoptions.items() if key not in dropped}
    return njit(cache=cache, **options)(twin)


if AVAILABLE:
    trig_rows_float32 = _float32_twin(trig_rows)
    rk4_update_rows_float32 = _float32_twin(rk4_update_rows)
    closed_loop_rhs_lanes_float32 = _float32_twin(
        closed_loop_rhs_lanes,
        trig_rows=trig_rows_float32,
        inner_loop_terms=_float32_twin(inner_loop_terms),
        away_from_zero=_float32_twin(away_from_zero),
    )
    rk4_lanes_float32 = _float32_twin(
        rk4_lanes, closed_loop_rhs_lanes=closed_loop_rhs_lanes_float32, rk4_update_rows=rk4_update_rows_float32
    )
    rk4_block_float32 = _float32_twin(rk4_block, rk4_lanes=rk4_lanes_float32)
    #: :data:`rk4` in float32 lanes: float32 states, commands, step and physics record, and
    #: float32 arithmetic throughout (no float64 constant promotes it; checked in the IR by
    #: ``tests/test_kernels.py``).
    rk4_float32 = Batched(
        _float32_twin(rk4.serial, rk4_block=rk4_block_float32),
        _float32_twin(rk4.parallel, rk4_block=rk4_block_float32),
    )
else:  # pragma: no cover - without numba the numpy reference serves float32 too
    rk4_float32 = None


#: Which groups of inner functions :func:`load_inner_functions` has loaded in this process.
_LOADED_INNER: set = set()


def load_inner_functions(dtype=np.float64, world_type=None, fused_step: bool = False) -> None:
    """Load (or compile) the kernels' inner functions, each from its own library, before any
    function that calls them is loaded: the nominal lanes of ``dtype`` (float64 or float32),
    then the block level of the caller: :func:`rk4_block` for :func:`step_kernel` and
    :func:`step_in_place`, or with ``fused_step`` (float64 only) :func:`rk4_team_block` and
    :func:`flat_vectors_teams` and, given the numba type of the fused step's world (a
    :class:`~quadform_env.sim.step_data.WorldStruct`), the plant lanes for it. Once per process
    and group; the engine and :func:`step_kernel` call it before their first compiled call, each
    loading only the group it calls (the fused step does not call :func:`rk4_block`: compiling
    it took 2 s of a fresh install's first step).

    Why: a process that compiles a kernel builds each inner function's own library first, and
    its callers' calls resolve to those; a process that loads the kernel from numba's cache
    loaded only the caller, whose calls went to the copies linked into it, optimised again
    with the caller, where products and sums fuse into multiply–adds differently (the lanes
    compile with ``fastmath={"contract"}``). The two processes' results differed in the last
    bits (up to 7e-15 after 80 steps of 64 teams). Loading the inner functions first makes a
    loading process call the same copies as a compiling one."""
    if not AVAILABLE:
        return
    from numba import typeof
    from numba import types as nb

    lanes_group = np.dtype(dtype).name  # "float64" or "float32"
    single = lanes_group == "float32"
    if single and (fused_step or world_type is not None):
        raise ValueError("the fused step's inner functions are float64 only")
    block_group = lanes_group + ("/fused" if fused_step else "/block")
    real = nb.float32 if single else nb.float64
    row, rows, team = nb.Array(real, 1, "C"), nb.Array(real, 2, "C"), nb.Array(real, 3, "C")
    index = nb.Array(nb.int64, 1, "C")
    record = typeof(constants(QuadrotorParams(), np.float32 if single else np.float64)[0])
    if lanes_group not in _LOADED_INNER:
        rhs, lanes = closed_loop_rhs_lanes, rk4_lanes
        if single:
            rhs, lanes = closed_loop_rhs_lanes_float32, rk4_lanes_float32
        rhs.compile((row, nb.int64, record))
        lanes.compile((nb.int64, real, nb.int64, record, row))
        _LOADED_INNER.add(lanes_group)
    if block_group not in _LOADED_INNER:
        if fused_step:
            rk4_team_block.compile((team, team, index, nb.int64, nb.int64, real, nb.int64, record, row))
            flat_vectors_teams.compile((team, nb.int64, nb.int64, record, team))
        else:
            block = rk4_block_float32 if single else rk4_block
            block.compile((rows, rows, nb.int64, nb.int64, real, nb.int64, record, row))
        _LOADED_INNER.add(block_group)
    if world_type is not None and world_type not in _LOADED_INNER:
        for rhs, lanes, block in (
            (plant_rhs_lanes, plant_rk4_lanes, plant_rk4_team_block),
            (rigid_rhs_lanes, rigid_rk4_lanes, rigid_rk4_team_block),
        ):
            rhs.compile((row, nb.int64, record))
            lanes.compile((nb.int64, real, nb.int64, record, row))
            block.compile((team, world_type, team, index, nb.int64, nb.int64, real, nb.int64, record, row))
        _LOADED_INNER.add(world_type)


def step_kernel(states: np.ndarray, commands: np.ndarray, dt: float, params: QuadrotorParams, substeps: int = 1):
    """Compiled RK4 step of states (..., 14) with commands (..., 4); returns a new array.

    float64 by default. float32 states run the float32 lanes (:data:`rk4_float32`): float32
    arithmetic and constants throughout, 8 quadrotors per 256-bit vector instead of 4, half the
    memory; one step is within 5e-7 (relative) of float64 (``tests/test_kernels.py``). An
    option, never the default.
    """
    dtype = np.float32 if states.dtype == np.float32 else np.float64
    batch = np.broadcast_shapes(states.shape[:-1], commands.shape[:-1])
    result = np.array(np.broadcast_to(states, batch + (L.STATE_DIM,)), dtype=dtype, order="C").reshape(-1, L.STATE_DIM)
    flat_commands = np.ascontiguousarray(np.broadcast_to(commands, batch + (L.INPUT_DIM,)), dtype=dtype).reshape(
        -1, L.INPUT_DIM
    )
    kernel = (rk4_float32 if dtype is np.float32 else rk4).pick(result.shape[0])
    arguments = (result, flat_commands, dtype(dt), int(substeps), constants(params, dtype))
    if kernel in _CALLED:
        kernel(*arguments)
    else:
        _first_call(kernel, dtype, arguments)
    return result.reshape(batch + (L.STATE_DIM,))


def step_in_place(states: np.ndarray, commands: np.ndarray, dt: float, params: QuadrotorParams, substeps: int = 1):
    """Hot-path form: advance C-contiguous float64 states (n, 14) in place with (n, 4) commands."""
    kernel = rk4.pick(states.shape[0])
    arguments = (states, commands, float(dt), int(substeps), constants(params, np.float64))
    if kernel in _CALLED:
        kernel(*arguments)
    else:
        _first_call(kernel, np.float64, arguments)


#: The variants of :data:`rk4` and :data:`rk4_float32` called once in this process.
_CALLED: set = set()


def _first_call(kernel, dtype, arguments) -> None:
    """The first call of an RK4 variant: its inner functions loaded first (see
    :func:`load_inner_functions`), and the first-compile line printed if numba compiles
    (:mod:`quadform_env._first_compile`)."""
    from quadform_env._first_compile import KERNEL_COMPILE_SECONDS, announcing

    threaded = "threaded" if kernel in (rk4.parallel, getattr(rk4_float32, "parallel", None)) else "serial"
    what = f"the RK4 kernel of quadform_env.physics ({np.dtype(dtype).name}, {threaded})"
    with announcing(what, KERNEL_COMPILE_SECONDS, kernel):
        if np.dtype(dtype).name + "/block" not in _LOADED_INNER:
            load_inner_functions(dtype)
        kernel(*arguments)
    _CALLED.add(kernel)


__all__ = [
    "AVAILABLE",
    "BLOCK",
    "LANE_FLAGS",
    "PARALLEL_THRESHOLD",
    "PHYSICS_RECORD",
    "PLANT_BLOCK",
    "PLANT_SCRATCH_SIZE",
    "SCRATCH_SIZE",
    "closed_loop_rhs_lanes",
    "constants",
    "fill_physics",
    "flat_vector_of",
    "flat_vectors_teams",
    "inner_loop_terms",
    "load_inner_functions",
    "plant_rhs_lanes",
    "plant_rk4_lanes",
    "plant_rk4_team_block",
    "rigid_rhs_lanes",
    "rigid_rk4_lanes",
    "rigid_rk4_team_block",
    "rk4",
    "rk4_block",
    "rk4_float32",
    "rk4_lanes",
    "rk4_team_block",
    "rotor_thrust",
    "sincos",
    "sincos_float32",
    "step_in_place",
    "step_kernel",
    "thrust_direction",
]
