"""Throughput of the closed-loop RK4 step: agent-substeps per second against the batch size,
for the compiled kernel (float64, and its float32 lanes) and the numpy reference, and each
kernel's flop rate as a fraction of the machine's peak in its precision, measured in the same
run (:mod:`~quadform_env.benchmarks.flops`).

Run: ``python -m quadform_env.benchmarks.physics [--counts 1 10 100 ...]``.
"""

from __future__ import annotations

import argparse

from .suite import PHYSICS_COUNTS, bench_peak, bench_physics, echo_physics
from .timing import machine_summary


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--counts", type=int, nargs="+", default=list(PHYSICS_COUNTS[:-1]))
    parser.add_argument("--min-time", type=float, default=0.3, help="seconds per timing round")
    args = parser.parse_args(argv)
    print(f"# python -m quadform_env.benchmarks.physics --counts {' '.join(map(str, args.counts))}")
    print(f"# {machine_summary()}")
    rows = bench_physics(args.counts, args.min_time)
    peak = bench_peak(rows) if all("kernel" in row for row in rows.values()) else None
    print("agent-substeps/s")
    echo_physics(rows, peak)


if __name__ == "__main__":
    main()
