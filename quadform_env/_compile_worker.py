"""A second process that compiles part of the environment step while this one compiles the rest.

numba compiles on one thread. The first call of the step of a world of built-in effects compiles
the fused step and the forty functions it calls, 35–50 s on one core of a 2-core machine (about
half in numba's typing and lowering, in Python, half in LLVM), while the other core idles. numba
builds every function a step calls into a library of its own before the step that links it, and
caches each function marked ``cache=True`` by its argument types. So the work splits: a worker
process (``python -m quadform_env._compile_worker``) compiles a list of such functions with the
argument types the step will call them with (:class:`Item`) into numba's on-disk cache, while
this process compiles the others; when this process's typing of the step reaches a worker's
function, its dispatcher finds it in the cache, waiting for the worker where it is not done yet.
The step itself is then compiled here as without the worker, from the same libraries.

**When.** :func:`compiling_alongside` starts the worker at the first ``numba:compile`` event
inside its block (numba's own decision that something must be compiled, as for the
first-compile line of :mod:`quadform_env._first_compile`): a process that finds everything in
the cache starts nothing. ``QUADFORM_COMPILE_WORKER=0`` turns it off, and so does a machine
with one core. The worker runs ``python -P`` (Python 3.11 on), so that a folder of the user's
whose modules shadow an installed package's is not on its path, with the folder this process
imported ``quadform_env`` from first on its ``PYTHONPATH`` where this process's path has it only
as its own first entry (a source checkout run from its folder, beside another copy installed):
the worker then compiles the same sources, which this process's cache lookups name
(:func:`worker_environment`).

**Nothing depends on it.** Whatever goes wrong on the worker's side (it cannot start, an item
fails to compile, an item's argument types are not those of the call, it hangs: this process
waits at most :data:`WAIT_SECONDS` in all) costs time only: a function the cache does not hold
when this process needs it is compiled here, as without a worker. A worker still running when
the block ends (it holds only items this process did not wait for) is stopped; numba writes its
cache files whole (a temporary file, then a rename).

**The same machine code.** A function loaded from the cache is the machine code the worker
built, and the bitcode numba links into the step is stored with it: the step is the one this
process would have built alone, and a later process that loads the step from the cache runs the
same code (``tests/test_warmup.py`` compares the three bit for bit).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import queue
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from typing import NamedTuple

#: Environment variable that turns the worker off (``0``); any other value, or none, leaves it on.
WORKER_VARIABLE = "QUADFORM_COMPILE_WORKER"
#: How long [s] this process waits for the worker in all before it stops it and compiles the rest
#: itself (the worker's share takes about 20 s on a 2-core machine).
WAIT_SECONDS = 300.0


class Item(NamedTuple):
    """One function for the worker: the module and the module attribute of its numba dispatcher
    (``cache=True``), and the numba types of the arguments the step calls it with."""

    module: str
    name: str
    signature: tuple


def enabled() -> bool:
    """Whether a first compile may start a worker (see the module docstring)."""
    return os.environ.get(WORKER_VARIABLE, "") != "0" and (os.cpu_count() or 1) > 1


def worker_environment() -> dict:
    """The worker's environment: this process's, with the folder that holds the imported
    ``quadform_env`` first on ``PYTHONPATH`` unless this process's path lists it after its first
    entry (the script's folder or the working directory, which ``-P`` leaves out): a copy of
    the sources other than the one imported here would fill the cache under other names."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    environment = dict(os.environ)
    if root not in {os.path.abspath(entry) for entry in sys.path[1:] if entry}:
        earlier = environment.get("PYTHONPATH")
        environment["PYTHONPATH"] = root + (os.pathsep + earlier if earlier else "")
    return environment


def dispatcher_of(item: Item):
    """The numba dispatcher an :class:`Item` names."""
    return getattr(importlib.import_module(item.module), item.name)


class Worker:
    """The worker process of one block of :func:`compiling_alongside`: started at most once,
    read line by line (each line the index of an item it has finished), stopped at :meth:`stop`."""

    def __init__(self, items: list[Item]) -> None:
        self.items = items
        self.process: subprocess.Popen | None = None
        self.started = False
        self.finished: set[int] = set()
        self.ended = False
        self._lines: queue.Queue = queue.Queue()
        self._deadline = 0.0

    def start(self) -> None:
        """Start the worker with the items (once; a worker that cannot start is left out)."""
        if self.started:
            return
        self.started = True
        flags = ["-P"] if sys.version_info >= (3, 11) else []
        try:
            payload = pickle.dumps(list(self.items))
            self.process = subprocess.Popen(
                [sys.executable, *flags, "-m", __name__],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                env=worker_environment(),
            )
            self.process.stdin.write(payload)
            self.process.stdin.close()
        except Exception:  # optional: this process then compiles everything itself
            self.stop()
            return
        self._deadline = time.monotonic() + WAIT_SECONDS
        threading.Thread(target=self._read, args=(self.process.stdout,), daemon=True).start()

    def _read(self, stream) -> None:
        with stream:  # closed at the end (left to the collector, it warned of an unclosed file)
            for line in stream:
                self._lines.put(line)
        self._lines.put(None)  # the worker ended

    def wait_for(self, index: int) -> bool:
        """Block until the worker has finished item ``index``, ended, or used up the waiting time
        (then it is stopped); whether it had started."""
        if self.process is None:
            return False
        while index not in self.finished and not self.ended:
            try:
                line = self._lines.get(timeout=max(0.0, self._deadline - time.monotonic()))
            except queue.Empty:
                self.stop()
                break
            if line is None:
                self.ended = True
                break
            self.finished.add(int(line))
        return True

    def stop(self) -> None:
        """Stop the worker if it still runs."""
        process, self.process, self.ended = self.process, None, True
        if process is not None:
            if process.poll() is None:
                process.kill()
            process.wait()


@contextlib.contextmanager
def compiling_alongside(items: list[Item]) -> Iterator[Worker | None]:
    """Within the block, the worker compiles ``items`` once numba starts compiling anything, and
    the items' dispatchers wait for it before they compile an item themselves (see the module
    docstring). Nothing happens where the worker is off or ``items`` is empty."""
    if not items or not enabled():
        yield None
        return
    from quadform_env._first_compile import listening

    worker = Worker(items)
    caches: dict[int, tuple] = {}  # one waiting loader per dispatcher: its items by signature
    for index, item in enumerate(items):
        cache = dispatcher_of(item)._cache
        caches.setdefault(id(cache), (cache, {}))[1][tuple(item.signature)] = index
    for cache, indices in caches.values():

        def waiting_load(sig, target_context, load=cache.load_overload, indices=indices):
            found = load(sig, target_context)
            index = indices.get(tuple(sig)) if isinstance(sig, tuple) else None
            if found is None and index is not None and worker.wait_for(index):
                found = load(sig, target_context)
            return found

        cache.load_overload = waiting_load
    try:
        with listening(lambda event_: worker.start()):
            yield worker
    finally:
        for cache, _ in caches.values():  # (another thread's block may have removed it first)
            vars(cache).pop("load_overload", None)
        worker.stop()


def main() -> int:
    """The worker: compile each item read (pickled) from stdin, and print its index when done."""
    items = pickle.load(sys.stdin.buffer)
    for index, item in enumerate(items):
        try:
            dispatcher_of(item).compile(item.signature)
        except Exception:  # the caller compiles what the worker could not
            pass
        print(index, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
