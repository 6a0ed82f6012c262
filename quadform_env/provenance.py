"""Where a results file came from: the command that wrote it, the machine and the date.

Every command that writes a results JSON (``quadform demo``, ``bench``, ``references``,
``robustness``, ``python -m training.leaderboard``, the fuzz script) stores these three keys at
the top level of its file, so that a table generated from the file (``docs/generate.py``) can
name them.
"""

from __future__ import annotations

import datetime
import os
import platform


def utc_now() -> str:
    """The current time in UTC, ISO 8601 to the second: ``2026-12-23T20:05:00Z``."""
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def cpu_description(cpuinfo: str | None = None) -> str:
    """The processor as Linux names it (``/proc/cpuinfo``: model name, family and model, which
    tell CPU generations apart where a virtual machine's name does not: an "AMD EPYC" of family
    23 is Zen 1, of family 25 Zen 3, whose floating-point units are twice as wide); ``""``
    elsewhere."""
    if cpuinfo is None:
        try:
            with open("/proc/cpuinfo", encoding="utf-8") as file:
                cpuinfo = file.read()
        except OSError:
            return ""
    fields: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        if not line.strip():
            break  # the first processor's block
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    name = fields.get("model name", "")
    if name and "cpu family" in fields and "model" in fields:
        name += f" (family {fields['cpu family']}, model {fields['model']})"
    return name


def machine_summary() -> str:
    """The machine in one line: processor, CPU (:func:`cpu_description`), cores, Python."""
    cpu = cpu_description()
    return (
        f"{platform.processor() or platform.machine()}{', ' + cpu if cpu else ''}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}"
    )


def provenance(command: str) -> dict:
    """``{"command": command, "machine": <processor, CPU, cores, Python>, "date": <UTC now>}``."""
    if not isinstance(command, str) or not command.strip():
        raise ValueError(f"provenance needs the command that produced the results, got {command!r}")
    return {"command": command, "machine": machine_summary(), "date": utc_now()}


__all__ = ["cpu_description", "machine_summary", "provenance", "utc_now"]
