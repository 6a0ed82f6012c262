"""Argument checks shared by the modules, each raising an error that names the argument.

Numbers are validated, never coerced: a count is a Python or numpy integer (not a bool, a
float or a string), a real number is finite. Sizes that cannot fit in memory are refused
from an estimate before anything is allocated (:func:`check_memory`).
"""

from __future__ import annotations

import math
import numbers
import os

#: Fraction of the machine's physical memory that one estimated allocation may take.
MEMORY_FRACTION = 0.5


def _kind(value) -> str:
    return type(value).__name__


def check_count(value, name: str = "num_followers", minimum: int = 1) -> int:
    """``value`` as an ``int`` ≥ ``minimum``.

    Raises:
        TypeError: ``value`` is not an integer (bools, floats such as ``6.0`` and strings
            such as ``"6"`` included); the message names ``name``.
        ValueError: ``value`` < ``minimum``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer >= {minimum}, got {value!r} ({_kind(value)})")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_seed(value, name: str = "seed") -> int | None:
    """``value`` as a seed: ``None`` (fresh entropy) or an ``int`` ≥ 0, the seeds numpy's and
    Gymnasium's generators take. Every environment adapter checks its seeds with it.

    Raises:
        TypeError: a bool (``True`` is not the seed 1), a float, a string or another type; the
            message names ``name``.
        ValueError: a negative integer.
    """
    if value is None:
        return None
    return check_count(value, name, minimum=0)


def check_real(value, name: str) -> float:
    """``value`` as a finite ``float``; non-numbers raise ``TypeError``, NaN/inf ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a finite number, got {value!r} ({_kind(value)})")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def check_positive(value, name: str) -> float:
    """``value`` as a finite ``float`` > 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def check_nonnegative(value, name: str) -> float:
    """``value`` as a finite ``float`` ≥ 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


def check_name(value, name: str, choices, alternative: str = "") -> str:
    """``value`` as one of the strings ``choices``; other types (lists, ``None``) raise
    ``TypeError`` and unknown or empty strings ``ValueError``, both naming ``name``
    (``alternative``, e.g. ``"a Topology"``, is what else the option accepts)."""
    if not isinstance(value, str):
        also = f" or {alternative}" if alternative else ""
        raise TypeError(f"{name} must be one of {sorted(choices)}{also}, got {value!r} ({_kind(value)})")
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r}; choose one of {sorted(choices)}")
    return value


def real_array(value, name: str, allow_bool: bool = False):
    """``value`` (a number, an array or a nested sequence of real numbers) as a float64 array,
    or a ``ValueError`` that names ``name``: strings (``"abcd"``, also ``"1.5"``: not coerced),
    ``None``, bools (unless ``allow_bool``), complex numbers, objects and ragged lists are
    refused, where numpy alone said "could not convert string to float" without the option.
    Shape and finiteness are the caller's to check."""
    import numpy as np

    try:
        array = np.asarray(value)
    except (TypeError, ValueError):  # ragged nested lists
        array = None
    kinds = "fiub" if allow_bool else "fiu"
    if array is None or array.dtype.kind not in kinds:
        raise ValueError(f"{name} must be real numbers, got {value!r}")
    return array.astype(np.float64)


def physical_memory() -> int:
    """Bytes of physical memory of this machine (16 GiB where the platform does not say)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return 16 * 2**30


def format_bytes(count: float) -> str:
    """``1.2e+15`` bytes as ``"1.1 PiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if count < 1024 or unit == "PiB":
            return f"{count:.3g} {unit}"
        count /= 1024
    return f"{count:.3g} PiB"  # pragma: no cover


def check_memory(nbytes: float, what: str) -> None:
    """Refuse an allocation estimated at ``nbytes`` above :data:`MEMORY_FRACTION` of the
    physical memory with a ``ValueError`` that says what asked for it (``what``)."""
    limit = MEMORY_FRACTION * physical_memory()
    if not nbytes <= limit:
        raise ValueError(
            f"{what} needs about {format_bytes(nbytes)} of memory, more than {MEMORY_FRACTION:.0%} of this machine's "
            f"{format_bytes(physical_memory())}; choose a smaller size"
        )
