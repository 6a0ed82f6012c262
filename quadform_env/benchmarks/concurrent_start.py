"""First steps of several processes started at once on an empty cache: with the compile lock
(:mod:`quadform_env._compile_lock`: one compiles, the others wait and load) and without it
(each compiles its own copy), one after the other.

Each run makes a fresh ``NUMBA_CACHE_DIR``, starts ``processes`` Python processes together,
each of which imports quadform_env, makes ``gymnasium.make("quadform/Formation-v0")``, resets
it and takes one step (the nominal world's serial step), and reports its own seconds and
numba's cache misses of the step. The figure is the wall time until the last process has
stepped. Without the lock, the children run with the lock switched off in their own process
(the module's ``fcntl`` set to None), the rest unchanged.

Run: ``python -m quadform_env.benchmarks.concurrent_start [--processes 4] [--out F.json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .timing import machine_summary

#: What each process runs; ``sys.argv[1]`` is ``lock`` or ``nolock``.
CHILD = """
import json, sys, time
start = time.perf_counter()
import numpy as np, gymnasium, quadform_env
import quadform_env._compile_lock as lock
if sys.argv[1] == "nolock":
    lock.fcntl = None
env = gymnasium.make("quadform/Formation-v0")
env.reset(seed=0)
env.step(np.zeros(env.action_space.shape, dtype=np.float32))
from quadform_env.sim.engine import fused_step_nominal
print(json.dumps({"seconds": time.perf_counter() - start,
                  "misses": sum(fused_step_nominal.serial.stats.cache_misses.values())}))
"""


def run(processes: int, locked: bool) -> dict:
    """Wall time [s] until the last of ``processes`` processes started at once has stepped, each
    one's seconds, and how many compiled the step (numba's cache misses)."""
    with tempfile.TemporaryDirectory(prefix="quadform-concurrent-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, QUADFORM_QUIET_COMPILE="1")
        mode = "lock" if locked else "nolock"
        start = time.perf_counter()
        command = [sys.executable, "-c", CHILD, mode]
        pipes = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True, "env": env}
        children = [subprocess.Popen(command, **pipes) for _ in range(processes)]
        reports = []
        for child in children:
            stdout, stderr = child.communicate()
            if child.returncode != 0:
                raise RuntimeError(f"a process failed (exit {child.returncode}):\n{stderr[-2000:]}")
            reports.append(json.loads(stdout))
        wall = time.perf_counter() - start
    return {
        "wall_s": wall,
        "process_s": [report["seconds"] for report in reports],
        "compiled": sum(1 for report in reports if report["misses"] > 0),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--processes", type=int, default=4, help="processes started at once (default 4)")
    parser.add_argument("--out", type=Path, help="write the rows as JSON here")
    args = parser.parse_args(argv)
    if args.processes < 1:
        parser.error(f"--processes must be at least 1, got {args.processes}")
    command = "python -m quadform_env.benchmarks.concurrent_start " + " ".join(argv or sys.argv[1:])
    print(f"# {command.strip()}")
    print(f"# {machine_summary()}")
    rows = {}
    for name, locked in (("lock", True), ("no lock", False)):
        row = rows[name] = run(args.processes, locked)
        each = ", ".join(f"{s:.1f}" for s in row["process_s"])
        print(f"{name:>8}: {row['wall_s']:.1f} s until the last of {args.processes} had stepped ({each} s each); "
              f"{row['compiled']} compiled the step")  # fmt: skip
    if args.out:
        args.out.write_text(json.dumps({"command": command.strip(), "machine": machine_summary(), "rows": rows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
