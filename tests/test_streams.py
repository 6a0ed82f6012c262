"""Per-team counter-based streams: Philox4x64-10 as numpy has it, and the seeding contract.

The contract (docs/guide/environments.md, "Seeding"): team i of a batch reset with seed s is
the single environment reset with seed s + i, through steps and partial resets (its k-th
episode is the single environment's k-th, reset without a seed after the first), whatever the
batch size and the other teams' actions; ``make_vec``'s native vector env equals
``vectorization_mode="sync"``.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import quadform_env  # noqa: F401 - registers the ids
from quadform_env._numba import AVAILABLE, PARALLEL_THRESHOLD
from quadform_env.disturbances.presets import PRESETS
from quadform_env.sim.streams import (
    Streams,
    _fill,
    _fill_numpy,
    episode_generator,
    philox4x64,
    philox4x64_numpy,
    philox4x64_pair,
    purpose,
    team_draws,
)
from quadform_env.task.config import build_scenario, build_task
from quadform_env.task.task import FormationTask

WORLDS = [None, *PRESETS, "robust"]


def test_philox_is_numpys_philox4x64_10():
    """numpy's Philox with key (k0, k1) returns, from its n-th call, the block of counter n + 1:
    both of ours must give exactly those words."""
    for key in (0, 12345 | (7 << 64), 2**128 - 1):
        raw = np.random.Philox(key=key).random_raw(12).reshape(3, 4)
        k0, k1 = np.uint64(key & (2**64 - 1)), np.uint64(key >> 64)
        for n in range(3):
            counter = (np.uint64(n + 1), np.uint64(0), np.uint64(0), np.uint64(0))
            assert [int(w) for w in philox4x64(*counter, k0, k1)] == raw[n].tolist()
        counters = np.zeros((3, 4), np.uint64)
        counters[:, 0] = np.arange(1, 4, dtype=np.uint64)
        np.testing.assert_array_equal(philox4x64_numpy(counters, np.array([k0, k1])), raw)
    # a counter with every word set (the carries of the multiply-high)
    counter = np.array([2**64 - 1, 2**63 + 5, 2**64 - 2, 3], np.uint64)
    key = np.array([2**64 - 3, 2**62], np.uint64)
    state = {"counter": counter - np.array([1, 0, 0, 0], np.uint64), "key": key}
    bitgen = np.random.Philox()
    bitgen.state = {"bit_generator": "Philox", "state": state, "buffer": np.zeros(4, np.uint64),
                    "buffer_pos": 4, "has_uint32": 0, "uinteger": 0}  # fmt: skip
    expected = bitgen.random_raw(4)
    np.testing.assert_array_equal(philox4x64_numpy(counter, key), expected)
    np.testing.assert_array_equal(np.array(philox4x64(*counter, *key), np.uint64), expected)


@pytest.mark.skipif(not AVAILABLE, reason="numba is not installed")
def test_the_box_muller_logarithm_is_within_an_ulp_of_libm_and_vectorises(rng):
    """``log_of_normal`` (fdlibm's logarithm, branches selected) against numpy's on every
    argument the radius takes, 1 − k 2⁻⁵³ (the extremes included), and on normal numbers of
    every binade from 2⁻¹⁰²² to 2¹⁰²³: at most 1 ulp apart, 0 at 1 and k ln 2 at 2ᵏ. A loop of
    it compiles to packed divisions and square roots (the Box–Muller radius; libm's call kept
    that loop scalar)."""
    import re

    from numba import njit

    from quadform_env.sim.streams import log_of_normal

    @njit(error_model="numpy")
    def logs(x, out):
        for i in range(x.size):
            out[i] = log_of_normal(x[i])

    @njit(error_model="numpy")
    def radii(u, out):
        for i in range(u.size):
            out[i] = np.sqrt(-2.0 * log_of_normal(1.0 - u[i]))

    k = np.concatenate([[0, 1, 2, 3, 2**52, 2**52 + 1, 2**53 - 2, 2**53 - 1], rng.integers(0, 2**53, 200_000)])
    wide = np.exp2(rng.uniform(-1022.0, 1023.0, 200_000))
    for x in (1.0 - k * 2.0**-53, wide, np.exp2(np.arange(-1022.0, 1024.0))):
        ours = np.empty_like(x)
        logs(x, ours)
        ulps = np.abs(ours.view(np.int64) - np.log(x).view(np.int64))
        assert ulps.max() <= 1, x[np.argmax(ulps)]
    assert ours[1022] == 0.0 and (np.abs(ours - np.arange(-1022.0, 1024.0) * np.log(2.0)) <= 4e-13).all()
    u = k[:64] * 2.0**-53
    out = np.empty_like(u)
    radii(u, out)
    np.testing.assert_allclose(out, np.sqrt(-2.0 * np.log1p(-u)), rtol=3e-16, atol=0.0)
    assembly = next(iter(radii.inspect_asm().values()))
    assert re.findall(r"vdivpd", assembly) and re.findall(r"vsqrtpd", assembly)


@pytest.mark.skipif(not AVAILABLE, reason="numba is not installed")
def test_compiled_draws_are_the_numpy_twins():
    seeds = np.array([0, 3, 2**64 - 1, 99], np.uint64)
    episodes, steps = np.array([0, 5, 2, 1]), np.array([1, 0, 600, 7])
    active = np.array([True, True, True, False])
    # widths whose last draw is the first of a block (5, 13), the third (7), none left over (8),
    # and blocks drawn in pairs with one left alone (13: three) or none (84: the sensor noise's 21)
    for normal, width in (
        (False, 7),
        (False, 13),
        (False, 84),
        (True, 5),
        (True, 7),
        (True, 8),
        (True, 13),
        (True, 84),
    ):
        compiled, twin = np.full((4, width), -9.0), np.full((4, width), -9.0)
        word = np.uint64(purpose("x", 3, 2))
        _fill(seeds, episodes, steps, word, active, compiled, normal)
        _fill_numpy(seeds, episodes, steps, word, active, twin, normal)
        if normal:
            np.testing.assert_allclose(compiled, twin, rtol=1e-14, atol=1e-15)
        else:
            np.testing.assert_array_equal(compiled, twin)
        assert (compiled[3] == -9.0).all()  # inactive rows untouched
        assert len(set(compiled[:3].ravel().tolist())) == 3 * width  # distinct keys, steps and blocks


@pytest.mark.skipif(not AVAILABLE, reason="numba is not installed")
def test_paired_blocks_are_single_blocks_and_a_later_first_block_is_the_stream_further_on():
    """Two interleaved blocks are the two blocks of :func:`philox4x64`, carries of the counter
    included; draws from block f on are the whole stream's draws 4f on, as the wind's impulse
    directions take them."""
    counter = [np.uint64(2**64 - 1), np.uint64(7), np.uint64(2**64 - 1), np.uint64(1)]
    key = (np.uint64(2**64 - 3), np.uint64(5))
    pair = philox4x64_pair(*counter, *key)
    after = [np.uint64(2**64 - 1), np.uint64(7), np.uint64(0), np.uint64(1)]  # c2 + 1 wraps to 0
    assert [int(w) for w in pair] == [int(w) for w in philox4x64(*counter, *key) + philox4x64(*after, *key)]
    for normal in (False, True):
        whole, tail = np.empty(40), np.empty(40 - 12)
        team_draws(np.uint64(11), np.uint64(2), np.uint64(30), np.uint64(9), whole, normal)
        team_draws(np.uint64(11), np.uint64(2), np.uint64(30), np.uint64(9), tail, normal, 3)
        np.testing.assert_array_equal(tail, whole[12:])


def test_the_draws_have_the_distributions_they_name():
    streams = Streams(400)
    streams.seeds[:] = np.arange(400)
    uniforms, normals = np.zeros((400, 50)), np.zeros((400, 50))
    on = np.ones(400, bool)
    streams.steps[:] = 3
    streams.uniforms(purpose("u"), on, uniforms)
    streams.normals(purpose("n"), on, normals)
    assert uniforms.min() >= 0.0 and uniforms.max() < 1.0
    assert uniforms.mean() == pytest.approx(0.5, abs=0.005)  # σ of the mean: 0.0013
    assert normals.mean() == pytest.approx(0.0, abs=0.02)  # σ: 0.007
    assert normals.var() == pytest.approx(1.0, abs=0.03)
    assert np.mean(np.abs(normals) < 1.0) == pytest.approx(0.6827, abs=0.01)
    # neighbouring steps, purposes and seeds are uncorrelated
    streams.steps[:] = 4
    later = np.zeros((400, 50))
    streams.normals(purpose("n"), on, later)
    assert abs(np.corrcoef(normals.ravel(), later.ravel())[0, 1]) < 0.02
    assert abs(np.corrcoef(normals[:-1].ravel(), normals[1:].ravel())[0, 1]) < 0.02
    with pytest.raises(ValueError, match="draw"):
        purpose("x", draw=256)


def test_a_seed_names_the_episode_generator():
    first = episode_generator(5, 0).random(3)
    np.testing.assert_array_equal(first, episode_generator(5, 0).random(3))
    assert not np.array_equal(first, episode_generator(5, 1).random(3))
    assert not np.array_equal(first, episode_generator(6, 0).random(3))


def _policy(obs):
    """A deterministic feedback of each team's own observations (so teams differ in actions)."""
    return np.clip(0.4 * np.tanh(obs[..., :4] + 0.5 * obs[..., 4:8]), -1.0, 1.0)


def _run(task, seed, steps, reset_at, other_teams_noise=None):
    """Observations of every team per step, with team b reset (no seed) at the steps in
    ``reset_at[b]`` and wherever its episode ends."""
    obs = task.reset(seed)
    log = [obs.copy()]
    rng = np.random.default_rng(0)
    for step in range(steps):
        actions = _policy(obs)
        if other_teams_noise is not None:  # the teams past the first act at random
            actions[other_teams_noise:] = rng.uniform(-1, 1, actions[other_teams_noise:].shape)
        result = task.step(actions)
        done = result.terminated | result.truncated
        for b, steps_b in enumerate(reset_at):
            if step in steps_b:
                done[b] = True
        obs = task.reset(teams=done) if done.any() else result.observations
        log.append(obs.copy())
    return np.stack(log)


RESETS = [(3, 11), (), (7,), (5, 6, 20), (1,)]


def _task(world, backend, batch):
    scenario = build_scenario("train", **({} if world is None else {"disturbances": world}))
    return FormationTask(scenario, batch, max_cycles=9, backend=backend)


def _contract(world, backend, batch, steps=24):
    batched = _run(_task(world, backend, batch), 40, steps, RESETS + [()] * (batch - len(RESETS)))
    for b in range(len(RESETS)):
        single = _run(_task(world, backend, 1), 40 + b, steps, [RESETS[b]])
        np.testing.assert_array_equal(batched[:, b], single[:, 0], err_msg=f"{world}, {backend}, team {b}")


@pytest.mark.skipif(not AVAILABLE, reason="numba is not installed")
@pytest.mark.parametrize("world", WORLDS, ids=[str(w) for w in WORLDS])
def test_team_i_of_a_batch_seeded_s_is_the_single_team_seeded_s_plus_i(world):
    _contract(world, "numba", batch=6)


@pytest.mark.skipif(not AVAILABLE, reason="numba is not installed")
@pytest.mark.parametrize("world", [None, "robust"], ids=["nominal", "robust"])
def test_the_contract_holds_on_the_threaded_step(world):
    batch = PARALLEL_THRESHOLD // 7 + 5  # 7 quadrotors a team: above the threshold
    _contract(world, "numba", batch=batch, steps=14)


@pytest.mark.parametrize("world", [None, "robust", "links"], ids=["nominal", "robust", "links"])
def test_the_contract_holds_on_the_numpy_engine(world):
    _contract(world, "numpy", batch=5, steps=14)


@pytest.mark.skipif(not AVAILABLE, reason="numba is not installed")
def test_a_team_does_not_depend_on_the_batch_size_nor_the_other_teams_actions():
    options = {"max_cycles": 9, "disturbances": "robust"}
    small = _run(build_task(batch_size=2, **options), 3, 20, [(4,), ()])
    large = _run(build_task(batch_size=7, **options), 3, 20, [(4,)] + [(2, 9)] * 6, other_teams_noise=1)
    np.testing.assert_array_equal(small[:, 0], large[:, 0])


@pytest.mark.skipif(not AVAILABLE, reason="numba is not installed")
@pytest.mark.parametrize("world", [None, "robust"], ids=["nominal", "robust"])
def test_make_vec_native_equals_sync(world):
    kwargs = {} if world is None else {"disturbances": world}
    native = gymnasium.make_vec("quadform/Formation-v0", num_envs=3, max_cycles=8, **kwargs)
    sync = gymnasium.make_vec("quadform/Formation-v0", num_envs=3, vectorization_mode="sync", max_cycles=8, **kwargs)
    a, _ = native.reset(seed=21)
    b, _ = sync.reset(seed=21)
    np.testing.assert_array_equal(a, b)
    for step in range(20):  # through two autoresets (next-step mode in both)
        actions = np.tanh(a[:, : native.single_action_space.shape[0]]).astype(np.float32) * 0.3
        a, ra, ta, ua, _ = native.step(actions)
        b, rb, tb, ub, _ = sync.step(actions)
        np.testing.assert_array_equal(a, b, err_msg=f"step {step}")
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(ta | ua, tb | ub)


def test_seeds_are_checked():
    task = build_task(batch_size=3)
    with pytest.raises(ValueError, match="2\\*\\*64"):
        task.reset(2**64 - 2)  # team 2 would need 2**64
    with pytest.raises(ValueError, match="one seed per team"):
        task.reset([1, 2])
    with pytest.raises(TypeError, match="seed\\[1\\]"):
        task.reset([1, 2.0, 3])
    vector = gymnasium.make_vec("quadform/Formation-v0", num_envs=3)
    with pytest.raises(ValueError, match="one seed per sub-env"):
        vector.reset(seed=[1, 2])
    explicit, _ = vector.reset(seed=[7, 3, 9])
    single = gymnasium.make("quadform/Formation-v0")
    np.testing.assert_array_equal(explicit[1], single.reset(seed=3)[0])


def test_unseeded_resets_go_on_and_fresh_entropy_differs():
    task = build_task(batch_size=2)
    first = task.reset(8).copy()
    second = task.reset().copy()
    np.testing.assert_array_equal(task.reset(8), first)  # the seed restarts the stream
    assert not np.array_equal(first, second)
    one, two = build_task(batch_size=1), build_task(batch_size=1)
    assert not np.array_equal(one.reset(), two.reset())


def test_a_re_keyed_generator_draws_what_a_new_one_draws():
    """A team reset draws from the streams' one generator re-keyed to the team's episode
    (``Streams.reset_generator``): every kind of draw the resets make equals a new
    ``episode_generator``'s, whatever the generator drew for the team before (a half-used
    32-bit word, a buffered block), for seeds up to 2**64 − 1 and later episodes."""
    streams = Streams(3, np.array([0, 12345, 2**64 - 1], dtype=np.uint64), np.array([0, 7, 2**40], dtype=np.int64))
    low, high = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 0.5, 3.0])
    for team in (0, 1, 2, 1, 0):
        rng = streams.reset_generator(team)
        fresh = episode_generator(int(streams.seeds[team]), int(streams.episodes[team]))
        draws = [
            [
                twin.random(5),
                twin.normal(size=(2, 3)),
                twin.uniform(low, high, size=(1, 1, 3)),
                twin.integers(0, 9, size=4, dtype=np.int64),
                twin.standard_normal((1, 5)),
                twin.integers(0, 2**31, size=3, dtype=np.int32),  # leaves half a 64-bit word
            ]
            for twin in (rng, fresh)
        ]
        for mine, theirs in zip(*draws, strict=True):
            np.testing.assert_array_equal(mine, theirs)
    assert streams.reset_generator(2) is streams.reset_generator(0)


def test_per_episode_values_draw_what_numpys_uniform_and_integers_draw():
    """``Values.draw`` (an effect's per-episode draw) gives ``rng.uniform(low, high)`` and
    ``rng.integers(low, high + 1)`` to the bit, scalar and vector ranges, and leaves the
    generator where they leave it; fixed values are a read-only broadcast that draws nothing; a
    range whose width overflows is refused by name."""
    from quadform_env.disturbances._values import Range, Values

    ranges = [
        (Values((0.996, 1.004), "T.scale"), 0.996, 1.004, (2, 6)),
        (Values(Range((-0.15, -0.15, 0.0), (0.15, 0.15, 0.0)), "T.mean", vector=True), (-0.15, -0.15, 0.0),
         (0.15, 0.15, 0.0), (1, 1, 3)),
        (Values((-3.3, 7.1), "T.wide"), -3.3, 7.1, (3, 7)),
    ]  # fmt: skip
    for key in range(300):
        for values, low, high, (teams, count, *_) in ranges:
            mine, theirs = episode_generator(key, 1), episode_generator(key, 1)
            drawn = values.draw(mine, teams, count)
            expected = theirs.uniform(low, high, size=drawn.shape)
            np.testing.assert_array_equal(drawn, expected)
            assert drawn.shape == (teams, count) + ((3,) if values.vector else ())
            assert mine.random() == theirs.random()
        steps = Values((1, 6), "T.steps", integer=True)
        mine, theirs = episode_generator(key, 2), episode_generator(key, 2)
        np.testing.assert_array_equal(steps.draw(mine, 2, 3), theirs.integers(1, 7, size=(2, 3)).astype(np.float64))
        assert mine.random() == theirs.random()
    fixed = Values([0.1, 0.2, 0.3], "T.fixed")
    rng = episode_generator(5, 0)
    twin = episode_generator(5, 0)
    first = fixed.draw(rng, 2, 3)
    np.testing.assert_array_equal(first, [[0.1, 0.2, 0.3]] * 2)
    assert not first.flags.writeable and fixed.draw(rng, 2, 3) is first
    assert rng.random() == twin.random()
    with pytest.raises(ValueError, match=r"T\.huge range is too wide"):
        Values((-1e308, 1e308), "T.huge")


def test_the_wind_axes_are_the_unit_vectors_of_the_mean_wind():
    """``wind_axes``: along-wind, cross-wind and vertical unit columns, against the arithmetic of
    ``np.linalg.norm`` to the bit, and the x axis in still air."""
    from quadform_env.disturbances.forces import wind_axes

    mean = np.array([[0.3, -0.4, 0.2], [1e-10, 0.0, 0.0], [-0.15, 0.07, 0.0], [0.0, 0.0, 5.0]])
    axes = wind_axes(mean)
    speed = np.linalg.norm(mean[:, :2], axis=1)
    for t in range(len(mean)):
        along = mean[t, :2] / speed[t] if speed[t] > 1e-9 else np.array([1.0, 0.0])
        expected = np.array([[along[0], -along[1], 0.0], [along[1], along[0], 0.0], [0.0, 0.0, 1.0]])
        np.testing.assert_array_equal(axes[t], expected)
        np.testing.assert_allclose(axes[t].T @ axes[t], np.eye(3), atol=1e-15)
    np.testing.assert_array_equal(axes[0, :, 0], [0.6, -0.8, 0.0])


def test_the_mixture_draws_its_option_as_numpys_choice_does():
    """``BoundEffects._choose`` (a reset's draw of its teams' worlds) and ``_choose_one`` (a team
    reset's) are ``rng.choice(options, size, p=weights)`` to the draw and leave the generator where
    choice leaves it, with weights and without."""
    from quadform_env.disturbances import SensorNoise, Wind
    from quadform_env.sim.effects import EpisodeMixture

    for weights in (None, (0.1, 0.6, 0.3), (0.5, 0.0, 0.5)):
        mixture = EpisodeMixture(options=((), (Wind(),), (SensorNoise(),)), names=("a", "b", "c"), weights=weights)
        bound = FormationTask(build_scenario("train", disturbances=[mixture]), 2, backend="numpy").team.effects
        for key in range(200):
            mine, theirs = episode_generator(key, 3), episode_generator(key, 3)
            for count in (1, 2, 5):
                np.testing.assert_array_equal(bound._choose(mine, count), theirs.choice(3, size=count, p=bound.weights))
            assert mine.random() == theirs.random()
            one = bound._choose_one(mine)
            assert type(one) is int and one == theirs.choice(3, p=bound.weights)
            assert mine.random() == theirs.random()
