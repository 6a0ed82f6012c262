r"""One counter-based random stream per team: a seed names a stream, and nothing else changes it.

Every random number of a team is a pure function of (seed, episode, step, purpose), computed
with **Philox4x64-10** (Salmon et al. 2011, "Parallel random numbers: as easy as 1, 2, 3"), the
bit generator of :class:`numpy.random.Philox`:

- the **key** (two 64-bit words) is (s, e): the team's seed s and its episode number e (0 at
  a reset with a seed, + 1 at every later reset);
- **per-episode draws** (the initial state, the leader reference, an episode mixture's
  option, the effects' per-episode values) come from ``numpy.random.Generator(Philox(key))``
  (:func:`episode_generator`), in that order;
- **per-step draws** (gusts, impulses, sensor noise, packet losses, link switching) are the
  Philox blocks of the counter (k, p, j, 1): k the team's step (its step count after the step,
  0 for what is drawn at the reset), p the purpose (which effect, which draw; see
  :func:`purpose`) and j the block (four 64-bit words each). The last word 1 keeps them apart
  from the per-episode generator, whose counter runs (1, 0, 0, 0), (2, 0, 0, 0), ….

So team i of a batch reset with seed s draws what a single environment reset with seed s + i
draws, whatever the batch size, the other teams' actions and when they reset (Gymnasium's
``SyncVectorEnv`` seeds sub-environment i with s + i). A uniform is the top 53 bits of a word
times 2⁻⁵³ (in [0, 1)); normals come in pairs by Box–Muller from two uniforms u, v:
√(−2 ln(1 − u)) (cos 2πv, sin 2πv).

The compiled fillers and their numpy twins give the same bits for the uniforms; the normals
agree to within a few ulps (the compiled ones take their logarithm, :func:`log_of_normal`, and
their sine and cosine, :func:`~quadform_env.physics.kernel.sincos`, from polynomials within
1 ulp of libm).
"""

from __future__ import annotations

import zlib

import numpy as np

from quadform_env._numba import AVAILABLE, njit
from quadform_env.physics.kernel import sincos

#: Largest seed a team can have (a key word is 64 bits).
MAX_SEED = 2**64 - 1

_M0 = np.uint64(0xD2E7470EE14C6C93)
_M1 = np.uint64(0xCA5A826395121157)
_W0 = np.uint64(0x9E3779B97F4A7C15)
_W1 = np.uint64(0xBB67AE8584CAA73B)
_LOW = np.uint64(0xFFFFFFFF)
_32 = np.uint64(32)
_11 = np.uint64(11)
_ONE = np.uint64(1)
_TO_UNIT = 2.0**-53
_TWO_PI = 2.0 * np.pi
#: Last counter word of the per-step draws (the per-episode generator's stays 0).
STEP_DOMAIN = 1


def episode_key(seed: int, episode: int) -> int:
    """The 128-bit Philox key of a team's episode: seed s in the low word, episode e in the high one."""
    return int(seed) | (int(episode) << 64)


def episode_generator(seed: int, episode: int) -> np.random.Generator:
    """The generator of a team's per-episode draws (see the module docstring)."""
    return np.random.Generator(np.random.Philox(key=episode_key(seed, episode)))


def purpose(name: str, occurrence: int = 0, draw: int = 0) -> int:
    """The counter word p of a per-step draw: a stable code of ``name`` (an effect type's
    qualified name; CRC-32, the same in every process), the effect's ``occurrence`` among
    effects of its type in the team's world, and which of its draws (< 256)."""
    if not 0 <= draw < 256 or not 0 <= occurrence < 2**24:
        raise ValueError(f"purpose: draw must be in 0 … 255 and occurrence in 0 … 2**24 − 1, got {draw}, {occurrence}")
    return (zlib.crc32(name.encode()) << 32) | (occurrence << 8) | draw


def _mulhilo_portable(a, b):
    """(high, low) 64-bit words of the 128-bit product a·b, from 32-bit halves."""
    a_lo, a_hi = a & _LOW, a >> _32
    b_lo, b_hi = b & _LOW, b >> _32
    p0, p1, p2, p3 = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo, a_hi * b_hi
    middle = (p0 >> _32) + (p1 & _LOW) + (p2 & _LOW)
    return p3 + (p1 >> _32) + (p2 >> _32) + (middle >> _32), a * b


if AVAILABLE:
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def _mulhilo(typingctx, a, b):
        """(high, low) 64-bit words of the 128-bit product a·b (uint64): one 64 × 64 → 128-bit
        multiply, where the product of 32-bit halves took four (the uniforms of a step's sensor
        noise in 0.45 of the time)."""
        if a != types.uint64 or b != types.uint64:
            return None
        signature = types.UniTuple(types.uint64, 2)(types.uint64, types.uint64)

        def codegen(context, builder, sig, args):
            wide = ir.IntType(128)
            product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
            high = builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))
            return context.make_tuple(builder, sig.return_type, (high, builder.trunc(product, ir.IntType(64))))

        return signature, codegen

    @intrinsic
    def _bits(typingctx, x):
        """The IEEE 754 bits of a float64 as an int64 (a bitcast, which the compiler vectorises)."""
        if x != types.float64:
            return None

        def codegen(context, builder, sig, args):
            return builder.bitcast(args[0], ir.IntType(64))

        return types.int64(types.float64), codegen

    @intrinsic
    def _from_bits(typingctx, bits):
        """The float64 of IEEE 754 bits held in an int64 (the inverse of :func:`_bits`)."""
        if bits != types.int64:
            return None

        def codegen(context, builder, sig, args):
            return builder.bitcast(args[0], ir.DoubleType())

        return types.float64(types.int64), codegen

else:  # pragma: no cover
    _mulhilo = _mulhilo_portable

    def _bits(x):
        return int(np.float64(x).view(np.int64))

    def _from_bits(bits):
        return float(np.int64(bits).view(np.float64))


# fdlibm's e_log.c: ln 2 in two parts and the coefficients of its polynomial in s² (|error| < 2⁻⁵⁸.⁴⁵)
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
_LG1, _LG2, _LG3 = 6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01
_LG4, _LG5 = 2.222219843214978396e-01, 1.818357216161805012e-01
_LG6, _LG7 = 1.531383769920937332e-01, 1.479819860511658591e-01


@njit(inline="always", error_model="numpy")
def log_of_normal(x):
    r"""ln x of a positive, finite, normal float64 x (no zero, subnormal, infinity or NaN; the
    Box–Muller radius takes ln(1 − u) ≥ ln 2⁻⁵³), within 1 ulp of libm's: fdlibm's ``e_log.c``
    (Sun Microsystems, 1993) with its branches computed and one selected, so that a loop of them
    vectorises (libm's call does not: it was a third of the time of a step's sensor noise).

    x = 2ᵏ (1 + f) with √2/2 ≤ 1 + f < √2; s = f/(2 + f); ln(1 + f) = 2 atanh s = f − s (f − R)
    (or, for |f| not small, f − (f²/2 − s (f²/2 + R))) with R(s²) the polynomial of degree 7 in
    s²; ln x = k ln 2 + ln(1 + f), ln 2 in a high and a low part."""
    bits = _bits(x)
    high = bits >> 32
    k = (high >> 20) - 1023
    high &= 0x000FFFFF
    half = (high + 0x95F64) & 0x100000  # the mantissa above √2: take x/2 and k + 1
    f = _from_bits(((high | (half ^ 0x3FF00000)) << 32) | (bits & 0xFFFFFFFF)) - 1.0
    k += half >> 20
    s = f / (2.0 + f)
    dk = float(k)
    z = s * s
    w = z * z
    r = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7))) + w * (_LG2 + w * (_LG4 + w * _LG6))
    hfsq = 0.5 * f * f
    wide = ((high - 0x6147A) | (0x6B851 - high)) > 0
    far = dk * _LN2_HI - ((hfsq - (s * (hfsq + r) + dk * _LN2_LO)) - f)
    near = dk * _LN2_HI - ((s * (f - r) - dk * _LN2_LO) - f)
    return far if wide else near


@njit(inline="always")
def _philox_round(c0, c1, c2, c3, k0, k1):
    """One Philox4x64 round of counter (c0 … c3) under round key (k0, k1)."""
    hi0, lo0 = _mulhilo(_M0, c0)
    hi1, lo1 = _mulhilo(_M1, c2)
    return hi1 ^ c1 ^ k0, lo1, hi0 ^ c3 ^ k1, lo0


@njit
def philox4x64(c0, c1, c2, c3, k0, k1):
    """The Philox4x64-10 block of counter (c0 … c3) under key (k0, k1) (uint64): four uint64 words."""
    for r in range(10):
        if r:
            k0 += _W0
            k1 += _W1
        c0, c1, c2, c3 = _philox_round(c0, c1, c2, c3, k0, k1)
    return c0, c1, c2, c3


@njit(inline="always")
def philox4x64_pair(c0, c1, c2, c3, k0, k1):
    """The Philox4x64-10 blocks of counters (c0, c1, c2, c3) and (c0, c1, c2 + 1, c3) under key
    (k0, k1), their rounds interleaved: eight uint64 words, each block's four as
    :func:`philox4x64` gives them. A block's ten rounds are a chain of dependent 128-bit
    multiplies; two chains side by side keep the multiplier busy (1.7 ns a word against 2.5,
    timed alone; four chains spill registers: 2.2 ns)."""
    a0, a1, a2, a3 = c0, c1, c2, c3
    b0, b1, b2, b3 = c0, c1, c2 + np.uint64(1), c3
    for r in range(10):
        if r:
            k0 += _W0
            k1 += _W1
        a0, a1, a2, a3 = _philox_round(a0, a1, a2, a3, k0, k1)  # inlined: the two chains interleave
        b0, b1, b2, b3 = _philox_round(b0, b1, b2, b3, k0, k1)
    return a0, a1, a2, a3, b0, b1, b2, b3


def philox4x64_numpy(counter: np.ndarray, key: np.ndarray) -> np.ndarray:
    """Numpy twin of :func:`philox4x64` over arrays: counters (..., 4) and keys (..., 2)
    uint64 (broadcast) to blocks (..., 4) uint64."""
    with np.errstate(over="ignore"):  # the products wrap modulo 2**64 by design
        return _philox4x64_numpy(np.asarray(counter, np.uint64), np.asarray(key, np.uint64))


def _philox4x64_numpy(counter: np.ndarray, key: np.ndarray) -> np.ndarray:
    c = [np.array(word) for word in np.broadcast_arrays(*(counter[..., m] for m in range(4)), key[..., 0])[:4]]
    k0, k1 = (np.array(word) for word in np.broadcast_arrays(key[..., 0], key[..., 1], counter[..., 0])[:2])
    a_lo = {m: m & _LOW for m in (_M0, _M1)}
    for r in range(10):
        if r:
            k0 += _W0
            k1 += _W1
        out = []
        for m, x in ((_M0, c[0]), (_M1, c[2])):
            x_lo, x_hi = x & _LOW, x >> _32
            m_lo, m_hi = a_lo[m], m >> _32
            p0, p1, p2, p3 = m_lo * x_lo, m_lo * x_hi, m_hi * x_lo, m_hi * x_hi
            middle = (p0 >> _32) + (p1 & _LOW) + (p2 & _LOW)
            out.append((p3 + (p1 >> _32) + (p2 >> _32) + (middle >> _32), m * x))
        (hi0, lo0), (hi1, lo1) = out
        c = [hi1 ^ c[1] ^ k0, lo1, hi0 ^ c[3] ^ k1, lo0]
    return np.stack(c, axis=-1)


@njit(inline="always")
def _store_block(out, m, w0, w1, w2, w3, last_v):
    """The uniforms of one block's words w0 … w3 into draws m … m + 3 of ``out`` (those below its
    size); returns the partner of an odd last draw when the block holds it (else ``last_v``)."""
    size = out.shape[0]
    out[m] = (w0 >> _11) * _TO_UNIT
    if m + 1 < size:
        out[m + 1] = (w1 >> _11) * _TO_UNIT
    else:
        last_v = (w1 >> _11) * _TO_UNIT
    if m + 2 < size:
        out[m + 2] = (w2 >> _11) * _TO_UNIT
    if m + 3 < size:
        out[m + 3] = (w3 >> _11) * _TO_UNIT
    elif m + 2 < size:
        last_v = (w3 >> _11) * _TO_UNIT
    return last_v


@njit(error_model="numpy")
def team_draws(seed, episode, step, purpose_word, out, normal, first_block=0):
    """Fill ``out`` (K,) with the K draws of one team: uniforms in [0, 1), or standard normals
    with ``normal``, for counter (``step``, ``purpose_word``, j, 1) under key (``seed``,
    ``episode``) (the compiled stages call it for each team they draw for); from block
    ``first_block`` on (draw 4 ``first_block`` of the stream lands in ``out[0]``).

    Three passes over ``out``: the uniforms, two blocks at a time (:func:`philox4x64_pair`);
    the radii √(−2 ln(1 − u)) of the pairs (:func:`log_of_normal`); their angles 2πv by
    :func:`~quadform_env.physics.kernel.sincos`. Both are within 1 ulp of libm, and the compiler
    vectorises them where it could not vectorise libm's calls (in one pass with libm's
    logarithm, its calls were 57 % of the time of a step's sensor noise; with libm's logarithm in
    a pass of its own, the logarithm was a third)."""
    size = out.shape[0]
    p, domain = np.uint64(purpose_word), np.uint64(STEP_DOMAIN)
    k0, k1, k = np.uint64(seed), np.uint64(episode), np.uint64(step)
    blocks = (size + 3) // 4
    last_v = 0.0  # the partner of an odd last draw
    for j in range(0, blocks - 1, 2):  # two blocks at a time (philox4x64_pair), the last alone
        a0, a1, a2, a3, b0, b1, b2, b3 = philox4x64_pair(k, p, np.uint64(j + first_block), domain, k0, k1)
        last_v = _store_block(out, 4 * j, a0, a1, a2, a3, last_v)
        last_v = _store_block(out, 4 * j + 4, b0, b1, b2, b3, last_v)
    if blocks % 2:
        w0, w1, w2, w3 = philox4x64(k, p, np.uint64(blocks - 1 + first_block), domain, k0, k1)
        last_v = _store_block(out, 4 * (blocks - 1), w0, w1, w2, w3, last_v)
    if not normal:
        return
    pairs = size // 2
    for pair in range(pairs):
        out[2 * pair] = np.sqrt(-2.0 * log_of_normal(1.0 - out[2 * pair]))
    for pair in range(pairs):
        radius = out[2 * pair]
        sine, cosine = sincos(_TWO_PI * out[2 * pair + 1])
        out[2 * pair] = radius * cosine
        out[2 * pair + 1] = radius * sine
    if size % 2:
        out[size - 1] = np.sqrt(-2.0 * log_of_normal(1.0 - out[size - 1])) * sincos(_TWO_PI * last_v)[1]


@njit
def _fill(keys, episodes, steps, purpose_word, active, out, normal):
    for b in range(out.shape[0]):
        if active[b]:
            team_draws(keys[b], episodes[b], steps[b], purpose_word, out[b], normal)


def _fill_numpy(keys, episodes, steps, purpose_word, active, out, normal) -> None:
    teams = np.flatnonzero(active)
    if teams.size == 0:
        return
    size = out.shape[1]
    blocks = (size + 3) // 4
    counter = np.zeros((teams.size, blocks, 4), dtype=np.uint64)
    counter[..., 0] = np.asarray(steps, np.int64)[teams, None].astype(np.uint64)
    counter[..., 1] = np.uint64(purpose_word)
    counter[..., 2] = np.arange(blocks, dtype=np.uint64)
    counter[..., 3] = np.uint64(STEP_DOMAIN)
    key = np.stack([np.asarray(keys, np.uint64)[teams], np.asarray(episodes, np.int64)[teams].astype(np.uint64)], -1)
    words = philox4x64_numpy(counter, key[:, None, :]).reshape(teams.size, blocks * 2, 2)
    u = (words[..., 0] >> _11).astype(np.float64) * _TO_UNIT
    v = (words[..., 1] >> _11).astype(np.float64) * _TO_UNIT
    if normal:
        radius = np.sqrt(-2.0 * np.log(1.0 - u))
        u, v = radius * np.cos(_TWO_PI * v), radius * np.sin(_TWO_PI * v)
    values = np.stack([u, v], axis=-1).reshape(teams.size, -1)
    out[teams] = values[:, :size]


class Streams:
    """The per-team streams of a batch of B teams.

    Attributes:
        seeds: (B,) uint64 each team's seed s.
        episodes: (B,) int64 each team's episode number e since its seed was set.
        steps: (B,) int64 the step k the next per-step draws are for (set by the team).
    """

    def __init__(self, batch_size: int, seeds: np.ndarray | None = None, episodes: np.ndarray | None = None) -> None:
        self.seeds = np.zeros(batch_size, dtype=np.uint64) if seeds is None else seeds
        self.episodes = np.zeros(batch_size, dtype=np.int64) if episodes is None else episodes
        self.steps = np.zeros(batch_size, dtype=np.int64)

    def generator(self, team: int) -> np.random.Generator:
        """The per-episode generator of ``team`` (see :func:`episode_generator`)."""
        return episode_generator(int(self.seeds[team]), int(self.episodes[team]))

    def reset_generator(self, team: int) -> np.random.Generator:
        """The generator of :meth:`generator`, as one generator of these streams re-keyed (its
        Philox state set to the key of ``team``'s episode and a zero counter): the same numbers,
        in 2 µs instead of the 14 µs a new generator costs. It is the same object at every call,
        so each call ends the use of the one before (a team reset draws from it, then the next)."""
        rng = self.__dict__.get("_reset_generator")
        if rng is None:
            rng = self._reset_generator = np.random.Generator(np.random.Philox(0))
        key = np.array([self.seeds[team], self.episodes[team]], dtype=np.uint64)
        zeros = np.zeros(4, dtype=np.uint64)  # the state setter copies it
        rng.bit_generator.state = {
            "bit_generator": "Philox",
            "state": {"counter": zeros, "key": key},
            "buffer": zeros,
            "buffer_pos": 4,  # empty: the next draw computes the block of counter 1
            "has_uint32": 0,
            "uinteger": 0,
        }
        return rng

    def uniforms(self, purpose_word: int, active: np.ndarray, out: np.ndarray) -> None:
        """Fill ``out[b]`` (B, K) with K uniforms in [0, 1) of each team b in ``active`` (B,)
        bool, for the draw ``purpose_word`` at the teams' :attr:`steps`; other rows are left."""
        _filler(self.seeds, self.episodes, self.steps, np.uint64(purpose_word), active, _rows(out), False)

    def normals(self, purpose_word: int, active: np.ndarray, out: np.ndarray) -> None:
        """As :meth:`uniforms`, standard normals."""
        _filler(self.seeds, self.episodes, self.steps, np.uint64(purpose_word), active, _rows(out), True)


def _rows(out: np.ndarray) -> np.ndarray:
    """``out`` (B, ...) as a (B, K) view (it must be C-contiguous: the draws land in it)."""
    if not out.flags.c_contiguous:
        raise ValueError("the draws' buffer must be C-contiguous")
    return out.reshape(out.shape[0], -1)


_filler = _fill if AVAILABLE else _fill_numpy


def draws_numpy(world, steps: np.ndarray, purpose_word, active: np.ndarray, out: np.ndarray, normal: bool) -> None:
    """What the compiled stages draw, for the numpy twins: ``out[b]`` (B, ...) for the teams of
    ``active`` from the streams in ``world`` (its ``stream_seed`` and ``stream_episode``) at
    ``steps`` (B,)."""
    _fill_numpy(world.stream_seed, world.stream_episode, steps, np.uint64(purpose_word), active, _rows(out), normal)


__all__ = [
    "MAX_SEED",
    "Streams",
    "draws_numpy",
    "episode_generator",
    "episode_key",
    "log_of_normal",
    "philox4x64",
    "philox4x64_numpy",
    "philox4x64_pair",
    "purpose",
    "team_draws",
]
