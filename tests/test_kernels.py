"""The compiled kernels agree with the numpy reference."""

import numpy as np
import pytest
from conftest import random_states

from quadform_env.control.leader import Circle
from quadform_env.physics import hover_state, kernel, step, step_numpy
from quadform_env.sim.team import Termination
from quadform_env.task.config import build_scenario
from quadform_env.task.task import FormationTask

#: A packed register of at least 256 bits in x86 assembly: ``ymm``, or ``zmm`` where LLVM tunes
#: for a CPU with AVX-512 (Zen 4 and 5 among them) and packs 8 doubles into one.
WIDE_REGISTER = r"%[yz]mm"

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason="numba is not installed")


@pytest.mark.parametrize("count", [1, 7, 300, kernel.PARALLEL_THRESHOLD + 37])
def test_physics_kernel_matches_numpy(rng, count):
    x = random_states(rng, count)
    r = rng.normal(size=(count, 4))
    np.testing.assert_allclose(step(x, r, 0.01, substeps=3), step_numpy(x, r, 0.01, substeps=3), rtol=1e-13, atol=1e-12)


def test_physics_kernel_along_a_trajectory(rng):
    a = b = random_states(rng, 7)
    for k in range(1000):
        r = 0.3 * np.sin(0.01 * k + np.arange(28).reshape(7, 4))
        a, b = step(a, r, 0.01, backend="numba"), step(b, r, 0.01, backend="numpy")
    np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-10)


def test_a_partial_block_integrates_whole_vectors_and_each_quadrotor_as_in_a_full_block(rng):
    """A block of n quadrotors computes n rounded up to a multiple of 8 lanes (at most the
    block), the extra lanes copies of the last quadrotor; every quadrotor's step is the one it
    gets in a full block of 64, to the bit, whatever n (so the extra lanes change nothing), and
    only the n states come back."""
    assert [kernel.padded_lanes(n, kernel.BLOCK) for n in (1, 7, 8, 9, 31, 57, 63, 64)] == [8, 8, 8, 16, 32, 64, 64, 64]
    assert [kernel.padded_lanes(n, kernel.PLANT_BLOCK) for n in (1, 25, 31, 32)] == [8, 32, 32, 32]
    x = random_states(rng, kernel.BLOCK)
    r = rng.normal(size=(kernel.BLOCK, 4))
    full = step(x, r, 0.01, substeps=2)
    for n in (1, 5, 7, 8, 9, 31, 49, 63):
        alone = step(x[:n], r[:n], 0.01, substeps=2)
        assert alone.shape == (n, 14)
        np.testing.assert_array_equal(alone, full[:n], err_msg=f"{n} quadrotors")


def test_large_angles_fall_back_to_libm(rng):
    x = random_states(rng, 5)
    x[:, 10] = [1e6, -3e5, 2.5e5, np.pi * 1e4, 7.0]
    r = rng.normal(size=(5, 4))
    np.testing.assert_allclose(step(x, r, 0.01), step_numpy(x, r, 0.01), rtol=1e-13, atol=1e-12)


def test_flat_vectors_of_teams_match_numpy_across_blocks_and_at_large_angles(rng):
    """The errors stage's flat vectors (teams lo … hi − 1 of 30 teams of 7, in blocks of 64
    quadrotors that split teams) equal numpy's to 1e-14, libm's sines beyond the polynomial's
    bound included; the teams outside the range are left alone."""
    from numba import njit

    from quadform_env.control.consensus import flat_vector
    from quadform_env.physics.params import QuadrotorParams

    fill = njit(lambda states, lo, hi, c, flat: kernel.flat_vectors_teams(states, lo, hi, c, flat))
    states = random_states(rng, 30 * 7).reshape(30, 7, 14)
    # where the polynomial alone is 1e-8 … 0.08 off
    states[3, 2, 10], states[20, 6, 8], states[28, 0, 9] = 3.3e9 + 0.7, -1e12 - 0.5, 1.7e15
    flat = np.full((30, 7, 14), np.nan)
    fill(states, 2, 29, kernel.constants(QuadrotorParams())[0], flat)
    np.testing.assert_allclose(flat[2:29], flat_vector(states[2:29]), rtol=1e-14, atol=1e-13)
    assert np.isnan(flat[:2]).all() and np.isnan(flat[29:]).all()


@pytest.mark.parametrize("count", [50, kernel.PARALLEL_THRESHOLD + 37])  # serial, threaded
def test_float32_lanes_stay_within_float32_rounding_of_float64(rng, count):
    """float32 states run the float32 lanes: one step is within ~1e-7 (relative, float32's
    rounding) of float64, not bitwise equal, and over a 500-step open-loop flight the gap grows
    no faster than that rounding per step (below 500 × 5e-7)."""
    x = random_states(rng, count)
    r = rng.normal(size=(count, 4))
    exact = step_numpy(x, r, 0.01, substeps=2)
    single = step(x.astype(np.float32), r.astype(np.float32), 0.01, substeps=2)
    assert single.dtype == np.float32
    relative = np.abs(single - exact) / np.maximum(1.0, np.abs(exact))
    assert 1e-9 < relative.max() < 5e-7
    b = hover_state(rng.uniform(-10.0, 10.0, (count, 3)))
    b[:, 8:14] += rng.uniform(-0.2, 0.2, (count, 6))  # turning, away from the singularities
    a = b.astype(np.float32)
    for k in range(500):
        command = 0.3 * np.sin(0.01 * k + np.arange(4 * count).reshape(count, 4) / count)
        a, b = step(a, command.astype(np.float32), 0.01), step(b, command, 0.01)
    assert np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))) < 500 * 5e-7


def test_float32_sines_and_cosines_are_within_float32_rounding():
    """The float32 polynomial: within 1.2e-7 of the exact sine and cosine up to its bound, and
    within 1.5 ulps of each value for |x| < 10; in the lanes, libm's sinf and cosf take over
    beyond the bound (the polynomial's reduction would be off there)."""
    from numba import njit

    @njit
    def both(angles):
        out = np.empty((2, angles.size), np.float32)
        for i in range(angles.size):
            out[0, i], out[1, i] = kernel.sincos_float32(angles[i])
        return out

    angles = np.linspace(-kernel.POLY_TRIG_LIMIT_FLOAT32, kernel.POLY_TRIG_LIMIT_FLOAT32, 400_001, dtype=np.float32)
    values = both(angles)
    exact = np.sin(angles.astype(np.float64)), np.cos(angles.astype(np.float64))
    for got, want in zip(values, exact, strict=True):
        assert np.max(np.abs(got - want)) < 1.2e-7
        near = np.abs(angles) < 10.0
        ulps = np.abs(got - want)[near] / np.spacing(np.abs(want[near]).astype(np.float32))
        assert ulps.max() < 1.5

    @njit
    def rows(scratch, n):  # the lanes' trigonometry rows 3 … 8 of the angle rows 0 … 2
        kernel.trig_rows_float32(scratch, n, 0, 3, 4)

    scratch = np.zeros(9 * 4, dtype=np.float32)
    scratch[:12] = [2.0e4, -3.0e5, 9.0e3, 1.0, -8.0e3, 0.5, 1e6, 2.0, 7.0, -7.5e4, 0.1, 3.0]
    rows(scratch, 4)
    angles = scratch[:12].reshape(3, 4).astype(np.float64)
    trig = scratch[12:].reshape(3, 2, 4)
    np.testing.assert_allclose(trig[:, 0], np.sin(angles), rtol=0, atol=1.2e-7)
    np.testing.assert_allclose(trig[:, 1], np.cos(angles), rtol=0, atol=1.2e-7)


@pytest.mark.parametrize("preset", ["train", "paper"])
@pytest.mark.parametrize("mode", ["snap", "residual"])
def test_fused_task_matches_numpy_task(preset, mode):
    scenario = build_scenario(preset, leader_reference=Circle() if preset == "train" else None)
    fused = FormationTask(scenario, batch_size=3, action_mode=mode, backend="numba")
    reference = FormationTask(scenario, batch_size=3, action_mode=mode, backend="numpy")
    np.testing.assert_allclose(fused.reset(0), reference.reset(0), atol=1e-12)
    rng = np.random.default_rng(1)
    for _ in range(150):
        actions = rng.uniform(-0.5, 0.5, (3, scenario.num_followers, 4))
        a, b = fused.step(actions), reference.step(actions)
        np.testing.assert_allclose(a.observations, b.observations, rtol=1e-12, atol=1e-11)
        np.testing.assert_allclose(a.rewards, b.rewards, rtol=1e-12, atol=1e-13)
        np.testing.assert_array_equal(a.terminated, b.terminated)
        for field in ("slot_distance", "velocity_distance", "yaw_error", "tilt"):
            np.testing.assert_allclose(
                getattr(fused.team.quantities, field), getattr(reference.team.quantities, field), atol=1e-11
            )
        np.testing.assert_array_equal(
            fused.team.quantities.agent_termination, reference.team.quantities.agent_termination
        )
        np.testing.assert_allclose(fused.team.leader_command, reference.team.leader_command, atol=1e-12)


def test_fused_task_matches_numpy_on_terminations():
    scenario = build_scenario("train", collision_distance=0.6)
    fused = FormationTask(scenario, batch_size=8, backend="numba", snap_limit=20.0)
    reference = FormationTask(scenario, batch_size=8, backend="numpy", snap_limit=20.0)
    fused.reset(3)
    reference.reset(3)
    rng = np.random.default_rng(4)
    seen = 0
    for _ in range(60):
        actions = rng.uniform(-1, 1, (8, 6, 4))
        a, b = fused.step(actions), reference.step(actions)
        np.testing.assert_array_equal(fused.team.quantities.termination, reference.team.quantities.termination)
        np.testing.assert_allclose(a.rewards, b.rewards, rtol=1e-8)  # strong random inputs: chaotic
        seen |= int(np.bitwise_or.reduce(fused.team.quantities.termination))
    assert seen & int(Termination.COLLISION)


def test_the_closed_loop_is_vectorised_across_quadrotors():
    """The closed-loop right-hand side compiles to packed double-precision arithmetic: divisions
    and multiplications on vectors of doubles in the LLVM IR (a fresh, uncached compile, since
    numba cannot inspect cached code), and on a CPU with AVX2 and FMA, packed fused
    multiply–adds on 256-bit registers in the machine code. An inner loop, an aliasing check per
    row or Python's zero-division check would each leave the loop scalar."""
    import re

    from numba import njit

    from quadform_env.physics.params import QuadrotorParams

    fresh = njit(**kernel.LANE_FLAGS)(kernel.closed_loop_rhs_lanes.py_func)
    scratch = np.zeros(kernel.SCRATCH_SIZE)
    rows = scratch.reshape(-1, kernel.BLOCK)
    rows[kernel.LANE_STAGE : kernel.LANE_STAGE + 14] = hover_state(np.zeros(3))[:, None]
    rows[kernel.LANE_COMMAND + 2] = 1.0  # snap of 1 m/s⁴ along z (down)
    fresh(scratch, kernel.BLOCK, kernel.constants(QuadrotorParams())[0])
    ir = next(iter(fresh.inspect_llvm().values()))
    # ζ/M, 2ξ/M, u2/ζ and u3/(ζ cos φ) per quadrotor
    assert len(re.findall(r"fdiv (?:contract )?<\d+ x double>", ir)) >= 4
    assert len(re.findall(r"fmul (?:contract )?<\d+ x double>", ir)) > 100
    from llvmlite import binding

    features = binding.get_host_cpu_features()
    if features.get("avx2") and features.get("fma"):
        assembly = next(iter(fresh.inspect_asm().values()))
        assert len(re.findall(r"vfn?m(?:add|sub)\d+pd\s[^\n]*" + WIDE_REGISTER, assembly)) > 50
    from quadform_env.physics import layout

    derivative = rows[kernel.LANE_K : kernel.LANE_K + 14]
    params = QuadrotorParams()
    np.testing.assert_allclose(derivative[layout.THRUST_RATE], -params.mass)  # at hover ξ' = ū1 = −M r̄_z
    others = np.delete(derivative, layout.THRUST_RATE, axis=0)
    np.testing.assert_allclose(others, 0.0, atol=1e-12)


def test_the_float32_lanes_run_float32_arithmetic_at_least_eight_wide():
    """The float32 twin of the closed-loop right-hand side compiles to packed float32 arithmetic
    and none in float64: no float64 constant promotes it (a literal 2.0 would, through an
    fpext of every operand), and on a CPU with AVX2 and FMA its machine code has packed
    single-precision FMAs on 256-bit registers, 8 quadrotors each (16 on 512-bit ones, where
    LLVM tunes for a CPU with AVX-512: see :data:`WIDE_REGISTER`)."""
    import re

    from llvmlite import binding

    from quadform_env.physics.params import QuadrotorParams

    fresh = kernel._float32_twin(
        kernel.closed_loop_rhs_lanes,
        cache=False,
        python_entry=True,
        trig_rows=kernel.trig_rows_float32,
        inner_loop_terms=kernel._float32_twin(kernel.inner_loop_terms),
        away_from_zero=kernel._float32_twin(kernel.away_from_zero),
    )
    scratch = np.zeros(kernel.SCRATCH_SIZE, dtype=np.float32)
    rows = scratch.reshape(-1, kernel.BLOCK)
    rows[kernel.LANE_STAGE : kernel.LANE_STAGE + 14] = hover_state(np.zeros(3))[:, None]
    rows[kernel.LANE_COMMAND + 2] = 1.0
    fresh(scratch, kernel.BLOCK, kernel.constants(QuadrotorParams(), np.float32)[0])
    ir = next(iter(fresh.inspect_llvm().values()))
    assert len(re.findall(r"fmul (?:contract )?<(?:8|16) x float>", ir)) > 100
    assert len(re.findall(r"fdiv (?:contract )?<(?:8|16) x float>", ir)) >= 4
    assert not re.findall(r"(?:fpext|f(?:add|sub|mul|div) (?:contract )?(?:<\d+ x )?double)", ir)
    features = binding.get_host_cpu_features()
    if features.get("avx2") and features.get("fma"):
        assembly = next(iter(fresh.inspect_asm().values()))
        assert len(re.findall(r"vfn?m(?:add|sub)\d+ps\s[^\n]*" + WIDE_REGISTER, assembly)) > 50
    np.testing.assert_allclose(rows[kernel.LANE_K + 7], -QuadrotorParams().mass, rtol=1e-6)  # ξ' = −M r̄_z


def test_the_plant_right_hand_side_is_vectorised_too():
    """The robust world's plant lanes (own mass, inertia, force and rotor model per lane, the
    rotor branches as selects) compile to packed divisions in the LLVM IR and, on a CPU with
    AVX2 and FMA, packed FMAs in the main loop as well as in the sines (an inner loop left in
    the lane loop kept it scalar: 51 packed FMAs, those of the sines, and no packed division).
    The four divisions are the inner loop's, by M and ζ as in the nominal lanes; the plant's
    parameters arrive as reciprocals (a division by one would add a packed and a scalar one)."""
    import re

    from llvmlite import binding
    from numba import njit

    from quadform_env.physics.params import QuadrotorParams

    fresh = njit(**kernel.LANE_FLAGS)(kernel.plant_rhs_lanes.py_func)
    scratch = np.zeros(kernel.PLANT_SCRATCH_SIZE)
    fresh(scratch, kernel.PLANT_BLOCK, kernel.constants(QuadrotorParams())[0])
    ir = next(iter(fresh.inspect_llvm().values()))
    assert len(re.findall(r"fdiv (?:contract )?<\d+ x double>", ir)) >= 4
    assert len(re.findall(r"fdiv (?:contract )?double ", ir)) <= 4  # the remainder loop's copies
    features = binding.get_host_cpu_features()
    if features.get("avx2") and features.get("fma"):
        assembly = next(iter(fresh.inspect_asm().values()))
        assert len(re.findall(r"vdivpd\s[^\n]*" + WIDE_REGISTER, assembly)) >= 4
        assert len(re.findall(r"vfn?m(?:add|sub)\d+pd\s[^\n]*" + WIDE_REGISTER, assembly)) > 80


def test_the_plant_lanes_without_rotors_are_the_plant_lanes_with_their_rotors_off(rng):
    """A team without a rotor model integrates its plant through the lanes without rotors: for
    each quadrotor the bits the plant lanes give it with its rotor model off (plants far from
    the nominal model, an external force, two substeps); the force and the plant matter."""
    from numba import njit

    from quadform_env.physics.params import QuadrotorParams

    lanes, p, at = kernel.PLANT_BLOCK, kernel.PLANT_PARAMS, lambda row: slice(row * lanes, (row + 1) * lanes)
    c = kernel.constants(QuadrotorParams())[0]
    scratch = np.zeros(kernel.PLANT_SCRATCH_SIZE)
    states = random_states(rng, lanes)
    for j in range(14):
        scratch[at(kernel.PLANT_STATE + j)] = states[:, j]
    for j in range(4):
        scratch[at(kernel.PLANT_COMMAND + j)] = rng.normal(size=lanes)
    mass, inertia = rng.uniform(0.5, 2.0, lanes), rng.uniform(0.005, 0.02, (3, lanes))
    scratch[at(p + kernel.PLANT_INVERSE_MASS)] = 1.0 / mass
    for j in range(3):
        scratch[at(p + kernel.PLANT_INVERSE_INERTIA + j)] = 1.0 / inertia[j]
        i_next, i_last = inertia[(j + 1) % 3], inertia[(j + 2) % 3]
        scratch[at(p + kernel.PLANT_GYRO + j)] = (i_next - i_last) / inertia[j]
        scratch[at(p + kernel.PLANT_FORCE + j)] = rng.normal(size=lanes)
    runs = {}
    for name in ("plant_rk4_lanes", "rigid_rk4_lanes"):
        run = scratch.copy()
        njit(**kernel.LANE_FLAGS)(getattr(kernel, name).py_func)(lanes, 0.02, 2, c, run)
        runs[name] = run[: 14 * lanes]
    np.testing.assert_array_equal(runs["rigid_rk4_lanes"], runs["plant_rk4_lanes"])
    nominal = step(states, scratch[kernel.PLANT_COMMAND * lanes :][: 4 * lanes].reshape(4, lanes).T, 0.02, substeps=2)
    assert np.abs(runs["rigid_rk4_lanes"].reshape(14, lanes).T - nominal).max() > 1e-3


def test_the_flop_counter_counts_each_operation_once():
    """Counted numbers count +, −, ×, ÷ once per distinct operation and operands (the compiler's
    common-subexpression elimination; a × b and b × a are one), and not negation."""
    from quadform_env.benchmarks.flops import Counted, count_calls

    def work(tally):
        a, b = Counted(2.0, tally), Counted(3.0, tally)
        product = a * b
        assert (b * a) is product
        total = product + a * b - (-a) / 4.0 + 1.0
        assert total.value == 2.0 * 3.0 + 2.0 * 3.0 + 0.5 + 1.0

    assert count_calls(work) == {"add": 3, "mul": 1, "div": 1, "floor": 0, "flops": 5}


def test_the_flop_count_of_the_sine_cosine_polynomial_is_the_hand_count():
    """:func:`~quadform_env.physics.kernel.sincos`, counted by hand from its source: the
    quadrant k (1 mul, 1 add, 1 floor), the three-part reduction (3 mul, 3 sub), z = r² (1),
    sin = r + r z P_s(z) (7 mul, 6 add), hz = z/2 and w = 1 − hz (1, 1), cos = w + ((1 − w) −
    hz + z² P_c(z)) (7 mul, 9 add), the quadrant number k − 4 floor(k/4) (2 mul, 1 sub, 1 floor):
    22 multiplications, 21 additions, 2 roundings."""
    from quadform_env.benchmarks.flops import Counted, count_calls, python_twin

    twin = python_twin(kernel)
    for angle in (0.3, -2.0, 4.0):
        result = {}

        def run(tally, angle=angle, result=result):
            sine, cosine = twin["sincos"](Counted(angle, tally))
            result["values"] = sine.value, cosine.value

        assert count_calls(run) == {"add": 21, "mul": 22, "div": 0, "floor": 2, "flops": 43}
        np.testing.assert_allclose(result["values"], (np.sin(angle), np.cos(angle)), rtol=0, atol=2e-16)


def test_the_kernel_flop_count_is_the_documented_one():
    """Per quadrotor and RK4 substep: 4 right-hand sides (each with its 6 sines and cosines, 3
    sincos pairs of 43 flops) and the RK4 combination, at most 6 mul and 7 add per state
    entry. The figures are the ones the flops module's docstring states."""
    from quadform_env.benchmarks import flops

    rhs = flops.per_quadrotor(function="closed_loop_rhs_lanes")
    substep = flops.per_quadrotor()
    assert substep == {"add": 542, "mul": 734, "div": 16, "floor": 24, "flops": 1292}
    assert rhs["div"] == 4 and rhs["floor"] == 6 and rhs["flops"] > 3 * 43
    combination = {kind: substep[kind] - 4 * rhs[kind] for kind in ("add", "mul", "div")}
    assert 0 < combination["mul"] <= 6 * 14 and 0 < combination["add"] <= 7 * 14 and combination["div"] == 0
    assert flops.kernel_flops() == 1292
    assert "1,292 flops per agent-substep" in flops.__doc__
    # the float32 lanes: 12 sine/cosine pairs of 28 flops (3-term polynomials) instead of 43
    assert flops.per_quadrotor(dtype=np.float32) == {"add": 434, "mul": 662, "div": 16, "floor": 24, "flops": 1112}
    assert "1,112 flops per agent-substep in the float32 lanes" in flops.__doc__


def test_the_peak_loop_is_packed_fused_multiply_adds_with_the_right_results():
    """The peak loop does what it counts: x ← x m + a, PEAK_DEPTH times per repeat on every
    entry (against a plain recurrence), and compiles to packed FMAs on 256-bit registers where
    the CPU has them (a scalar loop would halve the peak and flatter the fraction)."""
    import re

    from llvmlite import binding
    from numba import njit

    from quadform_env.benchmarks import flops

    rows = np.linspace(0.5, 1.5, 3 * (flops.PEAK_ROWS + 1) * 8).reshape(3, flops.PEAK_ROWS + 1, 8)
    expected = rows.copy()
    for _ in range(5 * flops.PEAK_DEPTH):
        expected[1, : flops.PEAK_ROWS] = expected[1, : flops.PEAK_ROWS] * 0.9 + 0.01
    flops.fma_rows(rows, 1, 5, 0.9, 0.01)
    np.testing.assert_allclose(rows, expected, rtol=1e-14)
    features = binding.get_host_cpu_features()
    if features.get("avx2") and features.get("fma"):
        fresh = njit(error_model="numpy", fastmath={"contract"})(flops.fma_rows.py_func)
        fresh(rows, 0, 1, 0.9, 0.01)
        assembly = next(iter(fresh.inspect_asm().values()))
        assert len(re.findall(r"vfmadd\d+pd\s[^\n]*" + WIDE_REGISTER, assembly)) >= flops.PEAK_ROWS * flops.PEAK_DEPTH


def test_the_bench_times_the_kernel_in_turn_with_the_peak_and_divides_round_by_round(monkeypatch):
    """Each round's fraction is that round's kernel flop rate over that round's peak; the
    median and the range are over the rounds; the kernel's threads are the peak's (numba's
    above the threads' threshold, one below). Would fail if the rates of different rounds
    were paired, or the peak taken on the wrong number of threads."""
    import numba

    from quadform_env.benchmarks import flops, suite

    threads_asked = []

    def peak_call(threads=1, seconds=0.05, dtype=np.float64):
        threads_asked.append(threads)
        return (lambda: None), 1.0e8  # flops per call

    def in_turn(calls, min_time, rounds):
        assert set(calls) == {"kernel", "peak"} and rounds == 3
        return {"kernel": [100.0, 200.0, 50.0], "peak": [10.0, 40.0, 10.0]}  # calls/s

    monkeypatch.setattr(flops, "peak_call", peak_call)
    monkeypatch.setattr(suite, "rates_in_turn", in_turn)
    monkeypatch.setattr(numba, "get_num_threads", lambda: 2)
    result = suite.bench_peak_in_turn(1000, 0.1, 3)
    # kernel flops per call: 1 000 quadrotors × 1 292; the peak's: 1e8 per call
    fractions = [100 * 1.292e6 / 1e9, 200 * 1.292e6 / 4e9, 50 * 1.292e6 / 1e9]  # 0.1292, 0.0646, 0.0646
    assert result == {
        "quadrotors": 1000,
        "rounds": 3,
        "of_peak": pytest.approx(0.0646),
        "of_peak_min": pytest.approx(min(fractions)),
        "of_peak_max": pytest.approx(0.1292),
    }
    suite.bench_peak_in_turn(100, 0.1, 3)
    assert threads_asked == [2, 1]


def test_the_bench_divides_each_row_by_the_peak_of_its_threads(monkeypatch):
    import numba

    from quadform_env.benchmarks import flops, suite

    def peak(threads=1, dtype=np.float64):  # float32: twice the peak, as with twice the lanes
        return 1.0e9 * threads * (8 // np.dtype(dtype).itemsize)

    monkeypatch.setattr(flops, "machine_peak", peak)
    monkeypatch.setattr(numba, "get_num_threads", lambda: 2)
    threaded = str(suite.PARALLEL_THRESHOLD)
    rows = {"100": {"kernel": 1.0e6, "kernel_float32": 1.0e6}, threaded: {"kernel": 2.0e6, "kernel_float32": 4.0e6}}
    peak = suite.bench_peak(rows)
    assert peak == {
        "threads": 2,
        "flops_per_agent_substep": 1292,
        "serial": 1.0e9,
        "threaded": 2.0e9,
        "flops_per_agent_substep_float32": 1112,
        "serial_float32": 2.0e9,
        "threaded_float32": 4.0e9,
    }
    assert rows["100"]["of_peak"] == pytest.approx(1.292)
    assert rows[threaded]["flop_rate"] == pytest.approx(2.584e9)
    assert rows[threaded]["of_peak"] == pytest.approx(1.292)
    assert rows["100"]["of_peak_float32"] == pytest.approx(0.556)
    assert rows[threaded]["flop_rate_float32"] == pytest.approx(4.448e9)
    assert rows[threaded]["of_peak_float32"] == pytest.approx(1.112)
