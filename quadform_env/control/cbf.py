r"""Exponential control barrier functions of distances, and the snap safety filter (a QP).

After the inner loop every quadrotor is the integrator chain p'''' = r (position p [m], snap
r [m/s⁴], three axes; z points down, which plays no part here). A distance constraint
therefore has relative degree 4 in r, and this module builds the high-order (exponential)
barrier of Nguyen & Sreenath (2016, "Exponential control barrier functions for enforcing high
relative-degree safety-critical constraints") and Xiao & Belta (2019) for it, and the
per-follower safety filter of Wang, Ames & Egerstedt (2017, reciprocal split of a pair's
constraint):

- :func:`distance_barrier`: h = ‖Pe‖² − R² of a relative position e, its first three time
  derivatives and the affine form h'''' = g·r_rel + q (numpy, batched over leading axes);
- :func:`barrier_coefficients`: c0…c3 of Π_k (s + λ_k);
- :func:`barrier_row`: the constraint row g·r ≥ b of an obstacle or of one agent of a pair;
- :func:`solve_qp` (numpy entry) and :func:`filter_snap` (compiled, batched): the exact
  minimiser of ‖r − r0‖² under the rows and a snap box, with a status per follower
  (:data:`FREE`, :data:`FILTERED`, :data:`INFEASIBLE`).

The projection P = diag(axes) selects the axes of the distance: :data:`SPHERE` (1, 1, 1) for
a ball, :data:`CYLINDER` (1, 1, 0) for a vertical cylinder, infinite along z.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from quadform_env._numba import batched, njit
from quadform_env._validation import real_array

#: Status of one follower's filter: r0 satisfied every row and the box and was returned
#: unchanged.
FREE = 0
#: Some constraint was active: the QP's optimum was returned.
FILTERED = 1
#: No r in the box satisfies every row: the fallback of :func:`solve_qp` was returned.
INFEASIBLE = 2
#: Names of the status codes, for logs and infos.
STATUS_NAMES = {FREE: "free", FILTERED: "filtered", INFEASIBLE: "infeasible"}

#: Axes of the distance: a sphere (all three) and a vertical cylinder (x, y only).
SPHERE = (1.0, 1.0, 1.0)
CYLINDER = (1.0, 1.0, 0.0)

#: Relative tolerance of the QP (feasibility and multiplier signs), times 1 + the largest of
#: the snap bounds and |r0_i| [m/s⁴].
QP_TOLERANCE = 1e-9
#: A set of two active unit normals is skipped as rank-deficient when 1 − (n_a·n_b)² is below
#: this, a set of three when |det[n_a; n_b; n_c]| is (normals closer than ~1e-6 rad).
RANK_TOLERANCE = 1e-12
#: Followers per block of the batched kernel (one scratch allocation per block).
BLOCK = 64


class Barrier(NamedTuple):
    """A distance barrier and its derivatives along the chain (arrays of shape (...,), g (..., 3))."""

    h: np.ndarray  #: h = ‖Pe‖² − R² [m²]
    dh: np.ndarray  #: h' [m²/s]
    d2h: np.ndarray  #: h'' [m²/s²]
    d3h: np.ndarray  #: h''' [m²/s³]
    g: np.ndarray  #: g = 2Pe [m], h'''' = g·r_rel + q
    q: np.ndarray  #: q [m²/s⁴], the part of h'''' without r_rel


def _vectors(values: dict) -> list[np.ndarray]:
    """The (..., 3) arrays of ``values`` (name: value), finite and broadcast to one shape."""
    arrays = []
    for name, value in values.items():
        array = real_array(value, name)
        if array.ndim == 0 or array.shape[-1] != 3:
            raise ValueError(f"{name} must have shape (..., 3), got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{name} must be finite")
        arrays.append(array)
    try:
        return list(np.broadcast_arrays(*arrays))
    except ValueError:
        shapes = ", ".join(f"{name} {array.shape}" for name, array in zip(values, arrays, strict=True))
        raise ValueError(f"shapes do not broadcast: {shapes}") from None


def _axes(axes) -> np.ndarray:
    array = real_array(axes, "axes", allow_bool=True)
    if array.shape != (3,) or not np.all((array == 0.0) | (array == 1.0)) or not array.any():
        raise ValueError(f"axes must be three 0/1 flags, not all 0 (e.g. {SPHERE} or {CYLINDER}), got {axes!r}")
    return array


def _radius(radius) -> np.ndarray:
    array = real_array(radius, "radius")
    if not np.all(np.isfinite(array)) or not np.all(array > 0.0):
        raise ValueError(f"radius must be finite and > 0, got {radius!r}")
    return array


def distance_barrier(e, de, d2e, d3e, radius, axes=SPHERE) -> Barrier:
    r"""The barrier of a distance, its first three time derivatives and the affine form of the fourth.

    With the relative position e = p − c [m] and its derivatives ė [m/s], ë [m/s²],
    e''' [m/s³] (each of shape (..., 3), broadcast together), e'''' = r_rel [m/s⁴], the radius
    R [m] (broadcast to (...,)) and P = diag(``axes``) (idempotent, so Pe·Pr = Pe·r):

    .. math::

        h &= ‖Pe‖² − R²,\qquad h' = 2\,Pe·Pė,\qquad h'' = 2\,(‖Pė‖² + Pe·Pë),\\
        h''' &= 2\,(3\,Pė·Pë + Pe·Pe'''),\\
        h'''' &= 2\,(3\,‖Pë‖² + 4\,Pė·Pe''' + Pe·r_{rel}) = g·r_{rel} + q,
        \quad g = 2\,Pe,\ q = 2\,(3\,‖Pë‖² + 4\,Pė·Pe''').

    Returns:
        :class:`Barrier` (h, h', h'', h''' and q of shape (...,), g of shape (..., 3)).

    Raises:
        ValueError: an argument of the wrong shape, not finite, a radius ≤ 0 or bad ``axes``;
            the message names it.
    """
    e, de, d2e, d3e = _vectors({"e": e, "de": de, "d2e": d2e, "d3e": d3e})
    projection = _axes(axes)
    radius = _radius(radius)
    pe, pde, pd2e, pd3e = (projection * x for x in (e, de, d2e, d3e))

    def dot(x, y):
        return (x * y).sum(axis=-1)

    h = dot(pe, pe) - radius**2
    dh = 2.0 * dot(pe, pde)
    d2h = 2.0 * (dot(pde, pde) + dot(pe, pd2e))
    d3h = 2.0 * (3.0 * dot(pde, pd2e) + dot(pe, pd3e))
    q = 2.0 * (3.0 * dot(pd2e, pd2e) + 4.0 * dot(pde, pd3e))
    h, dh, d2h, d3h, q = np.broadcast_arrays(h, dh, d2h, d3h, q)
    return Barrier(h, dh, d2h, d3h, 2.0 * pe, q)


def barrier_coefficients(rates) -> tuple[float, float, float, float]:
    r"""The coefficients (c0, c1, c2, c3) of the exponential barrier with poles −λ_k.

    .. math::

        s⁴ + c_3 s³ + c_2 s² + c_1 s + c_0 = \prod_{k=1}^{4} (s + λ_k),

    so c3 = Σλ_k, c2 = Σ_{k<l} λ_kλ_l, c1 = Σ_{k<l<m} λ_kλ_lλ_m, c0 = Πλ_k.

    Args:
        rates: λ1…λ4 [1/s], four finite numbers > 0.

    Raises:
        ValueError: ``rates`` is not four finite numbers > 0.
    """
    array = real_array(rates, "rates")
    if array.shape != (4,) or not np.all(np.isfinite(array)) or not np.all(array > 0.0):
        raise ValueError(f"rates must be four finite numbers > 0 (λ1…λ4 in 1/s), got {rates!r}")
    coefficients = np.array([1.0])  # highest power first
    for rate in array:
        coefficients = np.convolve(coefficients, [1.0, rate])
    return tuple(float(c) for c in coefficients[:0:-1])


def barrier_row(e, de, d2e, d3e, radius, rates, axes=SPHERE, share=1.0) -> tuple[np.ndarray, np.ndarray]:
    r"""The exponential-barrier constraint on one agent's snap, as the row g·r ≥ b.

    With ψ_0 = h and ψ_k = ψ'_{k−1} + λ_k ψ_{k−1} (:func:`distance_barrier`,
    :func:`barrier_coefficients`), the condition ψ'_3 + λ_4 ψ_3 ≥ 0 reads

    .. math::

        h'''' + c_3 h''' + c_2 h'' + c_1 h' + c_0 h ≥ 0
        \iff g·r_{rel} ≥ −X,\qquad X = q + c_3 h''' + c_2 h'' + c_1 h' + c_0 h,

    and the agent enforces g·r ≥ b = −share·X [m³/s⁴] (g [m], shape (..., 3); b shape (...,)):

    - **obstacle** moving at a constant velocity v_o (centre c(t)): e = p − c, ė = v − v_o,
      ë = a, e''' = j, r_rel = r; ``share`` = 1;
    - **pair** (i, j), R the least separation: agent i passes e = p_i − p_j, ė = v_i − v_j, …,
      agent j the negated quantities (so its g is −g and its X the same), each with
      ``share`` = 1/2 (or σ and 1 − σ): the two rows sum to g·(r_i − r_j) ≥ −X
      (Wang, Ames & Egerstedt 2017, reciprocal split).

    **What is guaranteed.** In continuous time, if ψ_0(0), …, ψ_3(0) ≥ 0 (for instance hovering
    outside a static obstacle, v = a = j = 0 and h > 0, where ψ_k = λ_1⋯λ_k h) and the
    constraint holds at every instant, then ψ_3 ≥ ψ_3(0) e^{−λ_4 t} ≥ 0 and down the chain
    every ψ_k stays ≥ 0: the intersection of the sets ψ_k ≥ 0 is forward invariant, so
    h ≥ 0. (ψ_1…ψ_3 depend on the order of the rates, the constraint does not: any order
    whose ψ_k start ≥ 0 gives the guarantee.) For a pair this holds only when both agents
    enforce their share. Nothing is guaranteed at an instant where the QP is infeasible under
    the snap bounds (:data:`INFEASIBLE`), nor later unless every ψ_k is again ≥ 0. A snap held over a control period dt
    (zero-order hold) satisfies the constraint at the sampling instants only and between them
    up to the sampling error, which shrinks with dt: in practice the radius carries a margin.

    Args:
        e, de, d2e, d3e: the relative position [m] and its derivatives [m/s, m/s², m/s³], (..., 3).
        radius: R [m], > 0.
        rates: λ1…λ4 [1/s], > 0.
        axes: the flags of P (:data:`SPHERE` or :data:`CYLINDER`).
        share: the agent's part of the pair's constraint, in [0, 1] (1 for an obstacle).

    Returns:
        (g, b): g (..., 3) [m] and b (...,) [m³/s⁴].

    Raises:
        ValueError: a bad argument (named in the message).
    """
    c0, c1, c2, c3 = barrier_coefficients(rates)
    share_value = float(real_array(share, "share")) if np.ndim(share) == 0 else None
    if share_value is None or not 0.0 <= share_value <= 1.0:
        raise ValueError(f"share must be a number in [0, 1], got {share!r}")
    barrier = distance_barrier(e, de, d2e, d3e, radius, axes)
    rest = barrier.q + c3 * barrier.d3h + c2 * barrier.d2h + c1 * barrier.dh + c0 * barrier.h
    return barrier.g, -share_value * rest


# --------------------------------------------------------------------------- the QP


@njit(cache=True)
def _satisfied(r0, r1, r2, scratch, count, tol):
    """Whether (r0, r1, r2) satisfies every unit row n·r ≥ β of ``scratch`` within ``tol``."""
    for k in range(count):
        if scratch[k, 0] * r0 + scratch[k, 1] * r1 + scratch[k, 2] * r2 - scratch[k, 3] < -tol:
            return False
    return True


@njit(cache=True)
def solve_one(r0, G, b, mask, bound, scratch, out):
    r"""The QP of one follower into ``out`` (3,); returns its status (see :func:`solve_qp`).

    ``r0`` (3,), ``G`` (m, 3), ``b`` (m,), ``mask`` (m,) bool, ``bound`` (3,); ``scratch``
    (m + 6, 5) float64 holds the unit rows (n, β) and their violations d = β − n·r0.
    """
    m = G.shape[0]
    scale = 1.0
    for i in range(3):
        scale = max(scale, 1.0 + bound[i], 1.0 + abs(r0[i]))
    tol = QP_TOLERANCE * scale
    count = 0
    impossible = False  # a masked row G_k = 0 with b_k > 0
    for k in range(m):
        if not mask[k]:
            continue
        norm = np.sqrt(G[k, 0] ** 2 + G[k, 1] ** 2 + G[k, 2] ** 2)
        if not norm > 0.0:
            if b[k] > tol:
                impossible = True
            continue
        for i in range(3):
            scratch[count, i] = G[k, i] / norm
        scratch[count, 3] = b[k] / norm
        count += 1
    rows = count
    for i in range(3):  # box faces r_i ≥ −bound_i and −r_i ≥ −bound_i
        for sign in (1.0, -1.0):
            scratch[count, 0] = 0.0
            scratch[count, 1] = 0.0
            scratch[count, 2] = 0.0
            scratch[count, i] = sign
            scratch[count, 3] = -bound[i]
            count += 1
    free = True
    for k in range(count):
        d = scratch[k, 3] - (scratch[k, 0] * r0[0] + scratch[k, 1] * r0[1] + scratch[k, 2] * r0[2])
        scratch[k, 4] = d
        if d > tol:
            free = False
    if not impossible:
        if free:
            for i in range(3):
                out[i] = r0[i]
            return FREE
        # one active row: r = r0 + d_a n_a (λ_a = d_a)
        for a in range(count):
            da = scratch[a, 4]
            if da <= 0.0:
                continue
            x0 = r0[0] + da * scratch[a, 0]
            x1 = r0[1] + da * scratch[a, 1]
            x2 = r0[2] + da * scratch[a, 2]
            if _satisfied(x0, x1, x2, scratch, count, tol):
                out[0], out[1], out[2] = x0, x1, x2
                return FILTERED
        # two active rows: [[1, c], [c, 1]] λ = d
        for a in range(count):
            for c in range(a + 1, count):
                cos = scratch[a, 0] * scratch[c, 0] + scratch[a, 1] * scratch[c, 1] + scratch[a, 2] * scratch[c, 2]
                det = 1.0 - cos * cos
                if det < RANK_TOLERANCE:
                    continue
                da, dc = scratch[a, 4], scratch[c, 4]
                la = (da - cos * dc) / det
                lc = (dc - cos * da) / det
                if la < -tol or lc < -tol:
                    continue
                x0 = r0[0] + la * scratch[a, 0] + lc * scratch[c, 0]
                x1 = r0[1] + la * scratch[a, 1] + lc * scratch[c, 1]
                x2 = r0[2] + la * scratch[a, 2] + lc * scratch[c, 2]
                if _satisfied(x0, x1, x2, scratch, count, tol):
                    out[0], out[1], out[2] = x0, x1, x2
                    return FILTERED
        # three active rows: r − r0 = N⁻¹ d, λ = N⁻ᵀ (r − r0), with N⁻¹ = [X_a X_c X_e] / det
        for a in range(count):
            for c in range(a + 1, count):
                # X_e = n_a × n_c (shared by every third row e)
                ye0 = scratch[a, 1] * scratch[c, 2] - scratch[a, 2] * scratch[c, 1]
                ye1 = scratch[a, 2] * scratch[c, 0] - scratch[a, 0] * scratch[c, 2]
                ye2 = scratch[a, 0] * scratch[c, 1] - scratch[a, 1] * scratch[c, 0]
                for e in range(c + 1, count):
                    det = scratch[e, 0] * ye0 + scratch[e, 1] * ye1 + scratch[e, 2] * ye2
                    if abs(det) < RANK_TOLERANCE:
                        continue
                    ya0 = scratch[c, 1] * scratch[e, 2] - scratch[c, 2] * scratch[e, 1]  # X_a = n_c × n_e
                    ya1 = scratch[c, 2] * scratch[e, 0] - scratch[c, 0] * scratch[e, 2]
                    ya2 = scratch[c, 0] * scratch[e, 1] - scratch[c, 1] * scratch[e, 0]
                    yc0 = scratch[e, 1] * scratch[a, 2] - scratch[e, 2] * scratch[a, 1]  # X_c = n_e × n_a
                    yc1 = scratch[e, 2] * scratch[a, 0] - scratch[e, 0] * scratch[a, 2]
                    yc2 = scratch[e, 0] * scratch[a, 1] - scratch[e, 1] * scratch[a, 0]
                    da, dc, de = scratch[a, 4] / det, scratch[c, 4] / det, scratch[e, 4] / det
                    s0 = da * ya0 + dc * yc0 + de * ye0
                    s1 = da * ya1 + dc * yc1 + de * ye1
                    s2 = da * ya2 + dc * yc2 + de * ye2
                    if (ya0 * s0 + ya1 * s1 + ya2 * s2) / det < -tol:
                        continue
                    if (yc0 * s0 + yc1 * s1 + yc2 * s2) / det < -tol:
                        continue
                    if (ye0 * s0 + ye1 * s1 + ye2 * s2) / det < -tol:
                        continue
                    x0, x1, x2 = r0[0] + s0, r0[1] + s1, r0[2] + s2
                    if _satisfied(x0, x1, x2, scratch, count, tol):
                        out[0], out[1], out[2] = x0, x1, x2
                        return FILTERED
    # infeasible: the box vertex that best serves the most violated row at clip(r0)
    for i in range(3):
        out[i] = min(max(r0[i], -bound[i]), bound[i])
    worst, chosen = 0.0, -1
    for k in range(rows):
        d = scratch[k, 3] - (scratch[k, 0] * out[0] + scratch[k, 1] * out[1] + scratch[k, 2] * out[2])
        if d > worst:
            worst, chosen = d, k
    if chosen >= 0:
        for i in range(3):
            if scratch[chosen, i] > 0.0:
                out[i] = bound[i]
            elif scratch[chosen, i] < 0.0:
                out[i] = -bound[i]
    return INFEASIBLE


def _filter_snap(loop, parallel):
    @njit(cache=True, parallel=parallel)
    def filter_snap(r0, G, b, mask, bound, out, status):
        """The QP of K followers: ``r0`` (K, 3), ``G`` (K, m, 3), ``b`` (K, m), ``mask`` (K, m)
        bool, ``bound`` (3,) into ``out`` (K, 3) and ``status`` (K,) int64 (see :func:`solve_qp`)."""
        n, m = G.shape[0], G.shape[1]
        for block in loop((n + BLOCK - 1) // BLOCK):
            start, stop = block * BLOCK, min(n, (block + 1) * BLOCK)
            scratch = np.empty((m + 6, 5))
            for k in range(start, stop):
                status[k] = solve_one(r0[k], G[k], b[k], mask[k], bound, scratch, out[k])

    return filter_snap


#: The batched filter, serial and threaded (see :mod:`quadform_env._numba`). :func:`solve_qp`
#: runs the serial one at every batch size: one follower's QP takes microseconds, and on a
#: 2-core machine 1536 followers with 6 rows each took 3.9 ms serial against 8.0 ms threaded
#: (medians of 20 calls, the threaded one no faster than 8 ms even when every r0 was free).
filter_snap_variants = batched(_filter_snap)
#: The batched filter, serial: ``filter_snap(r0, G, b, mask, bound, out, status)`` with
#: ``r0`` (K, 3), ``G`` (K, m, 3), ``b`` (K, m), ``mask`` (K, m) bool, ``bound`` (3,),
#: ``out`` (K, 3) float64 and ``status`` (K,) int64 written in place (see :func:`solve_qp`).
filter_snap = filter_snap_variants.serial


def solve_qp(r0, G, b, mask, bound):
    r"""The snap nearest a nominal one under barrier rows and a box, exactly, for one follower or a batch.

    .. math::

        r^* = \arg\min_{r ∈ ℝ³} ‖r − r_0‖²\quad\text{s.t.}\quad G_k·r ≥ b_k\ (k: \text{mask}_k),
        \qquad |r_i| ≤ \bar r_i\ (i = 1, 2, 3).

    **Solver.** The rows are normalised (n_k = G_k/‖G_k‖, β_k = b_k/‖G_k‖) and joined by the
    six box faces. If r0 satisfies them all it is returned (:data:`FREE`). Otherwise every set
    A of 1, 2, then 3 of them with linearly independent normals is tried: r = r0 + Σ_{a∈A} λ_a n_a
    with (N Nᵀ) λ = β_A − N r0; the first r with λ ≥ −tol that satisfies every row within tol
    is returned (:data:`FILTERED`). The objective is strictly convex, so its KKT point is
    unique, and in ℝ³ at most three independent active normals represent its multipliers
    (Carathéodory): the first accepted set is the optimum, exact up to rounding
    (tol = :data:`QP_TOLERANCE` · (1 + max(max_i r̄_i, max_i |r0_i|)); sets closer to
    rank-deficient than :data:`RANK_TOLERANCE` are skipped). At most 1 + n + n(n−1)/2 +
    n(n−1)(n−2)/6 candidates for n = m + 6 constraints.

    **Fallback** (:data:`INFEASIBLE`: no set passes, or a masked row with G_k = 0 and b_k > 0).
    With x = clip(r0, −r̄, r̄), take the row with the largest normalised violation
    (b_k − G_k·x)/‖G_k‖ at x (rows with G_k = 0 left out; the first row on a tie) and return
    the box vertex that maximises that row: r_i = r̄_i·sign(G_k,i), and r_i = x_i where
    G_k,i = 0. When no row with G_k ≠ 0 is violated at x, x itself is returned.

    Args:
        r0: the nominal snap [m/s⁴], (3,) or (K, 3).
        G: the rows [m], (m, 3) or (K, m, 3) (for instance from :func:`barrier_row`).
        b: their bounds, (m,) or (K, m).
        mask: which rows apply, bool, (m,) or (K, m); ``None``: all. Rows left out may hold
            any value (also nan).
        bound: the snap box r̄ [m/s⁴], finite and > 0, a number or (3,).

    Returns:
        (r, status): r like ``r0``; status an int (one follower) or an int64 array (K,).

    Raises:
        ValueError: an argument of the wrong shape or kind, rows not finite, bounds not > 0;
            the message names the argument.
    """
    r0 = real_array(r0, "r0")
    single = r0.ndim == 1
    if r0.ndim not in (1, 2) or r0.shape[-1] != 3:
        raise ValueError(f"r0 must have shape (3,) or (K, 3), got {r0.shape}")
    if not np.all(np.isfinite(r0)):
        raise ValueError("r0 must be finite")
    r0 = np.ascontiguousarray(r0.reshape(-1, 3))
    batch = r0.shape[0]
    G = real_array(G, "G")
    if G.ndim != (2 if single else 3) or G.shape[-1] != 3 or (not single and G.shape[0] != batch):
        expected = "(m, 3) for r0 of shape (3,)" if single else f"({batch}, m, 3) for r0 of shape ({batch}, 3)"
        raise ValueError(f"G must have shape {expected}, got {G.shape}")
    row_shape = G.shape[:-1]  # (m,) or (K, m)
    rows = G.shape[-2]
    G = G.reshape(batch, rows, 3)
    b = real_array(b, "b")
    if b.shape != row_shape:
        raise ValueError(f"b must have shape {row_shape} (one bound per row of G), got {b.shape}")
    b = b.reshape(batch, rows)
    if mask is None:
        mask = np.ones((batch, rows), dtype=bool)
    else:
        mask = np.asarray(mask)
        if mask.dtype != bool or mask.shape != row_shape:
            raise ValueError(f"mask must be None or a bool array of shape {row_shape}, got {mask.dtype} {mask.shape}")
        mask = mask.reshape(batch, rows)
    if not (np.all(np.isfinite(G[mask])) and np.all(np.isfinite(b[mask]))):
        raise ValueError("G and b must be finite in every row the mask keeps")
    bound = real_array(bound, "bound")
    if bound.ndim == 0:
        bound = np.full(3, float(bound))
    if bound.shape != (3,) or not np.all(np.isfinite(bound)) or not np.all(bound > 0.0):
        raise ValueError(f"bound must be a number or three finite numbers > 0, got {bound!r}")
    G = np.ascontiguousarray(np.where(mask[..., None], G, 0.0))
    b = np.ascontiguousarray(np.where(mask, b, 0.0))
    mask = np.ascontiguousarray(mask)
    out = np.empty((batch, 3))
    status = np.empty(batch, dtype=np.int64)
    filter_snap(r0, G, b, mask, np.ascontiguousarray(bound), out, status)
    if single:
        return out[0], int(status[0])
    return out, status


def reference_qp(r0, G, b, bound, tolerance: float = 1e-11):
    r"""The QP of :func:`solve_qp` for one follower (all rows kept) by Clarabel, an interior-point
    conic solver: ``(status, r)`` with Clarabel's ``SolverStatus`` (``Solved``,
    ``PrimalInfeasible``, …). The reference the compiled solver is tested and timed against
    (``quadform bench --sections safety``):

    .. math::

        \min_r\ r^T r − 2 r_0^T r\quad\text{s.t.}\quad
        \begin{bmatrix} −G \\ I \\ −I \end{bmatrix} r + s =
        \begin{bmatrix} −b \\ \bar r \\ \bar r \end{bmatrix},\ s ≥ 0.
    """
    import clarabel
    from scipy import sparse

    r0, G, b = (np.asarray(x, dtype=np.float64) for x in (r0, G, b))
    bound = np.broadcast_to(np.asarray(bound, dtype=np.float64), (3,))
    m = G.shape[0]
    A = np.vstack([-G, np.eye(3), -np.eye(3)])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = tolerance
    settings.tol_feas = settings.tol_infeas_abs = settings.tol_infeas_rel = tolerance
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix(2.0 * np.eye(3)),
        -2.0 * r0,
        sparse.csc_matrix(A),
        np.concatenate([-b, bound, bound]),
        [clarabel.NonnegativeConeT(m + 6)],
        settings,
    )
    solution = solver.solve()
    return solution.status, np.array(solution.x)


__all__ = [
    "BLOCK",
    "CYLINDER",
    "FILTERED",
    "FREE",
    "INFEASIBLE",
    "QP_TOLERANCE",
    "RANK_TOLERANCE",
    "SPHERE",
    "STATUS_NAMES",
    "Barrier",
    "barrier_coefficients",
    "barrier_row",
    "distance_barrier",
    "filter_snap",
    "filter_snap_variants",
    "reference_qp",
    "solve_one",
    "solve_qp",
]
