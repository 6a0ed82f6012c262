"""Simulation layer: scenarios, the batched team engine and its stages, direct simulation
and metrics. Depends on physics and control."""
