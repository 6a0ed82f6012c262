"""numba, or a stand-in when it is missing, and the one way every compiled kernel is batched.

Why numba: it compiles scalar Python to machine code, caches it on disk (``cache=True``:
compiled once per machine, then loaded in ~0.1 s), is well kept, ships wheels wherever numpy
does, and needs no build step in the package. If numba is missing (or
``QUADFORM_DISABLE_NUMBA=1``), :data:`AVAILABLE` is False and every caller uses the numpy
reference instead.

**Serial and parallel from one body.** A batched kernel is written once, as a function of
``loop`` (``range`` or ``prange``) that returns the compiled function: :func:`batched` builds
the serial and the threaded variant from it. numba's on-disk cache keys a function by its
name, its bytecode and the values it closes over, so the two variants differ in the key (the
``loop`` they close over) and never load each other's machine code. Threads are used only
above :data:`PARALLEL_THRESHOLD` quadrotors per call, so a small environment never wakes
numba's thread pool (nor pays its spin-waiting when the other core is busy).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

#: Quadrotors per call above which batched kernels run on all cores.
PARALLEL_THRESHOLD = 600
#: Options of a compiled function that only compiled code calls (the fused step's stages and
#: the kernels' inner functions): numba builds no Python or C entry point for it, whose code
#: would unbox each of a team's arrays from Python objects. Without them the first step of a
#: fresh install compiled in 0.90 of the time (22.6 s against 25.2 s, the means of three
#: fresh-cache runs each, alternating, on a 2-core machine); the function cannot be called
#: from Python.
COMPILED_ONLY = {"no_cpython_wrapper": True, "no_cfunc_wrapper": True}

try:  # pragma: no cover - whichever branch this machine takes
    if os.environ.get("QUADFORM_DISABLE_NUMBA", "") not in ("", "0"):
        raise ImportError("disabled by QUADFORM_DISABLE_NUMBA")
    from numba import literal_unroll, njit, prange

    AVAILABLE = True
except ImportError:  # pragma: no cover
    AVAILABLE = False

    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda fn: fn

    prange = range

    def literal_unroll(items):
        return items


class Batched(NamedTuple):
    """The serial and the threaded variant of one batched kernel."""

    serial: Callable
    parallel: Callable

    def pick(self, quadrotors: int) -> Callable:
        """The variant for a call that advances ``quadrotors`` quadrotors."""
        return self.parallel if quadrotors >= PARALLEL_THRESHOLD else self.serial


def batched(factory: Callable[[object, bool], Callable]) -> Batched:
    """Both variants of a kernel written as ``factory(loop, parallel)`` (see the module docstring)."""
    return Batched(factory(range, False), factory(prange, True))


def source_digest(*folders: str) -> str:
    """SHA-256 of the Python sources under ``folders`` (relative to the package).

    numba's cache checks only the timestamp of the file that holds a cached function, not of
    the functions it calls. A kernel that calls stages from other files closes over this
    digest, so that any change in those files changes its cache key and recompiles it; so does
    each stage cached on its own (those the compile worker builds), and the other stages are
    not cached.
    """
    root = Path(__file__).parent
    digest = hashlib.sha256()
    for folder in folders:
        for path in sorted((root / folder).rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


#: Digest of the sources the fused step compiles in: closed over by the fused step and by the
#: stages cached on their own for the compile worker (:mod:`quadform_env._compile_worker`).
STEP_SOURCES = source_digest("physics", "control", "sim", "disturbances")

__all__ = [
    "AVAILABLE",
    "COMPILED_ONLY",
    "PARALLEL_THRESHOLD",
    "STEP_SOURCES",
    "Batched",
    "batched",
    "literal_unroll",
    "njit",
    "prange",
    "source_digest",
]
