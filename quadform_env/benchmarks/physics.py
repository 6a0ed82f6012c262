"""Throughput of the closed-loop RK4 step: agent-substeps per second against the batch size.

Run: ``python -m quadform_env.benchmarks.physics [--counts 1 10 100 ...] [--substeps 1]``.
"""

from __future__ import annotations

import argparse

import numpy as np

from ..physics import QuadrotorParams, hover_state, step
from .timing import calls_per_second, machine_summary

DEFAULT_COUNTS = (1, 10, 100, 1_000, 10_000, 100_000)


def physics_throughput(count: int, substeps: int = 1, step_fn=step, min_time: float = 0.2) -> float:
    """Agent-substeps per second of ``step_fn`` on ``count`` quadrotors near hover."""
    rng = np.random.default_rng(0)
    params = QuadrotorParams()
    state = hover_state(rng.uniform(-10.0, 10.0, (count, 3)), params=params)
    state[:, 8:11] += rng.uniform(-0.2, 0.2, (count, 3))
    r = rng.normal(scale=0.1, size=(count, 4))
    rate = calls_per_second(lambda: step_fn(state, r, 0.01, params, substeps), min_time=min_time)
    return rate * count * substeps


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--counts", type=int, nargs="+", default=list(DEFAULT_COUNTS))
    parser.add_argument("--substeps", type=int, default=1)
    args = parser.parse_args(argv)
    print(
        f"# python -m quadform_env.benchmarks.physics --counts {' '.join(map(str, args.counts))}"
        f" --substeps {args.substeps}"
    )
    print(f"# {machine_summary()}")
    print(f"{'quadrotors':>12} {'agent-substeps/s':>18}")
    for count in args.counts:
        print(f"{count:>12} {physics_throughput(count, args.substeps):>18.3g}")


if __name__ == "__main__":
    main()
