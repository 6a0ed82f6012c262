"""One compile per machine when several processes start at once.

The first step of a fresh machine compiles the environment's step (10–55 s on 2 cores, see
:data:`~quadform_env._first_compile.STEP_COMPILE_SECONDS`) and writes it to numba's on-disk
cache, from which every later process loads it in about a second. Processes that start
*together* (the workers of a ``SubprocVecEnv`` or ``AsyncVectorEnv``, RLlib's env runners, a
test suite's workers) would each find the cache empty and each compile the same machine code,
competing for the same cores: four processes started at once on a 2-core machine took 31.6 s
until the last had made its first step of the nominal world, 10.4 s with this lock (one
compiled, three loaded; :mod:`quadform_env.benchmarks.concurrent_start`).

:func:`first_call` therefore holds a lock file in numba's cache folder, one per kernel and
argument types, while a process makes its first call of that overload. A second process that
asks for the same overload meanwhile waits for the lock, says so on stderr (once, like the
first-compile line; ``QUADFORM_QUIET_COMPILE=1`` hides it), and then loads what the first wrote.
The lock is an advisory ``flock``: the system drops it when its process ends, however it ends,
so a crash never leaves it held. Where there is no ``fcntl`` (Windows), no cache folder, or the
folder is not writable, nothing is locked and each process compiles on its own, as numba does.
A wait longer than :data:`WAIT_LIMIT_S` (a process stuck while holding the lock) gives up
waiting and compiles.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import time
from collections.abc import Callable, Iterator

from quadform_env._first_compile import PREFIX, QUIET_VARIABLE, cache_location, cacheable, print_once

try:
    import fcntl
except ImportError:  # Windows: no advisory locks; every process compiles on its own
    fcntl = None

#: Longest wait [s] for another process's compile before this one compiles itself.
WAIT_LIMIT_S = 600.0
#: Interval [s] between two tries of a held lock.
POLL_S = 0.05
#: Start of the name of every lock file (in numba's cache folder of the kernel).
LOCK_PREFIX = "quadform-compile-"


def lock_path(dispatcher, args: tuple, label: str = "") -> str | None:
    """The lock file of ``dispatcher``'s overload for ``args`` (numba's types of them, the
    first arguments of its signature; ``label`` tells apart overloads whose other arguments
    differ), in the folder numba caches it in; None where it has no cache folder
    (``cache=False``) or this process holds such an overload already (nothing to wait for)."""
    if not cacheable(dispatcher):
        return None
    signature = tuple(dispatcher.typeof_pyval(arg) for arg in args)
    if any(tuple(types[: len(signature)]) == signature for types in dispatcher.overloads):
        return None
    parallel = bool(dispatcher.targetoptions.get("parallel"))
    name = f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__qualname__}"
    key = f"{name}|{parallel}|{label}|{signature}"
    digest = hashlib.sha256(key.encode()).hexdigest()[:20]
    return os.path.join(dispatcher._cache.cache_path, f"{LOCK_PREFIX}{digest}.lock")


def waiting_notice(what: str, dispatcher=None) -> str:
    """The line of a process that waits for another's compile of ``what``."""
    return (
        f"{PREFIX}{what} in another process with numba; waiting for it, then loading it from the cache in "
        f"{cache_location(dispatcher)}. {QUIET_VARIABLE}=1 hides this line."
    )


def _try_lock(handle) -> bool:
    try:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


@contextlib.contextmanager
def first_call(dispatcher, args: tuple, what: Callable[[], str]) -> Iterator[None]:
    """Hold the machine-wide lock of ``dispatcher``'s overload for ``args`` in the block (the
    first call of that overload in this process), waiting for it where another process holds it
    (see the module docstring); ``what`` names the kernel, for the waiting line and the lock."""
    path = lock_path(dispatcher, args, what()) if fcntl is not None else None
    handle = None
    if path is not None:
        with contextlib.suppress(OSError):  # a cache folder this process cannot write: no lock
            os.makedirs(os.path.dirname(path), exist_ok=True)
            handle = open(path, "a")
    if handle is None:
        yield
        return
    try:
        if not _try_lock(handle):
            print_once(lambda: waiting_notice(what(), dispatcher))
            deadline = time.monotonic() + WAIT_LIMIT_S
            while not _try_lock(handle) and time.monotonic() < deadline:
                time.sleep(POLL_S)
        yield
    finally:
        handle.close()  # (closing the file releases the lock)


__all__ = ["LOCK_PREFIX", "WAIT_LIMIT_S", "first_call", "lock_path", "waiting_notice"]
