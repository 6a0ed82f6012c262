r"""Fused compiled kernel of the closed-loop RK4 step (numba), used automatically when available.

The kernel evaluates the same scalar mathematics as :mod:`quadform_env.physics.dynamics`
(model, closed-form inner loop, RK4 with the input held): about 600 flops and 12 sine/cosine
pairs per quadrotor per RK4 step, with no temporaries. The numpy implementation stays the
readable reference; the tests check that both agree to ~1e-12.

Layout: the quadrotors of a call are processed in blocks of :data:`BLOCK` in
structure-of-arrays form (one row per state entry), so the loops over quadrotors run on
contiguous memory. The sines and cosines are computed in their own loop with a polynomial
(fdlibm's kernels after a three-part Cody–Waite reduction, within 1 ulp of libm for
|angle| < 10⁵ rad; larger angles fall back to libm), which the compiler vectorises; libm's
scalar calls were 70 % of the step's time.

Why numba: it compiles this scalar Python to machine code, caches it on disk
(``cache=True``: compiled once per machine, then loaded in ~0.1 s), is well kept, ships
wheels wherever numpy does, and needs no build step in the package. Threads are used only
above :data:`PARALLEL_THRESHOLD` quadrotors per call, so a small environment never wakes
numba's thread pool (and never pays its spin-waiting when the other core is busy).

If numba is missing (or ``QUADFORM_DISABLE_NUMBA=1``), :data:`AVAILABLE` is False and every
caller falls back to numpy.
"""

from __future__ import annotations

import functools
import os

import numpy as np

from .dynamics import MIN_COS_ROLL, MIN_THRUST_FRACTION
from .params import QuadrotorParams

#: Quadrotors per call above which the step runs on all cores.
PARALLEL_THRESHOLD = 600
#: Quadrotors per structure-of-arrays block.
BLOCK = 256
#: Beyond this |angle| [rad] the polynomial sine/cosine gives way to libm.
POLY_TRIG_LIMIT = 1.0e5

try:  # pragma: no cover - whichever branch this machine takes
    if os.environ.get("QUADFORM_DISABLE_NUMBA", "") not in ("", "0"):
        raise ImportError("disabled by QUADFORM_DISABLE_NUMBA")
    from numba import njit, prange

    AVAILABLE = True
except ImportError:  # pragma: no cover
    AVAILABLE = False

    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda fn: fn

    prange = range

#: Layout of the constants vector passed to the kernels.
CONSTANTS = ("mass", "inertia_xx", "inertia_yy", "inertia_zz", "gravity", "k1", "k2", "k3", "zeta_floor", "cos_floor")


@functools.lru_cache(maxsize=64)
def _constants(params: QuadrotorParams, dtype: type) -> np.ndarray:
    k1, k2, k3 = params.euler_coupling
    values = [
        params.mass,
        params.inertia_xx,
        params.inertia_yy,
        params.inertia_zz,
        params.gravity,
        k1,
        k2,
        k3,
        MIN_THRUST_FRACTION * params.hover_thrust,
        MIN_COS_ROLL,
    ]
    array = np.array(values, dtype=dtype)
    array.flags.writeable = False
    return array


def constants(params: QuadrotorParams, dtype=np.float64) -> np.ndarray:
    """The kernels' constants vector for ``params`` (see :data:`CONSTANTS`; cached, read-only)."""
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
def _sincos(x):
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


@njit(cache=True)
def _trig(x, t, n):
    """t[0..5] ← sin φ, cos φ, sin θ, cos θ, sin ψ, cos ψ of the n quadrotors in x."""
    for row in range(3):
        angle = x[8 + row]
        sin_row = t[2 * row]
        cos_row = t[2 * row + 1]
        for i in range(n):
            s, c = _sincos(angle[i])
            sin_row[i] = s
            cos_row[i] = c
        for i in range(n):
            if not abs(angle[i]) < POLY_TRIG_LIMIT:  # also NaN
                sin_row[i] = np.sin(angle[i])
                cos_row[i] = np.cos(angle[i])


@njit(cache=True, inline="always")
def _away_from_zero(x, floor):
    if abs(x) < floor:
        return -floor if x < 0.0 else floor
    return x


@njit(cache=True)
def _closed_loop_rhs(x, r, c, out, t, n):
    """out = model(x, inner_loop(x, r)) for n quadrotors; x, out (14, n), r (4, n)."""
    _trig(x, t, n)
    m, g = c[0], c[4]
    k1, k2, k3 = c[5], c[6], c[7]
    for i in range(n):
        zeta, xi = x[6, i], x[7, i]
        eta, beta, gamma = x[11, i], x[12, i], x[13, i]
        s1, c1, s2, c2, s3, c3 = t[0, i], t[1, i], t[2, i], t[3, i], t[4, i], t[5, i]
        # thrust direction a and its derivatives ∂a/∂φ = p, ∂a/∂θ = cos φ e, ∂a/∂ψ = e3 × a
        a0, a1, a2 = c1 * s2 * c3 + s1 * s3, c1 * s2 * s3 - s1 * c3, c1 * c2
        p0, p1, p2 = -s1 * s2 * c3 + c1 * s3, -s1 * s2 * s3 - c1 * c3, -s1 * c2
        e0, e1, e2 = c2 * c3, c2 * s3, -s2
        t0, t1, t2 = c1 * e0, c1 * e1, c1 * e2
        q0, q1 = -a1, a0
        f0, f1, f2 = k1 * beta * gamma, k2 * eta * gamma, k3 * eta * beta
        jw0 = p0 * eta + t0 * beta + q0 * gamma
        jw1 = p1 * eta + t1 * beta + q1 * gamma
        jw2 = p2 * eta + t2 * beta
        jf0 = p0 * f0 + t0 * f1 + q0 * f2
        jf1 = p1 * f0 + t1 * f1 + q1 * f2
        jf2 = p2 * f0 + t2 * f1
        ee, bb, gg = eta * eta, beta * beta, gamma * gamma
        eb, eg, bg = eta * beta, eta * gamma, beta * gamma
        # (dJ/dt) ω
        h0 = -a0 * ee + (-c1 * s2 * c3) * bb + (-a0) * gg + 2.0 * ((-s1 * c2 * c3) * eb + (-p1) * eg + (-t1) * bg)
        h1 = -a1 * ee + (-c1 * s2 * s3) * bb + (-a1) * gg + 2.0 * ((-s1 * c2 * s3) * eb + p0 * eg + t0 * bg)
        h2 = -a2 * ee + (-c1 * c2) * bb + 2.0 * ((s1 * s2) * eb)
        zm, xm = zeta / m, 2.0 * xi / m
        # w' = r̄ − b̄ + (ζ/M) (∂a/∂ψ) w4 with w4 = r4 − b4
        w4 = r[3, i] - f2
        w0 = r[0, i] + xm * jw0 + zm * (h0 + jf0) + zm * q0 * w4
        w1 = r[1, i] + xm * jw1 + zm * (h1 + jf1) + zm * q1 * w4
        w2 = r[2, i] + xm * jw2 + zm * (h2 + jf2)
        zeta_safe = _away_from_zero(zeta, c[8])
        cos_safe = _away_from_zero(c1, c[9])
        out[0, i], out[1, i], out[2, i] = x[3, i], x[4, i], x[5, i]
        out[3, i], out[4, i], out[5, i] = -zm * a0, -zm * a1, g - zm * a2
        out[6, i] = xi
        out[7, i] = -m * (a0 * w0 + a1 * w1 + a2 * w2)  # ū1
        out[8, i], out[9, i], out[10, i] = eta, beta, gamma
        out[11, i] = f0 - m * (p0 * w0 + p1 * w1 + p2 * w2) / zeta_safe  # f + u2/Ixx
        out[12, i] = f1 - m * (e0 * w0 + e1 * w1 + e2 * w2) / (zeta_safe * cos_safe)  # f + u3/Iyy
        out[13, i] = f2 + w4  # f + u4/Izz


@njit(cache=True)
def _rk4_block(states, commands, start, stop, dt, substeps, c, scratch):
    """RK4 of quadrotors start … stop−1 in place; scratch is (7, 14, BLOCK) [+ trig rows]."""
    n = stop - start
    x, r, k1, k2, k3, k4, tmp = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5], scratch[6]
    t = scratch[7]
    for j in range(14):
        for i in range(n):
            x[j, i] = states[start + i, j]
    for j in range(4):
        for i in range(n):
            r[j, i] = commands[start + i, j]
    h = dt / substeps
    for _ in range(substeps):
        _closed_loop_rhs(x, r, c, k1, t, n)
        for j in range(14):
            for i in range(n):
                tmp[j, i] = x[j, i] + 0.5 * h * k1[j, i]
        _closed_loop_rhs(tmp, r, c, k2, t, n)
        for j in range(14):
            for i in range(n):
                tmp[j, i] = x[j, i] + 0.5 * h * k2[j, i]
        _closed_loop_rhs(tmp, r, c, k3, t, n)
        for j in range(14):
            for i in range(n):
                tmp[j, i] = x[j, i] + h * k3[j, i]
        _closed_loop_rhs(tmp, r, c, k4, t, n)
        for j in range(14):
            for i in range(n):
                x[j, i] = x[j, i] + (h / 6.0) * (k1[j, i] + 2.0 * k2[j, i] + 2.0 * k3[j, i] + k4[j, i])
    for j in range(14):
        for i in range(n):
            states[start + i, j] = x[j, i]


@njit(cache=True)
def rk4_serial(states, commands, dt, substeps, c):
    """RK4 step of (n, 14) states in place with (n, 4) held commands, on one thread."""
    n = states.shape[0]
    scratch = np.empty((8, 14, min(n, BLOCK) if n > 0 else 1), dtype=states.dtype)
    for start in range(0, n, BLOCK):
        _rk4_block(states, commands, start, min(n, start + BLOCK), dt, substeps, c, scratch)


@njit(cache=True, parallel=True)
def rk4_parallel(states, commands, dt, substeps, c):
    """As :func:`rk4_serial`, with the blocks spread over all cores."""
    n = states.shape[0]
    blocks = (n + BLOCK - 1) // BLOCK
    for b in prange(blocks):
        scratch = np.empty((8, 14, BLOCK), dtype=states.dtype)
        _rk4_block(states, commands, b * BLOCK, min(n, (b + 1) * BLOCK), dt, substeps, c, scratch)


def step_kernel(states: np.ndarray, commands: np.ndarray, dt: float, params: QuadrotorParams, substeps: int = 1):
    """Compiled RK4 step of states (..., 14) with commands (..., 4); returns a new array.

    float64 by default; float32 input stays float32: half the memory and ~2e-7 relative drift
    per step, but only ~8 % faster, since the arithmetic is promoted to the float64 constants
    (an option, never the default).
    """
    dtype = np.float32 if states.dtype == np.float32 else np.float64
    batch = np.broadcast_shapes(states.shape[:-1], commands.shape[:-1])
    result = np.array(np.broadcast_to(states, batch + (14,)), dtype=dtype, order="C").reshape(-1, 14)
    flat_commands = np.ascontiguousarray(np.broadcast_to(commands, batch + (4,)), dtype=dtype).reshape(-1, 4)
    kernel = rk4_parallel if result.shape[0] >= PARALLEL_THRESHOLD else rk4_serial
    kernel(result, flat_commands, dtype(dt), int(substeps), constants(params, dtype))
    return result.reshape(batch + (14,))


def step_in_place(states: np.ndarray, commands: np.ndarray, dt: float, params: QuadrotorParams, substeps: int = 1):
    """Hot-path form: advance C-contiguous float64 states (n, 14) in place with (n, 4) commands."""
    kernel = rk4_parallel if states.shape[0] >= PARALLEL_THRESHOLD else rk4_serial
    kernel(states, commands, float(dt), int(substeps), constants(params, np.float64))
