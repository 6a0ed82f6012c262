r"""How close the physics kernel runs to the machine's limit: its floating-point operations per
agent-substep, counted, and the machine's peak, measured with the same compiler.

**The count.** :func:`kernel_flops` runs the kernel's own source, the Python functions under
the compiled :func:`~quadform_env.physics.kernel.rk4_lanes` and everything it calls, on
counting numbers (:class:`Counted`) for one and for two quadrotors; the difference is the
work of one quadrotor per RK4 substep. An addition, subtraction, multiplication or division
of a counted number is one flop; a fused multiply–add is two, as it is in the peak. What the
compiler does once per call (``0.5 h``, ``h/6``, the physical constants) is plain numbers and
not counted. Repeated operations on the same operands are counted once, as the compiler's
common-subexpression elimination keeps them once. Negation and ``abs`` are sign-bit masks,
not flops; the roundings of the sine/cosine reduction are counted apart (``floor``).

With the paper's quadrotor: 734 multiplications, 542 additions and subtractions and
16 divisions, **1,292 flops per agent-substep**: 4 right-hand sides of 278 flops (3
sine/cosine pairs of 43 each among them) and the RK4 combination of 180; plus 24 roundings.
The float32 lanes run the same code with a shorter sine/cosine (28 flops a pair): 662 mul,
434 add and 16 div, **1,112 flops per agent-substep in the float32 lanes**.

**The peak.** :func:`machine_peak` times a loop of fused multiply–adds that the compiler
vectorises (``x ← x m + a`` on six independent rows, four deep per element, 64 elements per
row: the chains hide the FMA latency and the rows stay in the first-level cache), on one
thread and on every thread numba runs, in float64 and in float32 (twice the lanes per
vector). It is the peak of this compiler on this machine, not the datasheet's.

**The fraction.** ``kernel flop rate / peak`` = agent-substeps/s × :func:`kernel_flops` ÷
(the peak on the threads the row ran on: one below
:data:`~quadform_env._numba.PARALLEL_THRESHOLD` quadrotors, all above).
"""

from __future__ import annotations

import functools
import time
import types
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from quadform_env._numba import AVAILABLE, njit

#: The peak loop's shape: independent rows, dependent FMAs per element, elements per row.
PEAK_ROWS, PEAK_DEPTH, PEAK_LENGTH = 6, 4, 64


class Tally:
    """The operations counted so far, by kind, and the ones already seen (for CSE)."""

    def __init__(self) -> None:
        self.counts: dict[str, int] = {}
        self.seen: dict[tuple, Counted] = {}
        self.alive: list = []  # keeps operands alive, so that their ids stay unique

    def total(self) -> int:
        """Flops: the kinds of :data:`FLOP_KINDS`."""
        return sum(self.counts.get(kind, 0) for kind in FLOP_KINDS)


#: The operations that are flops (``add`` counts subtractions too); ``floor`` is counted apart,
#: ``neg`` and ``abs`` (sign-bit masks) only kept for CSE.
FLOP_KINDS = ("add", "mul", "div")
_COMMUTATIVE = {"add", "mul"}


def _key(value):
    return ("counted", id(value)) if isinstance(value, Counted) else ("plain", float(value))


class Counted:
    """A float that counts the arithmetic done on it in a :class:`Tally`."""

    __slots__ = ("tally", "value")

    def __init__(self, value: float, tally: Tally) -> None:
        self.value, self.tally = float(value), tally

    def _apply(self, kind: str, name: str, left, right, fn):
        operands = (_key(left), _key(right))
        if kind in _COMMUTATIVE:
            operands = tuple(sorted(operands))
        key = (name, *operands)
        tally = self.tally
        known = tally.seen.get(key)
        if known is not None:
            return known
        plain = [x.value if isinstance(x, Counted) else float(x) for x in (left, right)]
        result = Counted(fn(*plain), tally)
        tally.counts[kind] = tally.counts.get(kind, 0) + 1
        tally.seen[key] = result
        tally.alive += [left, right, result]
        return result

    def __add__(self, other):
        return self._apply("add", "add", self, other, lambda a, b: a + b)

    def __radd__(self, other):
        return self._apply("add", "add", other, self, lambda a, b: a + b)

    def __sub__(self, other):
        return self._apply("add", "sub", self, other, lambda a, b: a - b)

    def __rsub__(self, other):
        return self._apply("add", "sub", other, self, lambda a, b: a - b)

    def __mul__(self, other):
        return self._apply("mul", "mul", self, other, lambda a, b: a * b)

    def __rmul__(self, other):
        return self._apply("mul", "mul", other, self, lambda a, b: a * b)

    def __truediv__(self, other):
        return self._apply("div", "div", self, other, lambda a, b: a / b)

    def __rtruediv__(self, other):
        return self._apply("div", "div", other, self, lambda a, b: a / b)

    def __neg__(self):
        return self._apply("neg", "neg", self, 0.0, lambda a, _: -a)

    def __abs__(self):
        return self._apply("abs", "abs", self, 0.0, lambda a, _: abs(a))

    def floor(self):
        return self._apply("floor", "floor", self, 0.0, lambda a, _: float(np.floor(a)))

    def _compare(self, other, op):
        return op(self.value, other.value if isinstance(other, Counted) else float(other))

    def __lt__(self, other):
        return self._compare(other, float.__lt__)

    def __le__(self, other):
        return self._compare(other, float.__le__)

    def __gt__(self, other):
        return self._compare(other, float.__gt__)

    def __ge__(self, other):
        return self._compare(other, float.__ge__)

    def __eq__(self, other):
        return self._compare(other, float.__eq__)

    __hash__ = object.__hash__


class _CountingNumpy:
    """numpy, with ``floor`` of a :class:`Counted` counted (the kernels call ``np.floor``)."""

    def __getattr__(self, name):
        return getattr(np, name)

    @staticmethod
    def floor(x):
        return x.floor() if isinstance(x, Counted) else np.floor(x)


def python_twin(module) -> dict:
    """The globals of ``module`` with each compiled function replaced by its Python source,
    bound to these globals (so the functions it calls are the Python ones too)."""
    namespace = dict(vars(module))
    for name, value in vars(module).items():
        source = getattr(value, "py_func", None)
        if isinstance(source, types.FunctionType):
            namespace[name] = types.FunctionType(
                source.__code__, namespace, source.__name__, source.__defaults__, source.__closure__
            )
    namespace["np"] = _CountingNumpy()
    return namespace


def count_calls(call) -> dict:
    """Operations by kind of ``call(tally)``, which computes on :class:`Counted` numbers."""
    tally = Tally()
    call(tally)
    counts = {kind: tally.counts.get(kind, 0) for kind in (*FLOP_KINDS, "floor")}
    counts["flops"] = tally.total()
    return counts


def _count_rk4(params, quadrotors: int, function: str = "rk4_lanes", dtype=np.float64) -> dict:
    from quadform_env.physics import hover_state, kernel

    twin = python_twin(kernel)
    if np.dtype(dtype) == np.float32:  # the float32 lanes: the same code but the sine/cosine
        twin["sincos"] = twin["sincos_float32"]
    record = kernel.constants(params)[0]
    physics = types.SimpleNamespace(**{name: float(record[name]) for name in kernel.PHYSICS_FIELDS})
    rng = np.random.default_rng(0)
    states = hover_state(rng.uniform(-1.0, 1.0, (quadrotors, 3)), params=params)
    states[:, 8:11] += rng.uniform(-0.2, 0.2, (quadrotors, 3))  # turning: no zero to skip
    commands = rng.normal(scale=0.1, size=(quadrotors, 4))

    def run(tally):
        scratch = np.empty(kernel.SCRATCH_SIZE, dtype=object)
        for i in range(kernel.SCRATCH_SIZE):
            scratch[i] = Counted(0.0, tally)
        rows = scratch.reshape(-1, kernel.BLOCK)
        for i in range(quadrotors):
            for j in range(states.shape[1]):
                rows[kernel.LANE_STATE + j, i] = Counted(states[i, j], tally)
                rows[kernel.LANE_STAGE + j, i] = Counted(states[i, j], tally)
            for j in range(commands.shape[1]):
                rows[kernel.LANE_COMMAND + j, i] = Counted(commands[i, j], tally)
        if function == "rk4_lanes":
            twin["rk4_lanes"](quadrotors, 0.01, 1, physics, scratch)
        else:
            twin[function](scratch, quadrotors, physics)

    return count_calls(run)


def per_quadrotor(params=None, function: str = "rk4_lanes", dtype=np.float64) -> dict:
    """Operations by kind (``add``, ``mul``, ``div``, ``floor``, and ``flops``, the sum of the
    first three) that ``function`` of the kernel does per quadrotor: one RK4 substep
    (``rk4_lanes``) or one right-hand side (``closed_loop_rhs_lanes``), in the float64 lanes or
    (``dtype=np.float32``) the float32 ones, whose sine/cosine polynomials are shorter."""
    from quadform_env.physics import QuadrotorParams

    params = QuadrotorParams() if params is None else params
    one, two = _count_rk4(params, 1, function, dtype), _count_rk4(params, 2, function, dtype)
    return {kind: two[kind] - one.get(kind, 0) for kind in two}


@functools.lru_cache(maxsize=2)
def kernel_flops(dtype=np.float64) -> int:
    """Flops of the RK4 kernel per agent-substep with the paper's quadrotor, in the float64
    lanes (1,292, module docstring) or the float32 ones."""
    return per_quadrotor(dtype=dtype)["flops"]


@njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def fma_rows(rows, t, repeats, m, a):
    """``repeats`` times, :data:`PEAK_DEPTH` fused multiply–adds x ← x m + a on every entry of
    the first :data:`PEAK_ROWS` rows of ``rows[t]`` (``rows``: threads, ≥ PEAK_ROWS, n): 2 · PEAK_DEPTH ·
    PEAK_ROWS · n · repeats flops. It releases the GIL, so that threads run it side by side."""
    for _ in range(repeats):
        for i in range(rows.shape[2]):
            x0, x1, x2 = rows[t, 0, i], rows[t, 1, i], rows[t, 2, i]
            x3, x4, x5 = rows[t, 3, i], rows[t, 4, i], rows[t, 5, i]
            for _ in range(PEAK_DEPTH):
                x0, x1, x2 = x0 * m + a, x1 * m + a, x2 * m + a
                x3, x4, x5 = x3 * m + a, x4 * m + a, x5 * m + a
            rows[t, 0, i], rows[t, 1, i], rows[t, 2, i] = x0, x1, x2
            rows[t, 3, i], rows[t, 4, i], rows[t, 5, i] = x3, x4, x5


def peak_call(threads: int = 1, seconds: float = 0.05, dtype=np.float64) -> tuple:
    """The FMA loop as one call of about ``seconds`` on ``threads`` threads side by side (1, or
    numba's thread count for the threaded rows), in ``dtype`` (float32: twice the lanes per
    vector): returns ``(call, flops)``, the call and the flops each call does. Compiled (or
    loaded) and warmed up here."""
    if not AVAILABLE:
        raise RuntimeError("the machine peak is measured with numba: pip install numba")
    kind = np.dtype(dtype).type
    rows = np.ones((threads, PEAK_ROWS + 1, PEAK_LENGTH), dtype=kind)  # padding row: no cache line shared
    m, a = kind(0.999), kind(1.0e-3)  # x → a/(1 − m) = 1: no overflow, no subnormals
    per_repeat = 2 * PEAK_DEPTH * PEAK_ROWS * PEAK_LENGTH * threads

    def run(repeats):
        if threads == 1:
            fma_rows(rows, 0, repeats, m, a)
        else:
            with ThreadPoolExecutor(threads) as pool:
                list(pool.map(lambda t: fma_rows(rows, t, repeats, m, a), range(threads)))

    def timed(repeats):
        start = time.perf_counter()
        run(repeats)
        return time.perf_counter() - start

    timed(1)  # compile (or load) and warm up
    repeats = 1000
    while timed(repeats) < 0.02:
        repeats *= 4
    repeats = max(1, int(repeats * seconds / max(timed(repeats), 1e-9)))
    return (lambda: run(repeats)), per_repeat * repeats


def machine_peak(threads: int = 1, seconds: float = 0.2, rounds: int = 3, dtype=np.float64) -> float:
    """The best of ``rounds`` timings of the FMA loop (:func:`peak_call`), in flop/s, on
    ``threads`` threads side by side, each round about ``seconds`` long, in ``dtype``."""
    call, flops = peak_call(threads, seconds, dtype)
    best = 0.0
    for _ in range(rounds):
        start = time.perf_counter()
        call()
        best = max(best, flops / (time.perf_counter() - start))
    return best


__all__ = [
    "FLOP_KINDS",
    "PEAK_DEPTH",
    "PEAK_LENGTH",
    "PEAK_ROWS",
    "Counted",
    "Tally",
    "count_calls",
    "fma_rows",
    "kernel_flops",
    "machine_peak",
    "peak_call",
    "per_quadrotor",
    "python_twin",
]
