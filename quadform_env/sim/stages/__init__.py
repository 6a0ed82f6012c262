r"""The control step as named stages, in the order data flows.

Every stage exists twice: a readable numpy function over the whole batch (the reference) and
a small compiled function over one team ``b`` (or one block of quadrotors) that the fused step
of :class:`~quadform_env.sim.engine.CompiledEngine` calls in sequence, in one compiled call per
control step. Each compiled stage's docstring names its numpy twin; the tests check that both
agree to ~1e-12.

==================  ======================================  ======================================
stage               numpy twin                              compiled
==================  ======================================  ======================================
actions → commands  :func:`.commands.commands_numpy`        :func:`.commands.commands_team`
effects (force,     each effect's ``numpy_stage``           each effect's registered kernel stage
plant)                                                      (:mod:`quadform_env.sim.effects`)
RK4 with the inner  :func:`.physics.physics_numpy`          :func:`~quadform_env.physics.kernel.rk4_team_block`
loop                                                        per block of quadrotors
health and limits   :func:`.health.health_numpy`            :func:`.health.health_team`
flat outputs and    :func:`.errors.errors_numpy`            :func:`.errors.errors_team`
slot errors, law
(21)
rewards             :func:`.rewards.rewards_numpy`          :func:`.rewards.rewards_team`
observations and    :func:`.observations.observe_numpy`     :func:`.observations.observe_team`
the baseline law
the bound on        :func:`.outputs.outputs_beyond_numpy`   :func:`.outputs.outputs_within` (all
returned numbers                                            teams), :func:`.outputs.outputs_within_rows`
                                                            (threaded, in pieces)
==================  ======================================  ======================================

The fused step also advances each team's clock (time and step count) as it turns actions into
commands (:func:`~quadform_env.sim.engine.advance_clock`), so a step needs no array operation
outside its one compiled call.
"""
