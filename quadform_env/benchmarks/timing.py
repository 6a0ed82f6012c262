"""Small timing helpers shared by the benchmark scripts."""

from __future__ import annotations

import time
from collections.abc import Callable

# the machine line lives with the results files' provenance; the benches import it from here too
from quadform_env.provenance import cpu_description, machine_summary  # noqa: F401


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


def rates_in_turn(
    calls: dict[str, Callable[[], object]], min_time: float = 0.2, rounds: int = 5
) -> dict[str, list[float]]:
    """Call rates of each function of ``calls``, timed in turn: in each of ``rounds`` rounds
    every function runs for ≥ ``min_time`` s, in the order of ``calls`` and reversed every other
    round, so that the rates of one round saw the machine in the same state (a shared machine's
    load moves over minutes; a ratio of two rates timed minutes apart moves with it).

    Returns ``{name: [rate of round 1, …]}`` [calls/s]; each function is called once before
    the first round (first-call allocation, compilation)."""
    if rounds < 1:
        raise ValueError(f"rounds must be at least 1, got {rounds}")
    for fn in calls.values():
        fn()
    names = list(calls)
    rates: dict[str, list[float]] = {name: [] for name in names}
    for k in range(rounds):
        for name in names if k % 2 == 0 else names[::-1]:
            fn, calls_made = calls[name], 0
            start = time.perf_counter()
            while True:  # at least one call
                fn()
                calls_made += 1
                elapsed = time.perf_counter() - start
                if elapsed >= min_time:
                    break
            rates[name].append(calls_made / elapsed)
    return rates


def median(values) -> float:
    """The median of ``values`` (the mean of the middle two for an even count)."""
    ordered = sorted(values)
    middle = len(ordered) // 2
    return float(ordered[middle]) if len(ordered) % 2 else 0.5 * (ordered[middle - 1] + ordered[middle])
