"""Reference policies scored against learned ones: the paper's consensus laws, zero, random."""

from .consensus import VARIANTS, ConsensusPolicy
from .simple import RandomPolicy, ZeroPolicy

__all__ = ["VARIANTS", "ConsensusPolicy", "RandomPolicy", "ZeroPolicy"]
