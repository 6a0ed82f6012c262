"""``quadform bench``: throughput of every layer, side by side with MPE2 and VMAS in one run.

Sections (each a table on stdout and a key of ``bench.json``):

- ``physics``: agent-substeps/s of the RK4 step for 1 … 10⁶ quadrotors, compiled kernel
  (float64, and its float32 lanes) and numpy reference, and each kernel's flop rate as a
  fraction of the machine's peak in its precision, measured in the same run
  (:mod:`~quadform_env.benchmarks.flops`), and the float64 kernel at 10⁴ quadrotors timed in
  turn with the peak's loop, round by round (``peak["in_turn"]``);
- ``pettingzoo``: env-steps/s and agent-steps/s of ``formation_v0`` with the paper's team
  (six followers, the paper scenario, zero actions);
- ``vecenv``: agent-steps/s of the shared-policy SB3 VecEnv against the number of teams B;
- ``large_n``: one team of 10⁴ followers on a ring and on a random geometric graph;
- ``disturbances``: the training task in the nominal world and under each robust-world
  preset, with each preset's overhead measured in the same run;
- ``cold_start``: a fresh process with an empty compilation cache: seconds (wall and CPU) to
  import the package, and to make, reset and step ``formation_v0`` the first time, which is
  when the kernels compile; and (not with ``--quick``) the same for a VecEnv of 128 teams,
  which compiles the threaded step;
- ``render``: frames/s of the renderer for the paper's team at 640×480 (``rgb_array``,
  headless), of ``env.step`` + ``env.render()``, and of streaming them to GIF and MP4;
- ``peers`` (with the ``bench`` extra): MPE2 ``simple_spread`` (v4, or v3 before MPE2 1.2) with 7
  agents against ``formation_v0``'s paper team, and VMAS ``simple_spread`` with 7 agents against
  the VecEnv at its batch sizes; ratios under ``vs_mpe2_simple_spread`` and ``vs_vmas``. Each
  peer is timed in turn with our env, round by round (the order reversed every other round),
  and a ratio is the median of the rounds' ratios: a shared machine's load moves over minutes,
  and ratios of rates timed in different sections moved with it (16× and 26× MPE2 in two runs
  of one day).

Every figure is a median of repeated timing rounds; ratios compare numbers of this run only.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from .._numba import PARALLEL_THRESHOLD
from ..extras import BrokenExtra, MissingExtra
from .timing import calls_per_second, machine_summary, median, rates_in_turn

PHYSICS_COUNTS = (1, 10, 100, 1_000, 10_000, 100_000, 1_000_000)
VEC_TEAMS = (1, 16, 256, 1024)
QUICK = {"physics": (1, 100, 10_000, 100_000), "teams": (1, 64, 512), "min_time": 0.1, "large_n": 10_000, "rounds": 3}
#: Rounds of the peer comparisons, each peer timed in turn with our env.
ROUNDS = 7


def _kernel_inputs(count: int, params, rng: np.random.Generator) -> tuple:
    """States (count, 14) near hover at random positions, with attitudes of up to 0.2 rad, and
    commands (count, 4): what the bench times the kernel on."""
    from quadform_env.physics import hover_state

    state = hover_state(rng.uniform(-10.0, 10.0, (count, 3)), params=params)
    state[:, 8:11] += rng.uniform(-0.2, 0.2, (count, 3))
    return state, rng.normal(scale=0.1, size=(count, 4))


def bench_physics(counts, min_time: float) -> dict:
    from quadform_env.physics import QuadrotorParams, kernel, step

    rows = {}
    params = QuadrotorParams()
    rng = np.random.default_rng(0)
    for count in counts:
        state, r = _kernel_inputs(count, params, rng)
        row = {}
        if kernel.AVAILABLE:
            work = state.copy()
            rate = calls_per_second(lambda w=work, r=r: kernel.step_in_place(w, r, 0.01, params), min_time)
            row["kernel"] = rate * count
            single, single_r = state.astype(np.float32), r.astype(np.float32)
            args = (single, single_r, np.float32(0.01), 1, kernel.constants(params, np.float32))
            run = kernel.rk4_float32.pick(count)
            row["kernel_float32"] = calls_per_second(lambda run=run, args=args: run(*args), min_time) * count
        if count <= 100_000:  # beyond, the numpy temporaries take gigabytes and minutes
            rate = calls_per_second(lambda s=state, r=r: step(s, r, 0.01, params, backend="numpy"), min_time, repeats=3)
            row["numpy"] = rate * count
        rows[str(count)] = row
    return rows


def bench_peak(physics: dict) -> dict:
    """The machine's FMA peak on one thread and on numba's threads, in float64 and float32, and
    (in place) each kernel row of ``physics``'s flop rate and fraction of the peak of the
    threads it ran on, for the float64 kernel and (``…_float32``) the float32 one."""
    import numba

    from .flops import kernel_flops, machine_peak

    threads = numba.get_num_threads()
    peak = {"threads": threads}
    for suffix, dtype in (("", np.float64), ("_float32", np.float32)):
        peak["flops_per_agent_substep" + suffix] = kernel_flops(dtype)
        peak["serial" + suffix] = machine_peak(1, dtype=dtype)
        peak["threaded" + suffix] = machine_peak(threads, dtype=dtype) if threads > 1 else peak["serial" + suffix]
    for count, row in physics.items():
        threads_key = "serial" if int(count) < PARALLEL_THRESHOLD else "threaded"
        for suffix in ("", "_float32"):
            rate = row["kernel" + suffix] * peak["flops_per_agent_substep" + suffix]
            row["flop_rate" + suffix] = rate
            row["of_peak" + suffix] = rate / peak[threads_key + suffix]
    return peak


#: Quadrotors of the kernel timed in turn with the FMA loop: the peak target's smallest size.
PEAK_IN_TURN_QUADROTORS = 10_000


def bench_peak_in_turn(count: int = PEAK_IN_TURN_QUADROTORS, min_time: float = 0.3, rounds: int = ROUNDS) -> dict:
    """The float64 kernel on ``count`` quadrotors and the FMA loop on the threads the kernel runs
    on, timed in turn (:func:`~quadform_env.benchmarks.timing.rates_in_turn`, ``rounds`` rounds
    of ≥ ``min_time`` s each): the kernel's fraction of the peak per round, both timed with the
    machine in the same state. The ``physics`` rows divide by a peak timed once, after them,
    and on this shared machine the peak read 43.5 GFLOP/s in one run against 54–62 in four
    others of the same day.

    Returns ``quadrotors``, ``rounds``, ``of_peak`` (the median over the rounds),
    ``of_peak_min`` and ``of_peak_max``."""
    import numba

    from quadform_env.physics import QuadrotorParams, kernel

    from .flops import kernel_flops, peak_call

    params = QuadrotorParams()
    state, commands = _kernel_inputs(count, params, np.random.default_rng(0))
    threads = numba.get_num_threads() if count >= PARALLEL_THRESHOLD else 1
    fma, fma_flops = peak_call(threads)
    calls = {"kernel": lambda: kernel.step_in_place(state, commands, 0.01, params), "peak": fma}
    rates = rates_in_turn(calls, min_time, rounds)
    kernel_flops_per_call = count * kernel_flops(np.float64)
    fractions = [
        k * kernel_flops_per_call / (p * fma_flops) for k, p in zip(rates["kernel"], rates["peak"], strict=True)
    ]
    return {
        "quadrotors": count,
        "rounds": rounds,
        "of_peak": median(fractions),
        "of_peak_min": min(fractions),
        "of_peak_max": max(fractions),
    }


def _zero_actions(env):
    return {agent: np.zeros(4) for agent in env.possible_agents}


def _paper_team_stepper():
    """``formation_v0`` with the paper's team and zero actions: a call steps it once (and
    resets it when the episode ends), as :func:`bench_pettingzoo` and :func:`bench_mpe2` time it."""
    from quadform_env import formation_v0

    env = formation_v0.parallel_env(scenario="paper")
    env.reset(seed=0)
    actions = _zero_actions(env)

    def one_step():
        env.step(actions)
        if not env.agents:
            env.reset()

    return one_step


def bench_pettingzoo(min_time: float) -> dict:
    rate = calls_per_second(_paper_team_stepper(), max(min_time, 0.5), repeats=5)
    return {"followers": 6, "env_steps_per_s": rate, "agent_steps_per_s": rate * 6, "us_per_step": 1e6 / rate}


def bench_vecenv(teams, min_time: float) -> dict:
    from quadform_env.envs.sb3 import FormationVecEnv

    rows = {}
    for b in teams:
        env = FormationVecEnv(num_teams=b, seed=0)
        env.reset()
        actions = np.zeros((env.num_envs, 4), dtype=np.float32)
        rate = calls_per_second(lambda e=env, a=actions: e.step(a), min_time)
        rows[str(b)] = {"agents": env.num_envs, "agent_steps_per_s": rate * env.num_envs, "steps_per_s": rate}
    return rows


def bench_large_n(followers: int, min_time: float) -> dict:
    from quadform_env.control.formation import Formation
    from quadform_env.control.graph import Topology
    from quadform_env.task.config import build_task

    rows = {}
    for name, topology in (
        ("ring", Topology.ring(followers)),
        ("random_geometric", Topology.random_geometric(followers, mean_degree=6.0, seed=0)),
    ):
        task = build_task(num_followers=followers, topology=topology, formation=Formation.grid(followers, 1.5))
        task.reset(0)
        actions = np.zeros((1, followers, 4))
        rate = calls_per_second(lambda t=task, a=actions: t.step(a), min_time, repeats=3)
        rows[name] = {
            "followers": followers,
            "edges": int(topology.adjacency.nnz),
            "max_degree": topology.max_degree,
            "steps_per_s": rate,
            "agent_steps_per_s": rate * followers,
        }
    return rows


def bench_render(min_time: float, size=(640, 480), seconds: float = 30.0) -> dict:
    """Frames/s of ``env.render()`` (``rgb_array``, headless) for the paper's team flown by the
    reference law over its first ``seconds`` (every 5th control step timed alone, trails
    included; the median), of ``env.step`` + ``env.render()`` pairs, and of streaming frames to
    GIF and (with the ``video`` extra) MP4 files of 60 frames, opening and closing included."""
    import tempfile

    from baselines import ConsensusPolicy
    from quadform_env import formation_v0
    from quadform_env.envs.video import VideoWriter

    env = formation_v0.parallel_env(scenario="paper", render_mode="rgb_array")
    env.configure_rendering(size=size)
    policy = ConsensusPolicy.from_env(env)
    observations, _ = env.reset(seed=0)
    env.render()  # the renderer's first frame (fonts, surfaces)
    draw_times, frames, step_render = [], [], []
    for step in range(round(seconds / env.task.scenario.control_period)):
        actions, _ = policy.predict(observations)
        start = time.perf_counter()
        observations, *_ = env.step(actions)
        if step % 5 == 0:
            drawn = time.perf_counter()
            frame = env.render()
            done = time.perf_counter()
            draw_times.append(done - drawn)
            step_render.append(done - start)
            if step % 50 == 0:
                frames.append(frame)
    out = {"size": list(size), "followers": env.task.num_followers, "seconds_flown": seconds}
    out["frames_per_s"] = 1.0 / float(np.median(draw_times))
    out["env_step_render_per_s"] = 1.0 / float(np.median(step_render))
    out["frame_mb"] = frames[0].nbytes / 1e6
    with tempfile.TemporaryDirectory() as folder:
        for suffix in ("gif", "mp4"):
            rates = []
            for _ in range(3):
                start = time.perf_counter()
                try:
                    with VideoWriter(f"{folder}/bench.{suffix}", fps=25) as video:
                        for k in range(60):
                            video.write(frames[k % len(frames)])
                except MissingExtra:
                    break
                rates.append(60 / (time.perf_counter() - start))
            out[f"{suffix}_frames_per_s"] = sorted(rates)[1] if rates else None
    env.close()
    return out


#: MPE2's simple_spread under the names its releases gave it, newest first (1.2 renamed v3 to v4).
SIMPLE_SPREAD_VERSIONS = ("simple_spread_v4", "simple_spread_v3")


def simple_spread_module():
    """``(name, module)`` of the newest simple_spread the installed MPE2 ships; ``None`` when MPE2
    is not installed. An MPE2 that is installed but fails to import, or ships none of the known
    versions, raises ImportError saying so."""
    import importlib
    import importlib.util

    if importlib.util.find_spec("mpe2") is None:
        return None
    try:
        import mpe2

        for name in SIMPLE_SPREAD_VERSIONS:
            if importlib.util.find_spec(f"mpe2.{name}") is not None:
                return name, importlib.import_module(f"mpe2.{name}")
    except ImportError as error:
        raise BrokenExtra(f"MPE2 is installed but fails to import: {type(error).__name__}: {error}") from error
    version = getattr(mpe2, "__version__", "?")
    raise BrokenExtra(f"MPE2 {version} ships none of {SIMPLE_SPREAD_VERSIONS}: the bench needs updating")


def _ratios(ours: list[float], theirs: list[float]) -> dict:
    """Per-round ratios of agent-step rates timed in turn, their median and range."""
    rounds = [a / b for a, b in zip(ours, theirs, strict=True)]
    return {"ratio": median(rounds), "ratio_min": min(rounds), "ratio_max": max(rounds), "ratio_rounds": rounds}


def bench_mpe2(min_time: float, rounds: int = ROUNDS) -> dict | None:
    """MPE2's ``simple_spread`` (whichever version is installed) with 7 agents, default
    (discrete) and continuous actions, timed in turn with ``formation_v0``'s paper team
    (:func:`~quadform_env.benchmarks.timing.rates_in_turn`, ``rounds`` rounds); ``None`` when
    MPE2 is not installed.

    Agent-steps/s are medians over the rounds. ``ratio`` is the median over the rounds of our
    agent-step rate over the faster of MPE2's two modes in the same round (conservative for
    us), with its range over the rounds."""
    found = simple_spread_module()
    if found is None:
        return None
    name, simple_spread = found
    calls = {"formation_v0": _paper_team_stepper()}
    for label, continuous in (("discrete", False), ("continuous", True)):
        env = simple_spread.parallel_env(N=7, max_cycles=10**9, continuous_actions=continuous)
        env.reset(seed=0)
        env.action_space(env.agents[0]).seed(0)
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        calls[label] = lambda e=env, a=actions: e.step(a)
    rates = rates_in_turn(calls, max(min_time, 0.5), rounds)
    ours = [6 * rate for rate in rates["formation_v0"]]
    theirs = [7 * max(d, c) for d, c in zip(rates["discrete"], rates["continuous"], strict=True)]
    out = {"agents": 7, "env": name, "rounds": rounds}
    for label in ("discrete", "continuous"):
        out[label] = {"env_steps_per_s": median(rates[label]), "agent_steps_per_s": 7 * median(rates[label])}
    out["agent_steps_per_s"] = median(theirs)
    out["ours_agent_steps_per_s"] = median(ours)
    return out | _ratios(ours, theirs)


def vmas_module():
    """The installed VMAS, ``None`` when it is not installed; an installed VMAS that fails to
    import (or lacks ``make_env``) raises :class:`~quadform_env.extras.BrokenExtra` saying so."""
    import importlib.util

    if importlib.util.find_spec("vmas") is None:
        return None
    try:
        import vmas
    except ImportError as error:
        raise BrokenExtra(f"VMAS is installed but fails to import: {type(error).__name__}: {error}") from error
    if not hasattr(vmas, "make_env"):
        raise BrokenExtra(f"VMAS {getattr(vmas, '__version__', '?')} has no make_env: the bench needs updating")
    return vmas


def bench_vmas(teams, min_time: float, rounds: int = ROUNDS) -> dict | None:
    """VMAS ``simple_spread`` with 7 agents at batch sizes ``teams``, each timed in turn with
    our SB3 VecEnv of as many teams (:func:`~quadform_env.benchmarks.timing.rates_in_turn`,
    ``rounds`` rounds); ``None`` when VMAS is not installed.

    Per batch size: VMAS's agent-steps/s and ours (medians over the rounds), and the median
    over the rounds of their ratio in the same round, with its range."""
    vmas = vmas_module()
    if vmas is None:
        return None
    import torch

    from quadform_env.envs.sb3 import FormationVecEnv

    rows = {}
    torch.set_num_threads(os.cpu_count() or 1)
    for b in teams:
        env = vmas.make_env("simple_spread", num_envs=b, device="cpu", continuous_actions=True, n_agents=7, seed=0)
        env.reset()
        actions = [torch.zeros((b, 2)) for _ in range(7)]
        vec = FormationVecEnv(num_teams=b, seed=0)
        vec.reset()
        zeros = np.zeros((vec.num_envs, 4), dtype=np.float32)
        rates = rates_in_turn(
            {"quadform": lambda v=vec, a=zeros: v.step(a), "vmas": lambda e=env, a=actions: e.step(a)}, min_time, rounds
        )
        ours = [vec.num_envs * rate for rate in rates["quadform"]]
        theirs = [7 * b * rate for rate in rates["vmas"]]
        rows[str(b)] = {
            "agents": 7 * b,
            "agent_steps_per_s": median(theirs),
            "steps_per_s": median(rates["vmas"]),
            "ours_agents": vec.num_envs,
            "ours_agent_steps_per_s": median(ours),
        } | _ratios(ours, theirs)
        vec.close()
    return rows


SECTIONS = ("physics", "pettingzoo", "vecenv", "large_n", "disturbances", "safety", "cold_start", "render", "peers")
#: Teams of the ``disturbances`` section.
DISTURBANCE_TEAMS = (16, 256)
#: Slices per round of the ``disturbances`` section (see :func:`bench_disturbances`).
SLICES = 10


def bench_disturbances(min_time: float, teams=DISTURBANCE_TEAMS, rounds: int = ROUNDS) -> dict:
    """Steps/s of the training task (``FormationTask.step``, residual actions: the baseline law
    in every step, ending teams reset) in the nominal world and under each disturbance preset,
    timed in turn (:func:`~quadform_env.benchmarks.timing.rates_in_turn`) in slices:
    ``SLICES × rounds`` rounds of ``min_time / SLICES`` s per world, so that the eight worlds of
    a round run within a quarter of a second of each other (in rounds of ``min_time`` each, a
    shared machine's speed moved between a world and the nominal one: one run's ``robust``
    rounds at B = 256 read +27 … +177 %). Each world's rate is the median over the rounds, its
    ``overhead`` over the nominal world the median of the rounds' ratios − 1, with their
    quartiles ``overhead_q1`` and ``overhead_q3`` (the extremes mean little: a slice that holds
    the reset of a whole batch of teams, whose episodes end together, is ten times slower)."""
    from ..disturbances import PRESETS
    from ..task.config import build_task

    rows: dict = {}
    for b in teams:
        steppers = {}
        for name in ("nominal", *PRESETS, "robust"):
            options = {} if name == "nominal" else {"disturbances": name}
            task = build_task(batch_size=b, action_mode="residual", **options)
            task.reset(0)
            actions = np.zeros((b, task.num_followers, 4))

            def one_step(t=task, a=actions):
                result = t.step(a)
                if (result.terminated | result.truncated).any():  # as the vector adapters reset
                    t.reset(teams=result.terminated | result.truncated, out=result.observations)

            steppers[name] = (one_step, task.num_followers)
        rates = rates_in_turn({name: fn for name, (fn, _) in steppers.items()}, min_time / SLICES, SLICES * rounds)
        row = {}
        for name, (_, followers) in steppers.items():
            overheads = [n / r - 1.0 for n, r in zip(rates["nominal"], rates[name], strict=True)]
            rate = median(rates[name])
            row[name] = {
                "steps_per_s": rate,
                "agent_steps_per_s": rate * b * followers,
                "overhead": median(overheads),
                "overhead_q1": float(np.quantile(overheads, 0.25)),
                "overhead_q3": float(np.quantile(overheads, 0.75)),
            }
        rows[str(b)] = row
    return rows


#: Teams of the ``safety`` section.
SAFETY_TEAMS = (1, 256)


def bench_safety(
    min_time: float, teams=SAFETY_TEAMS, steps: int = 240, rounds: int = 5, qp_seconds: float = 18.0
) -> dict:  # fmt: skip
    """Control steps/s of the ``gate`` world (snap actions) with the paper's law computed from the
    observations, unfiltered and through the CBF-QP filter and the potential field
    (:mod:`baselines.safety`), and of the free world with the same law and the same leader path
    (:data:`~quadform_env.sim.obstacles.OBSTACLE_PATH`): the filters' overhead over the unfiltered
    law and the obstacles' own overhead, measured side by side in one run.

    Each variant flies the first ``steps`` control steps of the episode of seed 0 (12 s: the
    team approaches the gate with the wall in its sensing range, and no episode ends, so no
    reset is timed), ``rounds`` times in turn with the others; the median of the rounds. The
    ``qp`` row times the filter's QP ``qp_seconds`` into the episode (:func:`bench_qp`)."""
    import time as clock

    from baselines.consensus import ConsensusPolicy
    from baselines.safety import CBFFilter, PotentialField

    from ..sim.obstacles import OBSTACLE_PATH
    from ..task.config import build_task

    rows: dict = {}
    for b in teams:
        variants = {}
        for name, options, wrapper in (
            ("free", {"leader_reference": OBSTACLE_PATH}, None),
            ("law", {"obstacles": "gate"}, None),
            ("cbf", {"obstacles": "gate"}, CBFFilter),
            ("apf", {"obstacles": "gate"}, PotentialField),
        ):
            task = build_task(batch_size=b, **options)
            task.reset(0)
            variants[name] = (task, ConsensusPolicy.for_task(task) if wrapper is None else wrapper(task=task))
        times: dict = {name: [] for name in variants}
        for _ in range(rounds):
            for name, (task, policy) in variants.items():
                obs = task.reset(0)
                start = clock.perf_counter()
                for _ in range(steps):
                    actions, _ = policy.predict(obs.reshape(-1, obs.shape[-1]))
                    obs = task.step(actions.reshape(b, task.num_followers, 4)).observations
                times[name].append(clock.perf_counter() - start)
        row = {}
        for name, values in times.items():
            rate = steps / float(np.median(values))
            row[name] = {"steps_per_s": rate, "agent_steps_per_s": rate * b * variants[name][0].num_followers}
        for name in row:
            row[name]["overhead_over_law"] = row["law"]["steps_per_s"] / row[name]["steps_per_s"] - 1.0
        rows[str(b)] = row
    rows["qp"] = bench_qp(variants["cbf"], seconds=qp_seconds)
    return rows


def bench_qp(variant, instances: int = 64, seconds: float = 18.0) -> dict:
    """Microseconds per follower QP of the filter: the compiled exact solver on the rows of the
    ``cbf`` variant's B teams ``seconds`` into the episode (the team at the gate, most rows
    filtered), and Clarabel (:func:`~quadform_env.control.cbf.reference_qp`) on the first
    ``instances`` of them; the choice of solver rests on this ratio."""
    import time as clock

    from ..control.cbf import filter_snap, reference_qp

    task, policy = variant
    obs = task.reset(0)
    for _ in range(round(seconds / task.scenario.control_period)):
        actions, _ = policy.predict(obs.reshape(-1, obs.shape[-1]))
        obs = task.step(actions.reshape(task.batch_size, task.num_followers, 4)).observations
    rows = obs.reshape(-1, obs.shape[-1])
    follower = np.arange(rows.shape[0]) % task.num_followers
    G, b, mask = policy.constraints(rows, follower)
    nominal = np.ascontiguousarray(policy.nominal_commands(rows, None, None)[0][:, :3])
    bound = np.ascontiguousarray(task.command_limits[:3])
    out, status = np.empty_like(nominal), np.empty(rows.shape[0], dtype=np.int64)

    def compiled():
        filter_snap(nominal, G, b, mask, bound, out, status)

    compiled_s = 1.0 / calls_per_second(compiled, 0.2)
    k = min(instances, rows.shape[0])
    start = clock.perf_counter()
    for i in range(k):
        reference_qp(nominal[i], G[i][mask[i]], b[i][mask[i]], bound, tolerance=1e-8)
    clarabel_s = (clock.perf_counter() - start) / k
    return {
        "followers": int(rows.shape[0]),
        "compiled_us": 1e6 * compiled_s / rows.shape[0],
        "clarabel_us": 1e6 * clarabel_s,
        "filtered_fraction": float(np.mean(status != 0)),
    }


_COLD_START = """
import json, time
t0, c0 = time.perf_counter(), time.process_time()
from quadform_env import formation_v0
t1, c1 = time.perf_counter(), time.process_time()
env = formation_v0.parallel_env()
env.reset(seed=0)
env.step({agent: env.action_space(agent).sample() * 0 for agent in env.agents})
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps({"import_s": t1 - t0, "import_cpu_s": c1 - c0, "first_step_s": t2 - t1, "first_step_cpu_s": c2 - c1}))
"""

#: Teams of the threaded cold start: 896 quadrotors, above the threads' threshold.
COLD_START_TEAMS = 128

_COLD_START_THREADED = """
import json, time
import numpy as np
from quadform_env.envs.sb3 import FormationVecEnv
t1, c1 = time.perf_counter(), time.process_time()
env = FormationVecEnv(num_teams=%d, seed=0)
env.reset()
env.step(np.zeros((env.num_envs, 4), dtype=np.float32))
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps({"first_step_s": t2 - t1, "first_step_cpu_s": c2 - c1}))
"""


#: The first reset and step of the ``robust`` world (one team: the step of every world of
#: built-in effects, serial), import excluded.
_COLD_START_ROBUST = """
import json, time
import numpy as np
import gymnasium, quadform_env
t1, c1 = time.perf_counter(), time.process_time()
env = gymnasium.make("quadform/Formation-v0", disturbances="robust")
env.reset(seed=0)
env.step(np.zeros(env.action_space.shape, dtype=np.float32))
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps({"first_step_s": t2 - t1, "first_step_cpu_s": c2 - c1}))
"""


def _fresh_process(script: str, **variables: str) -> dict:
    """The JSON line that ``script`` prints, run in a new process with an empty numba cache (and
    the environment ``variables`` set)."""
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, **variables)
        done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def bench_cold_start(threaded: bool = True, robust: bool = True) -> dict:
    """Cold start of a fresh install: a new process with an empty numba cache makes, resets and
    steps ``formation_v0`` once; seconds of wall clock and of CPU for the import and for that
    first step (most of it compiling the fused step). With ``threaded``, another such process
    does the same with a VecEnv of :data:`COLD_START_TEAMS` teams, which compiles the threaded
    form (``threaded_first_step_s``, ``threaded_first_step_cpu_s``). With ``robust``, two more
    make, reset and step the ``robust`` world, one after the other: with the compile worker
    (:mod:`quadform_env._compile_worker`; ``robust_first_step_s``, and this process's CPU
    seconds, the worker's not counted) and without it (``QUADFORM_COMPILE_WORKER=0``:
    ``robust_alone_first_step_s``)."""
    from quadform_env._compile_worker import WORKER_VARIABLE

    result = _fresh_process(_COLD_START)
    if threaded:
        vec = _fresh_process(_COLD_START_THREADED % COLD_START_TEAMS)
        result |= {"threaded_teams": COLD_START_TEAMS} | {f"threaded_{key}": value for key, value in vec.items()}
    if robust:
        for name, worker in (("robust", "1"), ("robust_alone", "0")):
            world = _fresh_process(_COLD_START_ROBUST, **{WORKER_VARIABLE: worker})
            result |= {f"{name}_{key}": value for key, value in world.items()}
    return result


def run(quick: bool = False, out: Path | None = None, echo=print, progress=None, sections=SECTIONS) -> dict:
    """Run the ``sections`` (default: every one of :data:`SECTIONS`); returns (and writes to
    ``out/bench.json``) the results.

    ``progress``, if given, is called with a line before each section (``quadform bench``
    prints them on stderr)."""
    started = time.perf_counter()
    unknown = sorted(set(sections) - set(SECTIONS))
    if unknown:
        raise ValueError(f"unknown bench section(s) {unknown}; choose from {list(SECTIONS)}")
    chosen = [name for name in SECTIONS if name in sections]

    def section(name: str) -> bool:
        if name not in chosen:
            return False
        if progress is not None:
            k = chosen.index(name) + 1
            progress(f"bench [{k}/{len(chosen)}] {name} (at {time.perf_counter() - started:.0f} s)")
        return True

    min_time = QUICK["min_time"] if quick else 0.3
    counts = QUICK["physics"] if quick else PHYSICS_COUNTS
    teams = QUICK["teams"] if quick else VEC_TEAMS
    rounds = QUICK["rounds"] if quick else ROUNDS
    command = "quadform bench" + (" --quick" if quick else "")
    if list(chosen) != list(SECTIONS):
        command += " --sections " + " ".join(chosen)
    command += f" --out {out}" if out else ""
    echo(f"# {command}\n# {machine_summary()}")
    from ..provenance import utc_now

    result: dict = {
        "command": command,
        "machine": machine_summary(),
        "date": utc_now(),
        "python": platform.python_version(),
    }
    from quadform_env.physics import kernel

    if kernel.AVAILABLE and "physics" in chosen:
        start = time.perf_counter()
        kernel.step_in_place(
            np.zeros((1, 14)) + [0, 0, 0, 0, 0, 0, 14.715, 0, 0, 0, 0, 0, 0, 0],
            np.zeros((1, 4)),
            0.01,
            __import__("quadform_env").physics.QuadrotorParams(),
        )
        result["kernel_first_call_s"] = time.perf_counter() - start
    if section("physics"):
        result["physics"] = bench_physics(counts, min_time)
        peak = result["peak"] = bench_peak(result["physics"]) if kernel.AVAILABLE else None
        if peak is not None:
            peak["in_turn"] = bench_peak_in_turn(PEAK_IN_TURN_QUADROTORS, min_time, rounds)
        echo("\nphysics: agent-substeps/s (RK4 with the inner loop in every stage)")
        echo_physics(result["physics"], peak, echo)
    if section("pettingzoo"):
        result["pettingzoo"] = bench_pettingzoo(min_time)
        pz = result["pettingzoo"]
        echo(
            f"\npettingzoo formation_v0, paper team: {pz['env_steps_per_s']:.4g} env-steps/s, "
            f"{pz['agent_steps_per_s']:.4g} agent-steps/s ({pz['us_per_step']:.1f} µs per step)"
        )
    if section("vecenv"):
        result["vecenv"] = bench_vecenv(teams, min_time)
        echo("\nSB3 VecEnv (one sub-env per follower), agent-steps/s against teams B")
        echo(f"{'B':>6} {'agents':>8} {'quadform':>12}")
        for b, row in result["vecenv"].items():
            echo(f"{b:>6} {row['agents']:>8} {_fmt(row['agent_steps_per_s']):>12}")
    if section("large_n"):
        result["large_n"] = bench_large_n(QUICK["large_n"], min_time)
    if section("disturbances"):
        result["disturbances"] = bench_disturbances(min_time, rounds=rounds)
    if section("safety"):
        result["safety"] = bench_safety(min_time, rounds=rounds)
    if section("cold_start"):
        result["cold_start"] = cold = bench_cold_start(threaded=not quick, robust=not quick)
        echo(
            f"\ncold start (fresh process, empty compilation cache): import {cold['import_s']:.2f} s, first reset + "
            f"step {cold['first_step_s']:.2f} s ({cold['first_step_cpu_s']:.2f} s of CPU)"
        )
        if "threaded_first_step_s" in cold:
            echo(
                f"  threaded (SB3 VecEnv of {cold['threaded_teams']} teams, another fresh process): first reset + "
                f"step {cold['threaded_first_step_s']:.2f} s ({cold['threaded_first_step_cpu_s']:.2f} s of CPU)"
            )
        if "robust_first_step_s" in cold:
            echo(
                f"  robust world (two more fresh processes): first reset + step {cold['robust_first_step_s']:.2f} s "
                f"with the compile worker, {cold['robust_alone_first_step_s']:.2f} s without"
            )
    if section("render"):
        result["render"] = bench_render(min_time)
        echo_render(result["render"], echo)
    peers = section("peers")
    mpe = vmas_rows = None
    broken = {}  # peer -> its import error (installed but not importable)
    if peers:
        try:
            mpe = bench_mpe2(min_time, rounds)
        except BrokenExtra as error:
            mpe, broken["mpe2"] = None, str(error)
        try:
            vmas_rows = bench_vmas(teams, min_time, rounds)
        except BrokenExtra as error:
            vmas_rows, broken["vmas"] = None, str(error)
        result["peers"] = {"mpe2_simple_spread": mpe, "vmas_simple_spread": vmas_rows, "import_errors": broken}
    if mpe:
        result["vs_mpe2_simple_spread"] = mpe["ratio"]
    if vmas_rows:
        result["vs_vmas"] = {b: row["ratio"] for b, row in vmas_rows.items()}
        echo(
            f"\nVMAS simple_spread (7 agents) against the VecEnv, timed in turn ({rounds} rounds; medians, "
            "the ratio's median and range over the rounds)"
        )
        echo(f"{'B':>6} {'quadform':>12} {'vmas':>12} {'ratio':>7} {'range':>13}")
        for b, row in vmas_rows.items():
            echo(
                f"{b:>6} {_fmt(row['ours_agent_steps_per_s']):>12} {_fmt(row['agent_steps_per_s']):>12} "
                f"{row['ratio']:>6.1f}x {row['ratio_min']:>5.1f}-{row['ratio_max']:.1f}x"
            )
    if "large_n" in result:
        echo("\nlarge teams (one team, one step for all followers)")
    for name, row in result.get("large_n", {}).items():
        echo(
            f"  {name:<17} N = {row['followers']}, {row['edges']} directed links: {row['steps_per_s']:.4g} steps/s, "
            f"{_fmt(row['agent_steps_per_s'])} agent-steps/s"
        )
    if "disturbances" in result:
        echo(
            "\nrobust world: training task, residual actions, agent-steps/s and the overhead over nominal "
            "(timed in turn: the median of the rounds)"
        )
    for b, row in result.get("disturbances", {}).items():
        cells = "  ".join(f"{name} {_fmt(r['agent_steps_per_s'])} ({r['overhead']:+.0%})" for name, r in row.items())
        echo(f"  B = {b:>4}: {cells}")
    if "safety" in result:
        echo("\nobstacles (gate world, the paper's law from observations): agent-steps/s and the overhead over the law")
    for b, row in result.get("safety", {}).items():
        if b == "qp":
            echo(
                f"  QP per follower ({row['followers']} followers, {row['filtered_fraction']:.0%} filtered): compiled "
                f"{row['compiled_us']:.2f} us, Clarabel {row['clarabel_us']:.0f} us"
            )
            continue
        cells = "  ".join(
            f"{name} {_fmt(r['agent_steps_per_s'])} ({r['overhead_over_law']:+.0%})" for name, r in row.items()
        )
        echo(f"  B = {b:>4}: {cells}")
    if mpe:
        echo(
            f"\nMPE2 {mpe['env']} (7 agents), timed in turn with formation_v0 ({rounds} rounds): "
            f"{mpe['agent_steps_per_s']:.4g} agent-steps/s against {mpe['ours_agent_steps_per_s']:.4g}; "
            f"formation_v0 is {mpe['ratio']:.1f}x per agent-step ({mpe['ratio_min']:.1f}-{mpe['ratio_max']:.1f}x)"
        )
    for peer, label in (("mpe2", "MPE2"), ("vmas", "VMAS")) if peers else ():
        if peer in broken:
            echo(f"\n{broken[peer]}")
        elif not (mpe if peer == "mpe2" else vmas_rows):
            echo(f"\n{label} not installed: pip install 'quadform-env[bench]' to compare")
    if out is not None:
        path = bench_path(out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=2) + "\n")
        echo(f"\nwrote {path}")
    return result


def echo_physics(rows: dict, peak: dict | None, echo=print) -> None:
    """Print the ``physics`` section: per size the float64 kernel (its flop rate and fraction of
    the float64 peak), the float32 lanes (their speed-up and fraction of the float32 peak) and
    the numpy reference."""
    head = f"{'quadrotors':>12} {'kernel':>10} {'numpy':>10}"
    if peak:
        head += f" {'GFLOP/s':>8} {'of peak':>8}   {'float32':>10} {'speed-up':>8} {'of peak':>8}"
    echo(head)
    for count, row in rows.items():
        line = f"{count:>12} {_fmt(row.get('kernel')):>10} {_fmt(row.get('numpy')):>10}"
        if peak:
            line += f" {row['flop_rate'] / 1e9:>8.3g} {row['of_peak']:>8.0%}   {_fmt(row['kernel_float32']):>10}"
            line += f" {row['kernel_float32'] / row['kernel']:>7.2f}x {row['of_peak_float32']:>8.0%}"
        echo(line)
    if peak:
        echo(
            f"  {peak['flops_per_agent_substep']} flops per agent-substep in float64, "
            f"{peak['flops_per_agent_substep_float32']} in float32 (counted); machine peak of a vectorised FMA loop, "
            f"same compiler: {peak['serial'] / 1e9:.3g} GFLOP/s on 1 thread (rows below {PARALLEL_THRESHOLD} "
            f"quadrotors), {peak['threaded'] / 1e9:.3g} GFLOP/s on {peak['threads']} threads; in float32 "
            f"{peak['serial_float32'] / 1e9:.3g} and {peak['threaded_float32'] / 1e9:.3g} GFLOP/s"
        )
        turn = peak.get("in_turn")
        if turn:
            echo(
                f"  timed in turn with the FMA loop ({turn['rounds']} rounds), the float64 kernel at "
                f"{turn['quadrotors']} quadrotors: {turn['of_peak']:.0%} of the peak "
                f"({turn['of_peak_min']:.0%}-{turn['of_peak_max']:.0%} over the rounds)"
            )


def bench_path(out) -> Path:
    """The file ``bench`` writes for ``--out``: ``out`` itself if it ends in .json, else
    ``out/bench.json``."""
    out = Path(out)
    return out if out.suffix.lower() == ".json" else out / "bench.json"


def echo_render(row: dict, echo=print) -> None:
    """Print the ``render`` section."""
    width, height = row["size"]
    encoders = ", ".join(
        f"{name} {row[f'{name}_frames_per_s']:.4g}" if row[f"{name}_frames_per_s"] else f"{name} - (no video extra)"
        for name in ("gif", "mp4")
    )
    echo(
        f"\nrender, paper team ({row['followers']} followers and the leader), {width}x{height} rgb_array, headless: "
        f"{row['frames_per_s']:.4g} frames/s; env.step + env.render(): {row['env_step_render_per_s']:.4g}/s; "
        f"streaming to file, frames/s: {encoders}"
    )


def _fmt(value) -> str:
    return "-" if value is None else f"{value:.3g}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="quadform bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="fewer sizes, shorter rounds (under a minute)")
    parser.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS), help="sections to run")
    parser.add_argument("--out", default="quadform_out/bench", help="folder for bench.json (default: %(default)s)")
    args = parser.parse_args(argv)
    progress = lambda line: print(line, file=sys.stderr, flush=True)  # noqa: E731
    run(args.quick, Path(args.out), progress=progress, sections=args.sections)
    return 0


if __name__ == "__main__":
    sys.exit(main())
