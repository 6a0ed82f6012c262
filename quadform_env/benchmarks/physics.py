"""Throughput of the closed-loop RK4 step: agent-substeps per second against the batch size,
for the compiled kernel and the numpy reference.

Run: ``python -m quadform_env.benchmarks.physics [--counts 1 10 100 ...]``.
"""

from __future__ import annotations

import argparse

from .suite import PHYSICS_COUNTS, bench_physics
from .timing import machine_summary


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--counts", type=int, nargs="+", default=list(PHYSICS_COUNTS[:-1]))
    parser.add_argument("--min-time", type=float, default=0.3, help="seconds per timing round")
    args = parser.parse_args(argv)
    print(f"# python -m quadform_env.benchmarks.physics --counts {' '.join(map(str, args.counts))}")
    print(f"# {machine_summary()}")
    print(f"{'quadrotors':>12} {'kernel':>16} {'numpy':>16}   (agent-substeps/s)")
    for count, row in bench_physics(args.counts, args.min_time).items():
        kernel, numpy = row.get("kernel"), row.get("numpy")
        print(f"{count:>12} {kernel or float('nan'):>16.3g} {numpy or float('nan'):>16.3g}")


if __name__ == "__main__":
    main()
