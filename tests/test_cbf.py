"""The exponential barrier of a distance and the snap safety filter (quadform_env.control.cbf).

Math: the barrier's derivatives match finite differences along polynomial trajectories, the
coefficients are those of Π(s + λ_k). Solver: the QP agrees with Clarabel, infeasibility
included. Behaviour: the filtered integrator chain never enters a sphere that the nominal law
drives it through, and a pair that each enforces its half never collides.
"""

import numpy as np
import pytest

from quadform_env.control import cbf

RATES = (2.0, 2.0, 2.0, 2.0)


# --------------------------------------------------------------------------- barrier


def _polynomial_trajectory(rng, degree=6):
    """p(t) per axis and its first four derivatives, as callables of t (scalar)."""
    coefficients = rng.normal(size=(3, degree + 1))
    polys = [np.polynomial.Polynomial(c) for c in coefficients]

    def derivative(order):
        return lambda t: np.array([p.deriv(order)(t) if order else p(t) for p in polys])

    return [derivative(k) for k in range(5)]


@pytest.mark.parametrize("axes", [cbf.SPHERE, cbf.CYLINDER])
@pytest.mark.parametrize("moving", [False, True])
def test_barrier_derivatives_match_finite_differences(rng, axes, moving):
    p = _polynomial_trajectory(rng)
    centre = rng.normal(size=3)
    v_o = rng.normal(size=3) if moving else np.zeros(3)
    radius = 0.7

    def barrier(t):
        e = p[0](t) - (centre + v_o * t)
        return cbf.distance_barrier(e, p[1](t) - v_o, p[2](t), p[3](t), radius, axes)

    step = 1e-5
    for t in rng.uniform(0.0, 1.0, 5):
        now, ahead, behind = barrier(t), barrier(t + step), barrier(t - step)
        fd = [(getattr(ahead, name) - getattr(behind, name)) / (2.0 * step) for name in ("h", "dh", "d2h", "d3h")]
        formulas = (now.dh, now.d2h, now.d3h, now.g @ p[4](t) + now.q)  # the fourth: h'''' = g·r + q
        for name, value, reference in zip(("dh", "d2h", "d3h", "d4h"), formulas, fd, strict=True):
            scale = 1.0 + abs(reference)
            assert abs(value - reference) <= 1e-6 * scale, (name, t, value, reference)
        projected = np.asarray(axes) * (p[0](t) - centre - v_o * t)
        assert now.h == pytest.approx(projected @ projected - radius**2, rel=1e-12)
        np.testing.assert_allclose(now.g, 2.0 * projected, rtol=1e-12)


def test_cylinder_ignores_the_vertical_axis_and_batches(rng):
    e, de, d2e, d3e = rng.normal(size=(4, 7, 3))
    lifted = [x + np.array([0.0, 0.0, 1.0]) * rng.normal(size=(7, 1)) for x in (e, de, d2e, d3e)]
    flat = cbf.distance_barrier(e, de, d2e, d3e, 0.5, cbf.CYLINDER)
    high = cbf.distance_barrier(*lifted, 0.5, cbf.CYLINDER)
    for a, b in zip(flat, high, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    assert flat.h.shape == (7,) and flat.g.shape == (7, 3) and np.all(flat.g[:, 2] == 0.0)
    one = cbf.distance_barrier(e[3], de[3], d2e[3], d3e[3], 0.5, cbf.CYLINDER)
    assert one.d3h == pytest.approx(flat.d3h[3], rel=1e-12)
    sphere = cbf.distance_barrier(e, de, d2e, d3e, 0.5)
    assert not np.allclose(sphere.h, flat.h)


def test_coefficients_have_the_rates_as_poles(rng):
    for _ in range(20):
        rates = rng.uniform(0.5, 6.0, 4)
        c0, c1, c2, c3 = cbf.barrier_coefficients(rates)
        roots = np.sort(np.roots([1.0, c3, c2, c1, c0]).real)
        np.testing.assert_allclose(roots, np.sort(-rates), rtol=1e-6)
        s = rng.normal()
        assert s**4 + c3 * s**3 + c2 * s**2 + c1 * s + c0 == pytest.approx(np.prod(s + rates), rel=1e-12)
    assert cbf.barrier_coefficients(RATES) == (16.0, 32.0, 24.0, 8.0)


def test_row_is_the_exponential_condition_and_pairs_split_it(rng):
    e, de, d2e, d3e = rng.normal(size=(4, 3))
    rates = rng.uniform(0.5, 3.0, 4)
    c0, c1, c2, c3 = cbf.barrier_coefficients(rates)
    bar = cbf.distance_barrier(e, de, d2e, d3e, 0.3)
    g, b = cbf.barrier_row(e, de, d2e, d3e, 0.3, rates)
    np.testing.assert_allclose(g, bar.g)
    # g·r ≥ b  ⇔  h'''' + c3 h''' + c2 h'' + c1 h' + c0 h ≥ 0, on both sides of the boundary
    for r in rng.normal(scale=20.0, size=(50, 3)):
        condition = (bar.g @ r + bar.q) + c3 * bar.d3h + c2 * bar.d2h + c1 * bar.dh + c0 * bar.h
        assert g @ r - b == pytest.approx(condition, rel=1e-12, abs=1e-9)
    # the pair: agent j's row from the negated relative state; the halves sum to the whole
    g_i, b_i = cbf.barrier_row(e, de, d2e, d3e, 0.3, rates, share=0.5)
    g_j, b_j = cbf.barrier_row(-e, -de, -d2e, -d3e, 0.3, rates, share=0.5)
    np.testing.assert_allclose(g_j, -g_i)
    assert b_i + b_j == pytest.approx(b, rel=1e-12)
    r_i, r_j = rng.normal(size=(2, 3))
    assert (g_i @ r_i - b_i) + (g_j @ r_j - b_j) == pytest.approx(g @ (r_i - r_j) - b, rel=1e-10, abs=1e-10)


# --------------------------------------------------------------------------- the QP


def _clarabel_solve(clarabel, sparse, r0, G, b, bound):
    """min ‖r − r0‖² s.t. G r ≥ b, |r| ≤ bound, by Clarabel: (status, r)."""
    return cbf.reference_qp(r0, G, b, bound)


def _random_instance(rng, rows):
    bound = rng.uniform(0.5, 3.0, 3)
    r0 = rng.normal(scale=1.5, size=3)
    G = rng.normal(size=(rows, 3)) * rng.uniform(0.1, 10.0, (rows, 1))
    z = rng.uniform(-1.0, 1.0, 3) * bound
    b = G @ z + rng.uniform(-1.5, 0.8, rows) * np.linalg.norm(G, axis=1)
    return r0, G, b, bound


def _fallback(r0, G, b, bound):
    """The documented fallback, written independently."""
    x = np.clip(r0, -bound, bound)
    norms = np.linalg.norm(G, axis=1)
    violation = np.where(norms > 0, (b - G @ x) / np.where(norms > 0, norms, 1.0), -np.inf)
    k = int(np.argmax(violation))
    if violation[k] <= 0:
        return x
    return np.where(G[k] != 0, bound * np.sign(G[k]), x)


def test_qp_agrees_with_clarabel(rng):
    clarabel = pytest.importorskip("clarabel")
    sparse = pytest.importorskip("scipy.sparse")
    counts = {status: 0 for status in (cbf.FREE, cbf.FILTERED, cbf.INFEASIBLE)}
    for _ in range(400):
        r0, G, b, bound = _random_instance(rng, int(rng.integers(1, 9)))
        r, status = cbf.solve_qp(r0, G, b, None, bound)
        counts[status] += 1
        reference_status, reference = _clarabel_solve(clarabel, sparse, r0, G, b, bound)
        if reference_status == clarabel.SolverStatus.Solved:
            assert status != cbf.INFEASIBLE
            np.testing.assert_allclose(r, reference, atol=1e-6)
            assert np.sum((r - r0) ** 2) == pytest.approx(np.sum((reference - r0) ** 2), rel=1e-6, abs=1e-6)
            assert np.all(G @ r >= b - 1e-9 * np.linalg.norm(G, axis=1)) and np.all(np.abs(r) <= bound + 1e-12)
            if status == cbf.FREE:
                assert np.array_equal(r, r0)
        else:
            assert reference_status == clarabel.SolverStatus.PrimalInfeasible
            assert status == cbf.INFEASIBLE
            np.testing.assert_array_equal(r, _fallback(r0, G, b, bound))
    assert counts[cbf.FILTERED] >= 150 and counts[cbf.FREE] >= 10 and counts[cbf.INFEASIBLE] >= 10, counts


def test_opposite_rows_are_infeasible(rng):
    clarabel = pytest.importorskip("clarabel")
    sparse = pytest.importorskip("scipy.sparse")
    for _ in range(30):
        n = rng.normal(size=3)
        gap = rng.uniform(0.01, 1.0)
        G = np.vstack([n, -n, rng.normal(size=(int(rng.integers(0, 4)), 3))])
        b = np.concatenate([[gap], [0.0], rng.uniform(-5.0, 0.0, G.shape[0] - 2)])  # n·r ≥ gap and n·r ≤ 0
        r0, bound = rng.normal(size=3), rng.uniform(0.5, 2.0, 3)
        r, status = cbf.solve_qp(r0, G, b, None, bound)
        assert status == cbf.INFEASIBLE
        assert _clarabel_solve(clarabel, sparse, r0, G, b, bound)[0] == clarabel.SolverStatus.PrimalInfeasible
        np.testing.assert_array_equal(r, _fallback(r0, G, b, bound))
    # a row that no point of the box meets; its vertex is the fallback
    G, b, bound = np.array([[1.0, -2.0, 0.0]]), np.array([10.0]), np.array([1.0, 2.0, 3.0])
    r, status = cbf.solve_qp([0.5, 0.5, 0.5], G, b, None, bound)
    assert status == cbf.INFEASIBLE and np.array_equal(r, [1.0, -2.0, 0.5])
    # a zero row with b > 0 can never hold; with b ≤ 0 it always does
    r, status = cbf.solve_qp([9.0, 0.0, 0.0], np.zeros((1, 3)), [1.0], None, 2.0)
    assert status == cbf.INFEASIBLE and np.array_equal(r, [2.0, 0.0, 0.0])
    r, status = cbf.solve_qp([9.0, 0.0, 0.0], np.zeros((1, 3)), [-1.0], None, 2.0)
    assert status == cbf.FILTERED and np.array_equal(r, [2.0, 0.0, 0.0])


def test_batch_mask_and_compiled_entry_agree_with_single_solves(rng):
    K, m = 300, 8
    r0, G, b, mask = np.empty((K, 3)), np.full((K, m, 3), np.nan), np.full((K, m), np.nan), np.zeros((K, m), bool)
    bound = np.array([1.0, 2.0, 1.5])
    singles = []
    for k in range(K):
        rows = int(rng.integers(0, m + 1))
        r0[k], G_k, b_k, _ = _random_instance(rng, rows)
        keep = rng.permutation(m)[:rows]
        G[k, keep], b[k, keep], mask[k, keep] = G_k, b_k, True
        singles.append(cbf.solve_qp(r0[k], G_k, b_k, None, bound))
    r, status = cbf.solve_qp(r0, G, b, mask, bound)
    np.testing.assert_allclose(r, np.array([s[0] for s in singles]), rtol=1e-12, atol=1e-12)  # rows in another order
    np.testing.assert_array_equal(status, [s[1] for s in singles])
    assert status.dtype == np.int64 and len(set(status.tolist())) == 3
    out, codes = np.empty((K, 3)), np.empty(K, dtype=np.int64)
    cbf.filter_snap(r0, np.nan_to_num(G) * mask[..., None], np.nan_to_num(b) * mask, mask, bound, out, codes)
    np.testing.assert_array_equal(out, r)
    np.testing.assert_array_equal(codes, status)
    threaded, threaded_codes = np.empty((K, 3)), np.empty(K, dtype=np.int64)
    cbf.filter_snap_variants.parallel(
        r0, np.nan_to_num(G) * mask[..., None], np.nan_to_num(b) * mask, mask, bound, threaded, threaded_codes
    )
    np.testing.assert_array_equal(threaded, r)
    np.testing.assert_array_equal(threaded_codes, status)


# --------------------------------------------------------------------------- behaviour


def _rows(x, centre, radius, coefficients, share=1.0):
    """barrier_row for (n, 4, 3) chain states x = (p, v, a, j), in plain numpy (the loop's fast path)."""
    c0, c1, c2, c3 = coefficients
    e, de, d2e, d3e = x[:, 0] - centre, x[:, 1], x[:, 2], x[:, 3]

    def dot(u, w):
        return np.sum(u * w, axis=-1)

    h = dot(e, e) - radius**2
    dh = 2 * dot(e, de)
    d2h = 2 * (dot(de, de) + dot(e, d2e))
    d3h = 2 * (3 * dot(de, d2e) + dot(e, d3e))
    q = 2 * (3 * dot(d2e, d2e) + 4 * dot(de, d3e))
    return 2 * e, -share * (q + c3 * d3h + c2 * d2h + c1 * dh + c0 * h)


def _step(x, r, dt):
    """The chain p'''' = r under a zero-order hold over dt, exactly; x (n, 4, 3)."""
    p, v, a, j = x[:, 0], x[:, 1], x[:, 2], x[:, 3]
    return np.stack(
        [
            p + v * dt + a * dt**2 / 2 + j * dt**3 / 6 + r * dt**4 / 24,
            v + a * dt + j * dt**2 / 2 + r * dt**3 / 6,
            a + j * dt + r * dt**2 / 2,
            j + r * dt,
        ],
        axis=1,
    )


def _fly(start, target, bound, rates=RATES, filtered=True, duration=20.0, dt=1e-3, pair=False):
    """Agents driven by a PD-like law (poles at −1) to ``target``, optionally through the filter:
    an obstacle sphere of radius 1 at the origin, or (``pair``) each other at distance ≥ 1.
    Returns the smallest h over the run and the count of each status."""
    n = len(start)
    x = np.zeros((n, 4, 3))
    x[:, 0] = start
    gains = np.array([1.0, 4.0, 6.0, 4.0])
    coefficients = cbf.barrier_coefficients(rates)
    out, status = np.empty((n, 3)), np.empty(n, dtype=np.int64)
    mask, bounds = np.ones((n, 1), bool), np.full(3, bound)
    smallest, counts = np.inf, np.zeros(3, dtype=int)
    for step in range(round(duration / dt)):
        error = x.copy()
        error[:, 0] -= target
        r0 = np.clip(-np.einsum("k,nki->ni", gains, error), -bound, bound)
        if pair:
            other = x[::-1, 0]
            relative = x.copy()
            relative[:, 0] -= other
            relative[:, 1:] -= x[::-1, 1:]
            g, b = _rows(relative, 0.0, 1.0, coefficients, share=0.5)
            h = np.sum((x[0, 0] - x[1, 0]) ** 2) - 1.0
        else:
            g, b = _rows(x, 0.0, 1.0, coefficients)
            h = np.min(np.sum(x[:, 0] ** 2, axis=-1)) - 1.0
        if step % 2000 == 0:  # the fast path is the module's row
            e = relative if pair else x
            g_ref, b_ref = cbf.barrier_row(e[:, 0], e[:, 1], e[:, 2], e[:, 3], 1.0, rates, share=0.5 if pair else 1.0)
            np.testing.assert_allclose(g, g_ref, rtol=1e-12)
            np.testing.assert_allclose(b, b_ref, rtol=1e-12, atol=1e-12)
        smallest = min(smallest, h)
        if filtered:
            cbf.filter_snap(r0, g[:, None, :], b[:, None], mask, bounds, out, status)
            counts += np.bincount(status, minlength=3)
            r = out
        else:
            r = r0
        x = _step(x, r, dt)
    return smallest, counts


def test_filter_keeps_the_chain_outside_a_sphere():
    start, target = np.array([[-5.0, 0.0, 0.0]]), np.array([[5.0, 0.05, 0.0]])
    unfiltered, _ = _fly(start, target, bound=50.0, filtered=False, duration=8.0)
    assert unfiltered < -0.5  # the nominal law flies through the sphere
    smallest, counts = _fly(start, target, bound=50.0)
    assert smallest >= -1e-3
    assert counts[cbf.FILTERED] > 1000 and counts[cbf.INFEASIBLE] == 0


def test_tight_bounds_make_the_filter_report_infeasible():
    start, target = np.array([[-5.0, 0.0, 0.0]]), np.array([[5.0, 0.05, 0.0]])
    _, counts = _fly(start, target, bound=0.5, rates=(4.0, 4.0, 4.0, 4.0), duration=12.0)
    assert counts[cbf.INFEASIBLE] > 0


def test_a_pair_that_splits_the_constraint_never_collides():
    start = np.array([[-4.0, 0.0, 0.0], [4.0, 0.1, 0.0]])
    unfiltered, _ = _fly(start, start[::-1].copy(), bound=50.0, filtered=False, duration=6.0, pair=True)
    assert unfiltered < -0.5
    smallest, counts = _fly(start, start[::-1].copy(), bound=50.0, duration=12.0, pair=True)
    assert smallest >= -1e-3
    assert counts[cbf.FILTERED] > 1000 and counts[cbf.INFEASIBLE] == 0


# --------------------------------------------------------------------------- input errors


@pytest.mark.parametrize(
    "rates", [(1.0, 2.0, 3.0), (1.0, 2.0, 0.0, 1.0), (1.0, -1.0, 1.0, 1.0), (1.0, np.nan, 1.0, 1.0), "abcd"]
)
def test_bad_rates_are_refused(rates):
    with pytest.raises(ValueError, match="rates"):
        cbf.barrier_coefficients(rates)
    with pytest.raises(ValueError, match="rates"):
        cbf.barrier_row(np.ones(3), np.zeros(3), np.zeros(3), np.zeros(3), 1.0, rates)


def test_bad_barrier_arguments_are_refused():
    v = np.zeros(3)
    with pytest.raises(ValueError, match="e must"):
        cbf.distance_barrier(np.ones(2), v, v, v, 1.0)
    with pytest.raises(ValueError, match="d3e"):
        cbf.distance_barrier(v, v, v, np.ones((2, 4)), 1.0)
    with pytest.raises(ValueError, match="broadcast"):
        cbf.distance_barrier(np.ones((2, 3)), np.ones((5, 3)), v, v, 1.0)
    with pytest.raises(ValueError, match="de must be finite"):
        cbf.distance_barrier(v, [np.inf, 0, 0], v, v, 1.0)
    for radius in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError, match="radius"):
            cbf.distance_barrier(v, v, v, v, radius)
    for axes in ((1, 1), (0, 0, 0), (1, 0.5, 1)):
        with pytest.raises(ValueError, match="axes"):
            cbf.distance_barrier(v, v, v, v, 1.0, axes)
    for share in (1.5, -0.1, np.nan, (0.5, 0.5)):
        with pytest.raises(ValueError, match="share"):
            cbf.barrier_row(v, v, v, v, 1.0, RATES, share=share)


def test_bad_qp_arguments_are_refused():
    G, b = np.ones((2, 3)), np.zeros(2)
    with pytest.raises(ValueError, match="r0"):
        cbf.solve_qp(np.zeros(4), G, b, None, 1.0)
    with pytest.raises(ValueError, match="r0"):
        cbf.solve_qp([np.nan, 0, 0], G, b, None, 1.0)
    with pytest.raises(ValueError, match="G must"):
        cbf.solve_qp(np.zeros(3), np.ones((2, 2)), b, None, 1.0)
    with pytest.raises(ValueError, match="G must"):
        cbf.solve_qp(np.zeros((4, 3)), np.ones((3, 2, 3)), np.zeros((3, 2)), None, 1.0)
    with pytest.raises(ValueError, match="b must"):
        cbf.solve_qp(np.zeros(3), G, np.zeros(3), None, 1.0)
    with pytest.raises(ValueError, match="mask"):
        cbf.solve_qp(np.zeros(3), G, b, np.ones(2), 1.0)
    with pytest.raises(ValueError, match="mask"):
        cbf.solve_qp(np.zeros(3), G, b, np.ones(3, bool), 1.0)
    with pytest.raises(ValueError, match="finite"):
        cbf.solve_qp(np.zeros(3), [[np.nan, 0, 0], [1, 0, 0]], b, None, 1.0)
    for bound in (0.0, -1.0, np.inf, (1.0, 1.0), (1.0, 0.0, 1.0)):
        with pytest.raises(ValueError, match="bound"):
            cbf.solve_qp(np.zeros(3), G, b, None, bound)
