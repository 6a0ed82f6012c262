"""Direct simulation of a scenario under the consensus laws, with the whole trajectory recorded."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadform_env._validation import check_memory
from quadform_env.control.consensus import JointSolver, check_variant, consensus_command

from .scenario import Scenario
from .team import Team, Termination


@dataclass
class Trajectory:
    """A recorded run of one team.

    Attributes:
        scenario: what was flown.
        label: e.g. the law's variant.
        times: (T + 1,) [s].
        states: (T + 1, N + 1, 14) quadrotor states, leader last.
        flat: (T + 1, N + 1, 14) flat vectors [p, ṗ, p̈, p''', ψ, ψ̇].
        commands: (T, N + 1, 4) applied virtual inputs, leader last.
        termination: :class:`Termination` bits of the team at the end (NONE if the horizon
            was reached).
    """

    scenario: Scenario
    label: str
    times: np.ndarray
    states: np.ndarray
    flat: np.ndarray
    commands: np.ndarray
    termination: Termination

    @property
    def completed(self) -> bool:
        return self.termination == Termination.NONE

    @property
    def status(self) -> str:
        """``"ok"`` or ``"terminated at t = … s: <reason>"``."""
        if self.completed:
            return "ok"
        return f"terminated at t = {self.times[-1]:.2f} s: {self.termination.describe()}"


def check_trajectory_size(scenario) -> None:
    """Refuse a recorded trajectory (states, flat outputs, commands of every step) that cannot
    fit in memory, naming the horizon and the team size."""
    agents = scenario.num_followers + 1
    nbytes = 8.0 * (scenario.num_steps + 1) * agents * (2 * 14 + 4)
    check_memory(
        nbytes,
        f"a trajectory of horizon {scenario.horizon:g} s ({scenario.num_steps} steps of {scenario.control_period:g} s)"
        f" with {agents} agents",
    )


def simulate_consensus(
    scenario: Scenario,
    variant: str = "feedforward",
    yaw_variant: str | None = None,
    seed: int | None = 0,
    progress: bool | object = False,
) -> Trajectory:
    """Fly ``scenario`` with the consensus law ``variant`` (see :mod:`quadform_env.control.consensus`).

    Each follower's law acts on its observation, i.e. on exactly what its links deliver (in
    the robust world: measured, delayed, possibly lost data). The run stops at the horizon or
    when a :class:`~quadform_env.sim.team.Termination` event occurs (the printed law on a
    sparse graph ends this way).

    Args:
        scenario: the task.
        variant: position law, ``feedforward`` (reference), ``joint`` or ``printed``.
        yaw_variant: yaw law (default: ``variant``).
        seed: seed of the initial-state sampler.
        progress: ``True`` for a tqdm bar, or a tqdm instance to advance.

    Returns:
        The :class:`Trajectory`.
    """
    check_variant(variant)
    if yaw_variant is not None:
        check_variant(yaw_variant, "yaw_variant")
    check_trajectory_size(scenario)
    team = Team(scenario, batch_size=1)
    observations = np.empty((1, scenario.num_followers, team.layout.size))
    team.reset(seed, observations=observations)
    solver = JointSolver(scenario.topology) if "joint" in (variant, yaw_variant) else None
    steps = scenario.num_steps
    n = scenario.num_followers
    states = np.empty((steps + 1, n + 1, 14))
    flat = np.empty_like(states)
    commands = np.empty((steps, n + 1, 4))
    states[0], flat[0] = team.state[0], team.flat[0]
    bar, own_bar = _progress(progress, steps, f"{scenario.name}/{variant}")
    termination = Termination(int(team.quantities.termination[0]))
    done = 0
    while done < steps and termination == Termination.NONE:
        view = team.layout.unpack(observations)[0]  # what the links deliver
        r = consensus_command(view, scenario.gains, variant, yaw_variant, solver)
        commands[done, :n], commands[done, n] = r[0], team.leader_command[0]
        quantities = team.advance(r, observations)
        done += 1
        states[done], flat[done] = team.state[0], team.flat[0]
        termination = Termination(int(quantities.termination[0]))
        if bar is not None and done % 100 == 0:
            bar.update(100)
    if bar is not None:
        bar.update(done % 100)
        if own_bar:
            bar.close()
    times = np.arange(done + 1) * scenario.control_period
    label = variant if yaw_variant in (None, variant) else f"{variant}/yaw={yaw_variant}"
    return Trajectory(scenario, label, times, states[: done + 1], flat[: done + 1], commands[:done], termination)


def _progress(progress, total: int, description: str):
    if progress is True:
        from tqdm.auto import tqdm

        return tqdm(total=total, desc=description, unit="step", leave=False), True
    if progress:
        return progress, False
    return None, False
