r"""The formation task for learning agents: actions, observations and rewards of B teams.

Every environment adapter (PettingZoo, Gymnasium, SB3) is a thin layer over
:class:`FormationTask`; it steps all B teams in one call.

**Actions.** Each follower sends a ∈ [−1, 1]⁴, clipped elementwise to that box, then scaled
by the limits ℓ = (s_max, s_max, s_max, ψ̈_max):

- ``snap`` mode: r = ℓ ⊙ a (the virtual input itself);
- ``residual`` mode: r = sat_ℓ(r_base + ρ ℓ ⊙ a), where r_base is the reference baseline's
  command (the ``feedforward`` consensus law computed from the same observation), ρ the
  ``residual_scale`` (default 0.25, so a residual spans a quarter of the limits) and sat_ℓ
  clips each component to ±ℓ. a = 0 is exactly the baseline.

**Rewards** (per follower, per control step of length dt; weights in :class:`RewardWeights`):

.. math::

    R_i = −dt\,\big(w_p ‖e_i‖ + w_v ‖ė_i‖ + w_ψ |ψ_i − ψ_L| + w_u ‖u_i ⊘ ℓ‖²\big)
          − w_T\,[\text{the episode terminated this step}],

with e_i = p_i − p_L − d_iL and u_i the agent's own part of its command: the command in
``snap`` mode, the (saturated) residual r_i − r_base in ``residual`` mode. (Charging the
residual agent for the baseline's effort would reward it for cancelling the baseline; in a
first version it learned exactly that.) The sum over an episode approximates an integral, so
returns do not depend on the control period.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from quadform_env._validation import check_nonnegative, check_positive
from quadform_env.control.certificate import stability_certificate
from quadform_env.control.consensus import consensus_command
from quadform_env.physics import layout as L
from quadform_env.sim import kernels
from quadform_env.sim.observation import ObservationLayout
from quadform_env.sim.scenario import Scenario
from quadform_env.sim.team import Team, Termination

ACTION_MODES = ("snap", "residual")


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the per-follower reward (see the module docstring).

    Attributes:
        position: w_p per metre of slot error.
        velocity: w_v per m/s of velocity mismatch with the leader.
        yaw: w_ψ per radian of heading mismatch with the leader.
        effort: w_u per unit of squared normalised command.
        termination: w_T, paid once by every follower when the episode ends early.
    """

    position: float = 1.0
    velocity: float = 0.1
    yaw: float = 0.1
    effort: float = 0.01
    termination: float = 50.0

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "yaw", "effort", "termination"):
            check_nonnegative(getattr(self, name), f"RewardWeights.{name}")


@dataclass
class TaskStep:
    """Result of one step of B teams (arrays; the adapters turn them into dicts).

    Attributes:
        observations: (B, N, obs_size) float64.
        rewards: (B, N).
        terminated: (B,) the team hit a termination event.
        truncated: (B,) the team reached ``max_cycles`` (and did not terminate).
        commands: (B, N, 4) the applied virtual inputs [m/s⁴, rad/s²].
    """

    observations: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    commands: np.ndarray


class FormationTask:
    """B teams of ``scenario`` seen by learning agents.

    Args:
        scenario: the task's physics, graph, formation, leader and limits.
        batch_size: number of teams B.
        max_cycles: control steps before truncation (default: the scenario's horizon).
        action_mode: ``snap`` or ``residual``.
        snap_limit: s_max [m/s⁴], the snap that a = ±1 commands.
        yaw_accel_limit: ψ̈_max [rad/s²].
        reward_weights: :class:`RewardWeights`.
        baseline_variant: law behind ``residual`` mode (``feedforward``; ``printed`` also
            allowed; ``joint`` needs the whole team and is not offered here).
        residual_scale: ρ, the fraction of the limits that a residual action spans.
        backend: ``auto`` (fused numba kernels when installed), ``numba`` or ``numpy``.
    """

    def __init__(
        self,
        scenario: Scenario,
        batch_size: int = 1,
        max_cycles: int | None = None,
        action_mode: str = "snap",
        snap_limit: float = 1.0,
        yaw_accel_limit: float = 1.0,
        reward_weights: RewardWeights | None = None,
        baseline_variant: str = "feedforward",
        residual_scale: float = 0.25,
        backend: str = "auto",
    ) -> None:
        if action_mode not in ACTION_MODES:
            raise ValueError(f"unknown action_mode {action_mode!r}; choose one of {list(ACTION_MODES)}")
        if baseline_variant not in ("feedforward", "printed"):
            raise ValueError(f"baseline_variant must be 'feedforward' or 'printed', got {baseline_variant!r}")
        self.scenario = scenario
        self.team = Team(scenario, batch_size, backend=backend)
        self._baseline: np.ndarray | None = None  # fused path: the law's command on the current observations
        self.batch_size = self.team.batch_size
        self.num_followers = scenario.num_followers
        self.max_cycles = scenario.num_steps if max_cycles is None else int(max_cycles)
        if self.max_cycles < 1:
            raise ValueError(f"max_cycles must be >= 1, got {max_cycles}")
        self.action_mode = action_mode
        self.baseline_variant = baseline_variant
        self.residual_scale = check_positive(residual_scale, "residual_scale")
        self.command_limits = np.array(
            [check_positive(snap_limit, "snap_limit")] * 3 + [check_positive(yaw_accel_limit, "yaw_accel_limit")]
        )
        self.reward_weights = RewardWeights() if reward_weights is None else reward_weights
        if not isinstance(self.reward_weights, RewardWeights):
            raise TypeError(f"reward_weights must be a RewardWeights, got {type(self.reward_weights).__name__}")
        self.layout = ObservationLayout(scenario.topology.max_degree)
        if action_mode == "residual":
            self._warn_if_baseline_unstable()
        if self.team.backend == "numba":
            self.team.enable_rewards(self.reward_weights, self.command_limits)
            self.team.configure_actions(action_mode == "residual", self.residual_scale, self.command_limits)
            self._gains = (np.asarray(scenario.gains.position), np.asarray(scenario.gains.yaw))
            self._law = kernels.NO_BASELINE
            if action_mode == "residual":
                self._law = kernels.FEEDFORWARD if baseline_variant == "feedforward" else kernels.PRINTED

    def _warn_if_baseline_unstable(self) -> None:
        """The decentralised law uses its neighbours' commands of the previous step; at long
        control periods that delay can destabilise it on some graphs (see the certificate)."""
        sc = self.scenario
        if sc.num_followers > 500:
            return
        certificate = stability_certificate(sc.topology, sc.gains, self.baseline_variant, dt=sc.control_period)
        if not certificate.stable:
            warnings.warn(
                f"the {self.baseline_variant} baseline behind residual actions is unstable on this topology at "
                f"control_period={sc.control_period} s ({certificate.verdict}); shorten the control period",
                stacklevel=3,
            )

    # ------------------------------------------------------------------ lifecycle
    def reset(self, rng: np.random.Generator, teams=None) -> np.ndarray:
        """New initial states for ``teams`` (default all); returns all observations (B, N, D)."""
        self.team.reset(rng, teams)
        return self.observations()

    def step(self, actions: np.ndarray) -> TaskStep:
        """Apply normalised actions (B, N, 4) (finite; clipped to [−1, 1]) to all teams."""
        if self.team.backend == "numba":
            return self._step_fused(actions)
        commands, own = self._commands_and_own_part(actions)
        quantities = self.team.advance(commands, own)
        terminated = quantities.termination != 0
        truncated = (self.team.steps >= self.max_cycles) & ~terminated
        return TaskStep(
            observations=self.observations(),
            rewards=self.rewards(own, terminated),
            terminated=terminated,
            truncated=truncated,
            commands=commands,
        )

    def _step_fused(self, actions: np.ndarray) -> TaskStep:
        team = self.team
        obs = np.empty((self.batch_size, self.num_followers, self.layout.size))
        if actions.dtype not in (np.float32, np.float64) or not actions.flags.c_contiguous:
            actions = np.ascontiguousarray(actions, dtype=np.float64)
        team.step_actions(actions, self._baseline, self._law, self._gains, obs)
        terminated = team.quantities.termination != 0
        return TaskStep(
            observations=obs,
            rewards=team.rewards.copy(),
            terminated=terminated,
            truncated=(team.steps >= self.max_cycles) & ~terminated,
            commands=team.follower_commands.copy(),
        )

    # ------------------------------------------------------------------- pieces
    def commands(self, actions: np.ndarray) -> np.ndarray:
        """Virtual inputs (B, N, 4) from normalised actions, per the action mode."""
        return self._commands_and_own_part(actions)[0]

    def _commands_and_own_part(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The applied commands and the agents' own part of them (the whole command in
        ``snap`` mode, the saturated residual r − r_base in ``residual`` mode)."""
        clipped = np.minimum(np.maximum(actions, -1.0), 1.0)
        if self.action_mode == "snap":
            commands = clipped * self.command_limits
            return commands, commands
        scaled = clipped * (self.residual_scale * self.command_limits)
        base = self._baseline
        if base is None:
            base = consensus_command(self.team.neighbourhood(), self.scenario.gains, self.baseline_variant)
        commands = np.minimum(np.maximum(base + scaled, -self.command_limits), self.command_limits)
        return commands, commands - base

    def observations(self) -> np.ndarray:
        """(B, N, D) observations built from what each follower's links carry."""
        team = self.team
        if team.backend == "numba":
            law = kernels.NO_BASELINE
            if self.action_mode == "residual":
                law = kernels.FEEDFORWARD if self.baseline_variant == "feedforward" else kernels.PRINTED
            obs, self._baseline = kernels.observe_teams(
                team.flat, team.follower_commands, team.leader_command, self.scenario.topology,
                team._offsets, self.scenario.gains, law,
            )  # fmt: skip
            return obs
        return self.layout.pack(team.neighbourhood(), team.follower_commands)

    def rewards(self, own_commands: np.ndarray, terminated: np.ndarray) -> np.ndarray:
        """(B, N) rewards of the step that produced the current state; ``own_commands`` are
        the agents' own part of the commands (see the module docstring)."""
        if self.team.backend == "numba":
            return self.team.rewards
        q, w = self.team.quantities, self.reward_weights
        cost = (
            w.position * q.slot_distance
            + w.velocity * q.velocity_distance
            + w.yaw * np.abs(q.yaw_error)
            + w.effort * np.sum((own_commands / self.command_limits) ** 2, axis=-1)
        )
        return -self.scenario.control_period * cost - w.termination * terminated[:, None]

    def global_state(self) -> np.ndarray:
        """(B, S) state for centralised critics: every agent's 14 states (leader last), the
        followers' last commands and the leader's command; S = 14 (N + 1) + 4 N + 4."""
        b = self.batch_size
        return np.concatenate(
            [self.team.state.reshape(b, -1), self.team.follower_commands.reshape(b, -1), self.team.leader_command],
            axis=1,
        )

    @property
    def state_size(self) -> int:
        return L.STATE_DIM * (self.num_followers + 1) + 4 * self.num_followers + 4

    def step_infos(self, copy: bool = True) -> dict[str, np.ndarray]:
        """Per-follower metrics of the current state, arrays of shape (B, N) (or (B,)).

        With ``copy=False`` some arrays are the task's own buffers, valid until the next step.
        """
        q = self.team.quantities
        infos = {
            "slot_error_m": q.slot_distance,
            "velocity_error_mps": q.velocity_distance,
            "yaw_error_rad": np.abs(q.yaw_error),
            "tilt_rad": q.tilt[:, :-1],
            "time_s": self.team.time,
            "termination": q.termination,
        }
        if copy:
            infos = {key: np.array(value) for key, value in infos.items()}
        return infos

    def describe_termination(self, team: int = 0) -> str:
        """Reason the team ended early (``""`` if it did not)."""
        flags = Termination(int(self.team.quantities.termination[team]))
        return "" if flags == Termination.NONE else flags.describe()


__all__ = ["ACTION_MODES", "FormationTask", "RewardWeights", "TaskStep"]
