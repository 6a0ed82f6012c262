r"""Stage 2, the RK4 step of every quadrotor with the inner loop evaluated in every stage.

The virtual input r is held over the control period (zero-order hold) and the closed loop
model(Π, inner_loop(Π, r)) is integrated with classical RK4 in ``substeps`` steps, so the
nonlinear team realises p'''' = r̄, ψ'' = r⁴ to RK4 accuracy (see
:func:`~quadform_env.physics.integrate.step_numpy`). All B (N + 1) quadrotors of a call are one
batch: the compiled stage is :func:`~quadform_env.physics.kernel.rk4_team_block`, called per block of
:data:`~quadform_env.physics.kernel.BLOCK` quadrotors by the fused step; this module holds the
numpy twin. The states before the step are kept in ``arrays.previous`` for the health stage.

With effects (:mod:`quadform_env.sim.effects`), the RK4 step integrates the plant of each
quadrotor instead, with its own mass, inertia and the external force of the world, while the
inner loop inverts the nominal model, and the rotors (when a rotor model is on) stand between
the inner loop and the dynamics (compiled: :func:`~quadform_env.physics.kernel.plant_rk4_team_block`
per block of :data:`~quadform_env.physics.kernel.PLANT_BLOCK` quadrotors, vectorised like the
nominal step; numpy: :func:`plant_physics_numpy`).
"""

from __future__ import annotations

import numpy as np

from quadform_env.physics import step_numpy
from quadform_env.physics.integrate import plant_step_numpy


def physics_numpy(arrays, scenario) -> None:
    """numpy twin of the compiled RK4 stage: advance ``arrays.state`` (B, A, 14) in place."""
    arrays.previous[:] = arrays.state
    with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is caught by the health stage
        arrays.state[:] = step_numpy(
            arrays.state, arrays.commands, scenario.control_period, scenario.params, scenario.substeps
        )


def plant_physics_numpy(arrays, scenario, world) -> None:
    """numpy twin of the compiled plant RK4 stage: the plants and rotors of ``world`` in place."""
    arrays.previous[:] = arrays.state
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        state, thrusts = plant_step_numpy(
            arrays.state, world.rotor_thrust, arrays.commands, scenario.control_period, scenario.params,
            scenario.substeps, world,
        )  # fmt: skip
    arrays.state[:] = state
    world.rotor_thrust[:] = thrusts
