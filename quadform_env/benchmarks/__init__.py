"""Benchmark scripts: they print their figures and the command that made them (not tests)."""
