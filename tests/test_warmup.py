"""A first run that says it is compiling, and ``quadform warmup``.

Every process here runs with ``NUMBA_CACHE_DIR`` set to a fresh temporary folder, so what it
compiles and loads is known. Compiling the environment step from an empty cache takes 15-30 s
on 2 cores: the module compiles it twice in all (once through a first step with float32
observations, once through ``quadform warmup`` with float64 ones), and the full warm-up plan is
tested by its list, not by compiling it.
"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("numba")

from quadform_env import _compile_lock, _first_compile, cli, warmup

ROOT = Path(__file__).resolve().parents[1]

#: A user's first step; prints its time [s], numba's cache hits and misses of the step and of
#: each function the compile worker builds for it, and a digest of 20 more steps' observations,
#: rewards and final states (seeded random actions).
FIRST_STEP = """
import hashlib, json, time
start = time.perf_counter()
import numpy as np, gymnasium, quadform_env
env = gymnasium.make("quadform/Formation-v0")
env.reset(seed=0)
env.step(np.zeros(env.action_space.shape, dtype=np.float32))
seconds = time.perf_counter() - start
rng, digest = np.random.default_rng(1), hashlib.sha256()
for _ in range(20):
    obs, reward, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    digest.update(obs.tobytes())
    digest.update(np.float64(reward).tobytes())
digest.update(env.unwrapped.task.team.arrays.state.tobytes())
from quadform_env.sim.engine import fused_step_nominal, prepare_teams
from quadform_env.sim.stages import health, observations, outputs
stats = fused_step_nominal.serial.stats
worker = (prepare_teams, health.health_teams, observations.observe_teams, outputs.outputs_within_teams)
print(json.dumps({"seconds": seconds, "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values()),
                  "worker_misses": [sum(d.stats.cache_misses.values()) for d in worker],
                  "worker_hits": [sum(d.stats.cache_hits.values()) for d in worker],
                  "digest": digest.hexdigest()}))
"""

#: The physics RK4 kernel on float64 states (and float32 ones with ``both``); prints numba's
#: cache misses of each variant it called.
PHYSICS_STEP = """
import json, sys
import numpy as np
from quadform_env.physics import QuadrotorParams
from quadform_env.physics.kernel import rk4, rk4_float32, step_kernel
dtypes = (np.float64, np.float32) if sys.argv[1] == "both" else (np.float64,)
for dtype in dtypes:
    step_kernel(np.zeros((2, 14), dtype=dtype), np.zeros((2, 4), dtype=dtype), 0.01, QuadrotorParams())
print(json.dumps([sum(k.serial.stats.cache_misses.values()) for k in (rk4, rk4_float32)]))
"""

NOMINAL_WARMUP = [
    "warmup", "--worlds", "nominal", "--forms", "serial", "--observations", "float64", "--no-physics", "--no-safety",
]  # fmt: skip


def _environment(cache, quiet=None) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    for name in (_first_compile.QUIET_VARIABLE, "QUADFORM_DISABLE_NUMBA", "QUADFORM_DEBUG"):
        env.pop(name, None)
    if quiet is not None:
        env[_first_compile.QUIET_VARIABLE] = quiet
    return env


def _python(args, cache, quiet=None, timeout=300):
    """Run ``python args`` in the repository (its code imported) with ``cache`` as numba's cache."""
    run = subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, cwd=ROOT, env=_environment(cache, quiet),
        timeout=timeout, check=False,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    return run


def _started(args, cache) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
        env=_environment(cache),
    )  # fmt: skip


def _finished(process: subprocess.Popen, timeout=300) -> subprocess.CompletedProcess:
    stdout, stderr = process.communicate(timeout=timeout)
    assert process.returncode == 0, stderr[-3000:]
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


def _held_lock(cache: Path, timeout=120.0) -> Path:
    """The compile lock file that a process holds in ``cache``, once one does."""
    import fcntl
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for path in cache.rglob(f"{_compile_lock.LOCK_PREFIX}*.lock"):
            with open(path) as handle:
                try:
                    fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    return path
                fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
        time.sleep(0.05)
    raise AssertionError("no process took a compile lock")


def _notices(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith(_first_compile.PREFIX)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """In one fresh cache: a first step (float32 observations: compiles everything it calls),
    a process that starts while the first compiles (waits, then loads), then in turn a second
    process's first step (loads), a warm-up of the nominal serial step with float64 observations
    (compiles that form), and the same warm-up again (loads)."""
    cache = tmp_path_factory.mktemp("numba_cache")
    first = _started(["-c", FIRST_STEP], cache)
    lock = _held_lock(cache)
    concurrent = _started(["-c", FIRST_STEP], cache)
    first, concurrent = _finished(first), _finished(concurrent)
    second = _python(["-c", FIRST_STEP], cache)
    return {
        "cache": cache,
        "first": first,
        "lock": lock,
        "concurrent": concurrent,
        "second": second,
        "warmup": _python(["-m", "quadform_env.cli", *NOMINAL_WARMUP, "--no-progress"], cache),
        "warmup_again": _python(["-m", "quadform_env.cli", *NOMINAL_WARMUP, "--no-progress"], cache),
    }


def test_the_first_compile_prints_one_line_on_stderr_that_names_the_cache(runs):
    first = runs["first"]
    result = json.loads(first.stdout)  # stdout holds the script's output only
    assert result["misses"] >= 1 and result["hits"] == 0  # numba did compile the step
    notices = _notices(first.stderr)
    assert len(notices) == 1, first.stderr
    line = notices[0]
    assert "the environment step (the nominal world; serial)" in line
    assert "once per machine" in line and _first_compile.STEP_COMPILE_SECONDS["nominal", "serial"] in line
    assert f"{runs['cache']} (NUMBA_CACHE_DIR)" in line
    assert "quadform warmup" in line and "QUADFORM_QUIET_COMPILE=1" in line
    assert _first_compile.PREFIX not in first.stdout


def test_the_first_step_loads_what_the_compile_worker_built(runs):
    """The nominal step's first compile from an empty cache finds every function of the compile
    worker in the cache, none compiled in the process (the worker's argument types are those of
    the step's calls)."""
    first = json.loads(runs["first"].stdout)
    assert first["worker_misses"] == [0] * 4 and min(first["worker_hits"]) == 1, first


def test_a_compiling_process_and_one_loading_the_cache_agree_to_the_bit(runs):
    """The first process compiled the step into an empty cache, the second loaded it: their
    next 20 steps agree to the bit. The two called different copies of the kernel's inner
    functions (whose multiply–adds fuse differently) and differed from the second step on,
    before :func:`~quadform_env.physics.kernel.load_inner_functions` (up to 7e-15 after 80
    steps of 64 teams)."""
    first, second = json.loads(runs["first"].stdout), json.loads(runs["second"].stdout)
    assert first["misses"] >= 1 and second["misses"] == 0  # compiled, then loaded
    assert first["digest"] == second["digest"]


def test_a_process_that_starts_during_the_compile_waits_for_it_and_loads_the_step(runs):
    """Two processes' first steps at once: the second waits on the first's lock, says so in one
    line, and loads what the first compiled (numba's own account: no compile of the step), with
    the same numbers; the lock is free again when both are done."""
    import fcntl

    first, concurrent = json.loads(runs["first"].stdout), json.loads(runs["concurrent"].stdout)
    assert first["misses"] >= 1
    assert concurrent["misses"] == 0 and concurrent["hits"] >= 1
    (line,) = _notices(runs["concurrent"].stderr)
    assert "in another process" in line and str(runs["cache"]) in line, line
    assert concurrent["digest"] == first["digest"]
    with open(runs["lock"]) as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)  # raises while held


def test_a_process_that_holds_the_step_takes_no_lock_for_another_team():
    """A new team whose step this process already holds waits for nobody (another process may be
    compiling the same form); before the first call there is a lock to take, in numba's cache
    folder of the kernel."""
    import numpy as np

    from quadform_env.sim import engine
    from quadform_env.task.config import build_task

    task = build_task(batch_size=2)
    team = task.team
    args = engine._team_arguments(team, team.no_actions, 0, True, team.no_observations, False)
    kernel = engine.fused_step_nominal.pick(0)
    if not any(tuple(t[:9]) == tuple(map(kernel.typeof_pyval, args)) for t in kernel.overloads):
        path = _compile_lock.lock_path(kernel, args, "the nominal step")
        assert os.path.basename(path).startswith(_compile_lock.LOCK_PREFIX)
        assert os.path.dirname(path) == kernel._cache.cache_path
    task.reset(0)
    task.step(np.zeros((2, task.num_followers, 4)))
    assert _compile_lock.lock_path(kernel, args, "the nominal step") is None


def test_a_second_process_loads_the_step_from_the_cache_and_says_nothing(runs):
    first, second = json.loads(runs["first"].stdout), json.loads(runs["second"].stdout)
    assert second["misses"] == 0 and second["hits"] >= 1  # numba's own account: loaded, not compiled
    assert _notices(runs["second"].stderr) == []
    assert second["seconds"] < first["seconds"]  # a sanity check only: loading beats compiling


def test_warmup_compiles_what_it_lists_and_names_the_cache(runs):
    run = runs["warmup"]
    lines = run.stdout.splitlines()
    step = [line for line in lines if "nominal world, serial, float64 observations" in line]
    assert len(step) == 1 and re.search(r"  compiled \(\d+\.\d s\)$", step[0]), run.stdout
    assert any("finiteness check of actions" in line for line in lines)
    assert not any("threaded" in line or "float32 observations" in line for line in lines)
    assert lines[-2].startswith("compiled ") and lines[-2].endswith(" in all"), run.stdout
    assert lines[-1] == f"cache: {runs['cache']} (NUMBA_CACHE_DIR)"
    assert _notices(run.stderr) == []  # the warm-up reports on stdout; its own header goes to stderr
    assert run.stderr.startswith("quadform warmup: 2 kernels, up to 60 s each on 2 cores when it compiles")


def test_a_second_warmup_finds_everything_in_the_cache(runs):
    lines = runs["warmup_again"].stdout.splitlines()
    items = lines[:-2]
    assert len(items) == 2 and all(re.search(r"  from the cache \(\d+\.\d s\)$", line) for line in items), lines
    assert lines[-2].startswith("all 2 kernels were in the cache already: nothing compiled")


@pytest.mark.parametrize("quiet", ["1", "0"])
def test_the_quiet_variable_silences_the_line_and_the_line_comes_once(quiet, tmp_path):
    both = quiet == "0"  # two kernels compile: the line still comes once
    run = _python(["-c", PHYSICS_STEP, "both" if both else "one"], tmp_path, quiet=quiet)
    misses = json.loads(run.stdout)
    assert misses[0] >= 1 and (misses[1] >= 1) == both  # numba compiled each kernel called
    notices = _notices(run.stderr)
    if quiet == "1":
        assert notices == [], run.stderr
    else:
        assert len(notices) == 1, run.stderr
        assert "the RK4 kernel of quadform_env.physics (float64, serial)" in notices[0]
        assert f"{tmp_path} (NUMBA_CACHE_DIR)" in notices[0]


def test_the_full_plan_covers_every_form_and_dtype(tmp_path):
    """The nominal world and one world with effects (every world of built-in effects runs its
    step), in both forms and both observation dtypes."""
    items = warmup.plan()
    steps = [item for item in items if item.kind == "env"]
    assert {(i.world, i.form, i.dtype) for i in steps} == {
        (w, f, d) for w in ("nominal", "robust") for f in ("serial", "threaded") for d in ("float32", "float64")
    }
    assert len(steps) == 8
    physics = {(i.form, i.dtype) for i in items if i.kind == "physics"}
    assert physics == {(f, d) for f in ("serial", "threaded") for d in ("float32", "float64")}
    assert items[-2].kind == "safety" and items[-1].kind == "checks" and len(items) == len(steps) + 6
    run = _python(["-m", "quadform_env.cli", "warmup", "--plan"], tmp_path, timeout=120)
    listed = run.stdout.splitlines()
    assert listed[0] == f"quadform warmup would compile {len(items)} kernels:"
    assert listed[1:-1] == [f"  {item.label}" for item in items]
    assert listed[-1] == f"cache: {tmp_path} (NUMBA_CACHE_DIR)"
    assert list(tmp_path.rglob("*.nbi")) == []  # the plan compiles nothing


def test_the_plan_checks_its_names():
    with pytest.raises(ValueError, match=r"unknown worlds \['moon'\]"):
        warmup.plan(worlds=["nominal", "moon"])
    with pytest.raises(TypeError, match="forms must be a list of names"):
        warmup.plan(forms="serial")
    with pytest.raises(ValueError, match="observations must name at least one"):
        warmup.plan(observations=[])
    small = warmup.plan(
        worlds=["wind", "wind"], forms=["threaded"], observations=["float32"], physics=False, safety=False
    )
    assert [item.label for item in small] == [
        "wind world, threaded, float32 observations",
        "finiteness check of actions, float32 and float64",
    ]


def test_the_cli_copies_of_the_warmup_names_are_current():
    assert cli.WARMUP_WORLDS == warmup.WORLDS
    from quadform_env.benchmarks.suite import SECTIONS

    assert cli.BENCH_SECTIONS == SECTIONS
    assert cli.WARMUP_EXTRA_WORLDS == warmup.EXTRA_WORLDS
    assert cli.WARMUP_FORMS == warmup.FORMS
    assert cli.WARMUP_OBSERVATIONS == warmup.OBSERVATION_DTYPES


def test_a_kernel_that_cannot_be_cached_says_every_process_compiles_it():
    from numba import njit

    def identity(x):
        return x

    uncached, cached = njit(cache=False)(identity), njit(cache=True)(identity)
    assert not _first_compile.cacheable(uncached) and _first_compile.cacheable(cached)
    assert "every process compiles it" in _first_compile.notice("a step", "1 s", uncached)
    assert "once per machine" in _first_compile.notice("a step", "1 s", cached)


#: A user's first 20 steps in the robust world (one team: the serial piece form); prints whether
#: a compile worker started, numba's cache hits and misses of each function it builds, and a
#: digest of the last observations.
ROBUST_STEPS = """
import hashlib, json
import numpy as np, gymnasium, quadform_env
from quadform_env import _compile_worker
from quadform_env.disturbances import builtin
from quadform_env.sim.stages import health, links, outputs
started = []
start = _compile_worker.Worker.start
def recorded(self):
    started.append(self.started)
    start(self)
_compile_worker.Worker.start = recorded
env = gymnasium.make("quadform/Formation-v0", disturbances="robust")
obs, _ = env.reset(seed=0)
for _ in range(20):
    obs, *_ = env.step(np.full(env.action_space.shape, 0.1, dtype=np.float32))
items = {d.py_func.__name__: [sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values())]
         for d in (builtin.builtin_before_physics, links.sensors_and_links_teams, links.observe_world_teams,
                   health.health_teams, outputs.outputs_within_teams)}
print(json.dumps({"worker": started[:1] == [False], "items": items,
                  "digest": hashlib.sha256(np.ascontiguousarray(obs).tobytes()).hexdigest()}))
"""


def test_a_worker_process_compiles_part_of_the_first_robust_step_and_the_step_is_the_same(tmp_path):
    """From an empty cache, the first step of a world of effects starts a compile worker, and
    this process loads each function the worker builds from the cache (a hit, no compile: the
    worker's argument types are those of the step's calls); a second process loads the whole
    step from the cache and starts none. Both end 20 steps with the same observations to the
    bit: the machine code this process linked from the worker's libraries is the code it loads
    later."""
    first, second = (json.loads(_python(["-c", ROBUST_STEPS], tmp_path).stdout) for _ in range(2))
    assert first["worker"] and not second["worker"]
    assert first["items"] == {name: [1, 0] for name in first["items"]} and len(first["items"]) == 5
    assert second["items"] == {name: [0, 0] for name in first["items"]}  # inside the cached step
    assert first["digest"] == second["digest"]


#: The worker's protocol on a module of the test's own: an item the worker cannot compile
#: (its types do not fit) and one it can; this process then asks for the second.
WORKER_PROTOCOL = """
import json
from numba import njit, types
import probe
from quadform_env import _compile_worker as ch
items = [ch.Item("probe", "add", (types.unicode_type, types.float64)),
         ch.Item("probe", "add", (types.float64, types.float64))]
with ch.compiling_alongside(items) as worker:
    njit(lambda x: x + 1)(1)  # a compile: the worker starts
    probe.add.compile((types.float64, types.float64))  # waits for the worker, then loads
    finished = sorted(worker.finished) if worker is not None else []
stats = probe.add.stats
print(json.dumps({"finished": finished, "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values()), "sum": probe.add(1.5, 2.0)}))
"""


@pytest.mark.parametrize("worker", ["1", "0"])
def test_the_worker_survives_an_item_it_cannot_compile_and_can_be_turned_off(worker, tmp_path):
    """The worker reports each item done, compiled or not, and goes on; the caller loads what it
    built (a cache hit). With ``QUADFORM_COMPILE_WORKER=0`` no worker starts and the caller
    compiles the function itself (a miss), with the same result."""
    from quadform_env import _compile_worker

    (tmp_path / "probe.py").write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef add(x, y):\n    return x + y\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    env[_compile_worker.WORKER_VARIABLE] = worker
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    run = subprocess.run(
        [sys.executable, "-c", WORKER_PROTOCOL], capture_output=True, text=True, cwd=ROOT, env=env, timeout=120
    )
    assert run.returncode == 0, run.stderr[-3000:]
    result = json.loads(run.stdout)
    assert result["sum"] == 3.5
    if worker == "1":
        assert result["finished"] == [0, 1] and (result["hits"], result["misses"]) == (1, 0)
    else:
        assert result["finished"] == [] and (result["hits"], result["misses"]) == (0, 1)


def test_a_worker_that_hangs_is_stopped_and_the_caller_compiles_the_item_itself(tmp_path):
    """A worker that never reports (here its import of the item's module sleeps for a minute)
    is stopped once the caller has waited ``WAIT_SECONDS`` in all, and the caller compiles the
    item itself (a miss): a first step never waits on the worker for longer than that."""
    from quadform_env import _compile_worker

    (tmp_path / "probe.py").write_text(
        "import sys, time\nfrom numba import njit\n\n"
        "if sys.argv[0].endswith('_compile_worker.py'):  # in the worker only\n    time.sleep(60)\n\n"
        "@njit(cache=True)\ndef add(x, y):\n    return x + y\n"
    )
    script = WORKER_PROTOCOL.replace("from quadform_env import _compile_worker as ch\n",
                                     "from quadform_env import _compile_worker as ch\nch.WAIT_SECONDS = 2.0\n"
                                     "import time\nstart = time.perf_counter()\n")  # fmt: skip
    script += "print(time.perf_counter() - start)\n"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    env[_compile_worker.WORKER_VARIABLE] = "1"
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
    assert run.returncode == 0, run.stderr[-3000:]
    lines = run.stdout.splitlines()
    result, seconds = json.loads(lines[0]), float(lines[1])
    assert result["sum"] == 3.5 and result["finished"] == [] and (result["hits"], result["misses"]) == (0, 1)
    assert seconds < 30.0  # 2 s of waiting and a compile, not the worker's minute


def _dispatchers_called_by(dispatcher):
    """The numba dispatchers a compiled function names (its globals and closure cells)."""
    from numba.core.dispatcher import Dispatcher

    function = dispatcher.py_func
    cells = [cell.cell_contents for cell in function.__closure__ or ()]
    named = [function.__globals__.get(name) for name in function.__code__.co_names] + cells
    return [obj for obj in named if isinstance(obj, Dispatcher)]


@pytest.mark.parametrize("world", [None, "robust"], ids=["nominal", "robust"])
@pytest.mark.parametrize("threaded", [False, True], ids=["serial", "threaded"])
def test_no_item_of_the_compile_worker_calls_a_fast_math_function_numba_does_not_inline(world, threaded):
    """Each function the worker builds is cached on its own, with the functions it calls linked
    into its library; a process that loads it runs those copies. A fast-math function among
    them that numba does not inline (the lanes, the flat vectors) would round differently there
    from the copy the step's other callers run, so none may be one, at any depth; and each item
    is cached (the worker hands it over through the cache)."""
    import numpy as np

    from quadform_env import _compile_worker
    from quadform_env.sim import engine
    from quadform_env.sim.team import Team
    from quadform_env.task.config import build_scenario

    team = Team(build_scenario("train", **({} if world is None else {"disturbances": world})), 2, backend="numba")
    observations = np.zeros((2, 6, team.layout.size), np.float32)  # (no step: nothing compiles)
    args = engine._team_arguments(team, team.no_actions, 0, True, observations, True)
    items = engine.worker_items(team, args, threaded)
    assert len(items) == (4 if world is None else 5)
    offending, seen = [], set()
    for item in items:
        dispatcher = _compile_worker.dispatcher_of(item)
        assert _first_compile.cacheable(dispatcher), item.name
        stack = [dispatcher]
        while stack:
            called = stack.pop()
            if id(called) in seen:
                continue
            seen.add(id(called))
            options = called.targetoptions
            if options.get("fastmath") and options.get("inline", "never") != "always":
                offending.append(f"{item.name} calls {called.py_func.__qualname__}")
            stack.extend(_dispatchers_called_by(called))
    assert not offending, offending


def test_the_worker_imports_the_sources_this_process_imported(monkeypatch):
    """A process that imported ``quadform_env`` from its working directory (a source checkout run
    from its folder: the path's first entry, which ``python -P`` leaves out) starts the worker
    with that folder first on ``PYTHONPATH``, so that the worker compiles the same sources (its
    cache entries are named after their files); a process whose path lists the folder later
    (an installed copy) leaves ``PYTHONPATH`` as it is."""
    import os
    import sys

    import quadform_env
    from quadform_env._compile_worker import worker_environment

    root = os.path.dirname(os.path.dirname(os.path.abspath(quadform_env.__file__)))
    monkeypatch.setenv("PYTHONPATH", "/elsewhere")
    monkeypatch.setattr(sys, "path", [root, "/some/site-packages"])
    assert worker_environment()["PYTHONPATH"] == root + os.pathsep + "/elsewhere"
    monkeypatch.setattr(sys, "path", ["", "/some/site-packages", root])
    assert worker_environment()["PYTHONPATH"] == "/elsewhere"


def test_the_concurrent_start_bench_checks_its_count_and_runs_valid_children(capsys):
    """The bench of processes started at once refuses a count below one in one line, and the
    script each child runs is Python that switches the lock off only when asked."""
    from quadform_env.benchmarks import concurrent_start

    with pytest.raises(SystemExit) as exit_info:
        concurrent_start.main(["--processes", "0"])
    assert exit_info.value.code == 2
    assert "--processes must be at least 1, got 0" in capsys.readouterr().err
    compile(concurrent_start.CHILD, "<child>", "exec")
    assert 'if sys.argv[1] == "nolock":\n    lock.fcntl = None' in concurrent_start.CHILD


def test_the_concurrent_start_bench_starts_its_processes_together_in_one_fresh_cache(monkeypatch):
    """``run`` starts every process before it waits for any, hands each the mode and one fresh
    cache folder of its own run, counts the processes that compiled, and says which one failed."""
    from quadform_env.benchmarks import concurrent_start

    started, reports = [], iter([(0.5, 1), (2.0, 0), (1.5, 0)])

    class Child:
        def __init__(self, command, env, **_):
            started.append((command[-1], env["NUMBA_CACHE_DIR"], env["QUADFORM_QUIET_COMPILE"]))
            self.returncode = 0

        def communicate(self):
            assert len(started) == 3  # all started before the first is waited for
            seconds, misses = next(reports)
            return json.dumps({"seconds": seconds, "misses": misses}), ""

    monkeypatch.setattr(concurrent_start.subprocess, "Popen", Child)
    row = concurrent_start.run(3, locked=False)
    assert [mode for mode, _, _ in started] == ["nolock"] * 3
    assert len({cache for _, cache, _ in started}) == 1 and not os.path.exists(started[0][1])  # removed after
    assert row["process_s"] == [0.5, 2.0, 1.5] and row["compiled"] == 1 and row["wall_s"] >= 0.0

    class Failing(Child):
        def communicate(self):
            self.returncode = 1
            return "", "Traceback: boom"

    started.clear()
    monkeypatch.setattr(concurrent_start.subprocess, "Popen", Failing)
    with pytest.raises(RuntimeError, match="a process failed \\(exit 1\\):\nTraceback: boom"):
        concurrent_start.run(2, locked=True)
    assert [mode for mode, _, _ in started] == ["lock"] * 2
