"""Where a results file came from: the command that wrote it, the machine and the date.

Every command that writes a results JSON (``quadform demo``, ``bench``, ``references``,
``robustness``, ``python -m training.leaderboard``, the fuzz script) stores these three keys at
the top level of its file, so that a table generated from the file (``docs/generate.py``) can
name them.
"""

from __future__ import annotations

import datetime


def utc_now() -> str:
    """The current time in UTC, ISO 8601 to the second: ``2026-12-23T20:05:00Z``."""
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def provenance(command: str) -> dict:
    """``{"command": command, "machine": <processor, CPU, cores, Python>, "date": <UTC now>}``."""
    from quadform_env.benchmarks.timing import machine_summary

    if not isinstance(command, str) or not command.strip():
        raise ValueError(f"provenance needs the command that produced the results, got {command!r}")
    return {"command": command, "machine": machine_summary(), "date": utc_now()}


__all__ = ["provenance", "utc_now"]
