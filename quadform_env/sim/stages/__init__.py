r"""The control step as named stages, in the order data flows.

Every stage exists twice: a readable numpy function over the whole batch (the reference) and
a compiled function over a range of teams ``lo`` … ``hi − 1`` (or a list of teams, or one block
of quadrotors) that
the fused step of :class:`~quadform_env.sim.engine.CompiledEngine` calls in sequence, in one
compiled call per control step. A range, not one team: binding the team's arrays to a
function's arguments takes a reference to each array, atomically, which cost more than a small
team's work when the stages ran per team. Each compiled stage's docstring names its numpy twin;
the tests check that both agree to ~1e-12.

==================  ======================================  ======================================
stage               numpy twin                              compiled
==================  ======================================  ======================================
actions → commands  :func:`.commands.commands_numpy`        :func:`.commands.commands_teams`
effects (force,     each effect's ``numpy_stage``           each effect's registered kernel stage
plant)                                                      (:mod:`quadform_env.sim.effects`)
RK4 with the inner  :func:`.physics.physics_numpy`          :func:`~quadform_env.physics.kernel.rk4_team_block`
loop                                                        per block of quadrotors
health and limits   :func:`.health.health_numpy`            :func:`.health.health_teams`
flat outputs and    :func:`.errors.errors_numpy`            :func:`.errors.errors_teams`
slot errors, law
(21)
rewards             :func:`.rewards.rewards_numpy`          :func:`.rewards.rewards_teams`
observations and    :func:`.observations.observe_numpy`     :func:`.observations.observe_teams`
the baseline law
the bound on        :func:`.outputs.outputs_beyond_numpy`   :func:`.outputs.outputs_within_teams`
returned numbers                                            (pieces of teams),
                                                            :func:`.outputs.outputs_within_rows`
                                                            (threaded, pieces of a large team)
==================  ======================================  ======================================

The fused step also advances each team's clock (time and step count) as it turns actions into
commands (:func:`~quadform_env.sim.engine.prepare_teams`), so a step needs no array operation
outside its one compiled call.
"""
