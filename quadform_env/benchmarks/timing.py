"""Small timing helpers shared by the benchmark scripts."""

from __future__ import annotations

import platform
import time
from collections.abc import Callable


def calls_per_second(fn: Callable[[], object], min_time: float = 0.2, repeats: int = 3) -> float:
    """Median over ``repeats`` rounds of the call rate of ``fn``; each round runs ≥ ``min_time`` s."""
    fn()  # warm-up (first-call allocation, compilation)
    rates = []
    for _ in range(repeats):
        calls = 0
        start = time.perf_counter()
        elapsed = 0.0
        while elapsed < min_time:
            fn()
            calls += 1
            elapsed = time.perf_counter() - start
        rates.append(calls / elapsed)
    rates.sort()
    return rates[len(rates) // 2]


def machine_summary() -> str:
    import os

    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
