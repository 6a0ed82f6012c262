"""Throughput of the closed-loop RK4 step: agent-substeps per second against the batch size,
for the compiled kernel and the numpy reference, and the kernel's flop rate as a fraction of
the machine's peak measured in the same run (:mod:`~quadform_env.benchmarks.flops`).

Run: ``python -m quadform_env.benchmarks.physics [--counts 1 10 100 ...]``.
"""

from __future__ import annotations

import argparse

from .suite import PHYSICS_COUNTS, bench_peak, bench_physics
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
    print(
        f"{'quadrotors':>12} {'kernel':>16} {'numpy':>16}   (agent-substeps/s)"
        + (f" {'GFLOP/s':>9} {'of peak':>8}" if peak else "")
    )
    for count, row in rows.items():
        kernel, numpy = row.get("kernel"), row.get("numpy")
        line = f"{count:>12} {kernel or float('nan'):>16.3g} {numpy or float('nan'):>16.3g}"
        if peak:
            line += f"{'':>22} {row['flop_rate'] / 1e9:>9.3g} {row['of_peak']:>8.0%}"
        print(line)
    if peak:
        print(
            f"# {peak['flops_per_agent_substep']} flops per agent-substep; FMA peak {peak['serial'] / 1e9:.3g} GFLOP/s "
            f"on 1 thread, {peak['threaded'] / 1e9:.3g} GFLOP/s on {peak['threads']}"
        )


if __name__ == "__main__":
    main()
