"""Parameters that take an exact value (one for all, or one per agent) or a range drawn per
episode, validated with messages that name the field.

Forms, for a field of an effect on the followers (``count`` = N, or N + 1 with the leader last
when the effect names the leader):

- a number (or, for a vector field, one 3-vector): the same value for every agent;
- a list or array of ``count`` numbers (vectors): one value per agent;
- :class:`Range` ``(low, high)``, or a tuple of exactly two numbers for a scalar field, or a
  tuple of two 3-vectors for a vector field: drawn uniformly per agent and per episode, from
  the env's seeded generator.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Range:
    """Uniform draws in [low, high] per agent and episode (numbers, or 3-vectors for vector fields)."""

    low: object
    high: object


def _finite_array(value, name: str) -> np.ndarray:
    if isinstance(value, bool) or (isinstance(value, np.ndarray) and value.dtype == bool):
        raise TypeError(f"{name} must be numbers, got {value!r}")
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be numbers, got {value!r}") from None
    if array.dtype == object or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite numbers, got {value!r}")
    return array


class Values:
    """A validated parameter: exact values or a range (see the module docstring).

    Args:
        value: the user's value.
        name: ``Class.field`` for messages.
        vector: a 3-vector field (else scalar).
        minimum, maximum: bounds; ``strict`` excludes them.
        integer: values must be whole numbers (a range draws integers).
    """

    def __init__(self, value, name, vector=False, minimum=None, maximum=None, strict=False, integer=False):
        self.name, self.vector, self.integer = name, vector, integer
        tail = (3,) if vector else ()
        is_range = isinstance(value, Range) or (
            isinstance(value, tuple) and len(value) == 2 and not self._is_vector(value)
        )
        if is_range:
            low, high = (value.low, value.high) if isinstance(value, Range) else value
            self.low = _finite_array(low, f"{name} (range low)")
            self.high = _finite_array(high, f"{name} (range high)")
            for part, label in ((self.low, "low"), (self.high, "high")):
                if part.shape != tail:
                    raise ValueError(f"{name} range {label} must have shape {tail or 'scalar'}, got {part.shape}")
            if np.any(self.low > self.high):
                raise ValueError(f"{name} range must have low <= high, got ({self.low.tolist()}, {self.high.tolist()})")
            self.fixed = None
            checked = (self.low, self.high)
        else:
            self.fixed = _finite_array(value, name)
            if vector and (self.fixed.ndim not in (1, 2) or self.fixed.shape[-1] != 3):
                raise ValueError(f"{name} must be a 3-vector or one 3-vector per agent, got shape {self.fixed.shape}")
            if not vector and self.fixed.ndim > 1:
                raise ValueError(f"{name} must be one number or one number per agent, got shape {self.fixed.shape}")
            self.low = self.high = None
            checked = (self.fixed,)
        for part in checked:
            if integer and not np.all(part == np.round(part)):
                raise ValueError(f"{name} must be whole numbers, got {part.tolist()}")
            if minimum is not None and (np.any(part <= minimum) if strict else np.any(part < minimum)):
                raise ValueError(f"{name} must be {'>' if strict else '>='} {minimum}, got {part.tolist()}")
            if maximum is not None and (np.any(part >= maximum) if strict else np.any(part > maximum)):
                raise ValueError(f"{name} must be {'<' if strict else '<='} {maximum}, got {part.tolist()}")
        self._broadcasts: dict = {}  # read-only broadcasts of the fixed values, per shape
        with np.errstate(over="ignore"):  # a width that overflows is refused below
            self._span = None if self.fixed is not None else self.high - self.low  # what uniform's scale is
        if self._span is not None and not np.all(np.isfinite(self._span)):
            raise ValueError(f"{name} range is too wide: high − low overflows, got {self._span.tolist()}")
        self._integer_bounds = None
        if integer and self.fixed is None:
            self._integer_bounds = (self.low.astype(np.int64), self.high.astype(np.int64) + 1)

    @staticmethod
    def _is_vector(value) -> bool:
        return (
            len(value) == 2
            and all(isinstance(v, numbers.Real) for v in value) is False
            and all(np.ndim(v) == 1 for v in value)
        )

    @property
    def random(self) -> bool:
        return self.fixed is None

    @property
    def largest(self) -> float:
        """The largest value the parameter can take (for sizing buffers)."""
        return float(np.max(self.fixed if self.fixed is not None else self.high))

    def check_count(self, count: int, who: str) -> None:
        """Raise unless per-agent values match ``count`` agents (``who`` says which)."""
        if self.fixed is None:
            return
        per_agent = self.fixed.ndim == (2 if self.vector else 1)
        if per_agent and self.fixed.shape[0] != count:
            raise ValueError(f"{self.name} has {self.fixed.shape[0]} values; the team needs one per {who} ({count})")

    def draw(self, rng: np.random.Generator, teams: int, count: int) -> np.ndarray:
        """Values for ``teams`` episodes of ``count`` agents: (teams, count) or (teams, count, 3);
        a read-only broadcast of the fixed values (nothing drawn; made once per shape), else drawn
        from ``rng``: ``rng.integers(low, high + 1)`` for integers, else ``rng.uniform(low, high)``
        computed as numpy computes it, low + (high − low) u with u = ``rng.random()`` (the same
        bits and the same draws from ``rng``, without uniform's checks of its bounds at every
        call; a team reset makes a dozen of these draws)."""
        shape = (teams, count) + ((3,) if self.vector else ())
        if self.fixed is not None:
            broadcast = self._broadcasts.get(shape)
            if broadcast is None:
                broadcast = self._broadcasts[shape] = np.broadcast_to(self.fixed, shape)
            return broadcast
        if self.integer:
            return rng.integers(*self._integer_bounds, size=shape).astype(np.float64)
        return self.low + self._span * rng.random(shape)


def check_probability(value, name: str) -> float:
    """A probability in [0, 1]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")
    return float(value)


def affected_agents(num_followers: int, leader: bool) -> int:
    """How many agents an effect acts on: the followers, and the leader (last) if named."""
    return num_followers + (1 if leader else 0)
