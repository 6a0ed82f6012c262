"""The line a process prints on stderr when it really starts compiling one of quadform's kernels.

A fresh install's first reset compiles the environment's step with numba, once per machine:
10–20 s on a 2-core machine for the nominal world's serial step, 25–45 s for the step that
every world of built-in effects shares (measured from an empty cache, with the compile worker
of :mod:`quadform_env._compile_worker`; see :data:`STEP_COMPILE_SECONDS`), after which every
process loads the machine code from numba's on-disk cache in about a second. So
that the first run does not look hung, the first compilation of a process prints one line on
**stderr** (stdout stays the user's and the command line's JSON), for example::

    quadform: compiling the environment step (the nominal world; serial) with numba, about 10-20 s on
    2 cores; this happens once per machine: later processes load it from the cache in /tmp/cache
    (NUMBA_CACHE_DIR). `quadform warmup` compiles every kernel ahead of time; QUADFORM_QUIET_COMPILE=1
    hides this line.

(one line in the output). It is printed at most once per process, only while an entry point
announced with :func:`announcing` makes its first call, and never when the kernels come from
the cache. ``QUADFORM_QUIET_COMPILE=1`` (any value but empty or ``0``), read at the moment of the
compile, silences it; :func:`silenced` does so for a block of code (``quadform warmup``, which
reports on its own).

**How a compile is told from a cache load.** numba's dispatcher resolves a call with new
argument types in three steps: the overloads already in memory, then the on-disk cache (a hit
counts in ``dispatcher.stats.cache_hits``), and only on a miss it compiles, inside the event
``numba:compile`` of :mod:`numba.core.event` (and counts a ``cache_misses``). A listener for
that event, installed for the duration of the first call (:func:`announcing`), therefore
fires exactly when machine code is being built, at its start, before the seconds are spent;
a process that loads everything from the cache triggers no event and prints nothing. This is
numba's own decision, not a prediction: reading the cache index for the signature beforehand
would repeat numba's checks (source stamp, index key, CPU target) and could disagree with them,
and the ``cache_hits``/``cache_misses`` counters are only known after the call. The listener
sees every compile of the process while it is installed, the inner functions the step calls
included, so the line comes with the first of them.

**Where the cache lives** (:func:`cache_location`): ``NUMBA_CACHE_DIR`` when it is set;
otherwise numba's default, the ``__pycache__`` folders next to the package's sources, or, where
those are not writable, numba's user-wide cache folder (its fallback); read from the
dispatcher's own cache object when one is given, so the line names the folder numba really
uses.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from collections.abc import Callable, Iterator

#: Environment variable that silences the first-compile line (any value but empty or ``0``).
QUIET_VARIABLE = "QUADFORM_QUIET_COMPILE"
#: How long the environment step's first compile takes, by (world, form): the nominal world's
#: step, and the one every world of built-in effects shares, each with the compile worker
#: (:mod:`quadform_env._compile_worker`). The first reset and step from an empty cache on a
#: 2-core machine (Zen 5, wall seconds): the nominal step 10.4–11.8 (three runs; 12.8–15.1
#: without the worker), threaded 17.7; the shared step 27.1–33.5 (five runs; 38.9–50.1 without),
#: threaded 42.2, after which ``robust`` and ``wind`` compiled nothing. A 2-core Zen 3 machine
#: took 1.3–1.8 times as long without the worker (the shared step 46.6–55.6 s).
STEP_COMPILE_SECONDS = {
    ("nominal", "serial"): "10-20 s",
    ("nominal", "threaded"): "15-30 s",
    ("effects", "serial"): "25-45 s",
    ("effects", "threaded"): "35-55 s",
}
#: The same for the standalone RK4 kernel of :mod:`quadform_env.physics` (``step_kernel``).
KERNEL_COMPILE_SECONDS = "5-10 s"
#: Start of the line (tests and users can look for it).
PREFIX = "quadform: compiling "

_lock = threading.Lock()
_state = {"announced": False, "silenced": 0}


def quiet() -> bool:
    """Whether :data:`QUIET_VARIABLE` asks for silence."""
    return os.environ.get(QUIET_VARIABLE, "") not in ("", "0")


def cache_location(dispatcher=None) -> str:
    """Where numba keeps the compiled kernels, in words: ``NUMBA_CACHE_DIR``'s folder when set,
    else the folder of ``dispatcher``'s cache (numba's in-tree ``__pycache__`` or its user-wide
    fallback), else the package's ``__pycache__`` folders."""
    try:
        from numba.core import config
    except ImportError:
        return "nowhere (numba is not installed)"
    if config.CACHE_DIR:
        return f"{config.CACHE_DIR} (NUMBA_CACHE_DIR)"
    cache = getattr(dispatcher, "_cache", None)
    path = getattr(cache, "cache_path", None)
    if path is None:
        package = os.path.dirname(os.path.abspath(__file__))
        return f"the __pycache__ folders under {package} (set NUMBA_CACHE_DIR to move it)"
    locator = type(getattr(getattr(cache, "_impl", None), "locator", None)).__name__
    if locator.startswith("InTree"):
        package = os.path.dirname(os.path.abspath(__file__))
        return f"the __pycache__ folders under {package}, next to the sources (set NUMBA_CACHE_DIR to move it)"
    return f"{path} (numba's user-wide cache; set NUMBA_CACHE_DIR to move it)"


def cacheable(dispatcher) -> bool:
    """Whether ``dispatcher`` keeps its machine code on disk (``cache=True``)."""
    return getattr(getattr(dispatcher, "_cache", None), "cache_path", None) is not None  # numba's NullCache: None


def notice(what: str, seconds: str, dispatcher=None) -> str:
    """The first-compile line for ``what``, which takes about ``seconds`` on 2 cores."""
    if dispatcher is not None and not cacheable(dispatcher):
        return (
            f"{PREFIX}{what} with numba, about {seconds} on 2 cores; it cannot be cached (a registered effect "
            f"asks for cache=False), so every process compiles it. {QUIET_VARIABLE}=1 hides this line."
        )
    return (
        f"{PREFIX}{what} with numba, about {seconds} on 2 cores; this happens once per machine: later processes "
        f"load it from the cache in {cache_location(dispatcher)}. `quadform warmup` compiles every kernel ahead "
        f"of time; {QUIET_VARIABLE}=1 hides this line."
    )


def print_once(describe: Callable[[], str]) -> None:
    """Print ``describe()`` on stderr unless this process printed its line, or is silenced."""
    with _lock:
        if _state["announced"] or _state["silenced"] or quiet():
            return
        _state["announced"] = True
    print(describe(), file=sys.stderr, flush=True)


@contextlib.contextmanager
def listening(on_start: Callable[[object], None]) -> Iterator[None]:
    """Call ``on_start(event)`` at the start of every compilation numba performs in the block
    (the event ``numba:compile``; none when a kernel is loaded from the cache)."""
    try:
        from numba.core import event
    except ImportError:  # no numba: nothing compiles
        yield
        return

    class _Listener(event.Listener):
        def on_start(self, event_):
            on_start(event_)

        def on_end(self, event_):
            pass

    with event.install_listener("numba:compile", _Listener()):
        yield


@contextlib.contextmanager
def announcing(what: Callable[[], str] | str, seconds: str, dispatcher=None) -> Iterator[None]:
    """Print the first-compile line (:func:`notice`) if numba starts compiling in the block and
    this process has not printed it yet; ``what`` names the kernel (a callable is asked only
    when the line is printed); ``dispatcher``: the kernel called, whose cache is named."""
    if _state["announced"]:
        yield
        return

    def describe() -> str:
        return notice(what() if callable(what) else what, seconds, dispatcher)

    with listening(lambda event_: print_once(describe)):
        yield


@contextlib.contextmanager
def silenced() -> Iterator[None]:
    """No first-compile line while in the block (for code that reports compiles itself)."""
    with _lock:
        _state["silenced"] += 1
    try:
        yield
    finally:
        with _lock:
            _state["silenced"] -= 1


class CompileCounter:
    """How many compilations numba started within :meth:`counting` (0: all came from a cache)."""

    def __init__(self) -> None:
        self.compilations = 0

    @contextlib.contextmanager
    def counting(self) -> Iterator[CompileCounter]:
        def count(event_) -> None:
            self.compilations += 1

        with listening(count):
            yield self


__all__ = [
    "KERNEL_COMPILE_SECONDS",
    "PREFIX",
    "QUIET_VARIABLE",
    "STEP_COMPILE_SECONDS",
    "CompileCounter",
    "announcing",
    "cache_location",
    "cacheable",
    "listening",
    "notice",
    "print_once",
    "quiet",
    "silenced",
]
