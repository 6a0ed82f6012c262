r"""B teams of a scenario, stepped together, with the per-step quantities computed once.

This is the task layer's engine: the direct simulation of the consensus laws and every
environment adapter drive it. State of all teams: ``(B, N + 1, 14)`` with the leader last.
Each control step:

1. the followers' commands r_i (B, N, 4) come in (from a law or a policy);
2. the leader's command r_L comes from law (21) on its own state;
3. all B (N + 1) quadrotors advance by one control period in one physics call;
4. :class:`StepQuantities` (slot errors, yaw errors, tilts, termination flags) are
   computed once, and observations, rewards and infos read them.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from quadform_env.control.consensus import Neighbourhood, flat_vector, team_neighbourhood
from quadform_env.physics import kernel as physics_kernel
from quadform_env.physics import layout as L
from quadform_env.physics import singularity_flags, step

from . import kernels
from .scenario import Scenario

BACKENDS = ("auto", "numba", "numpy")


def resolve_backend(backend: str) -> str:
    """``numba`` or ``numpy`` for a requested backend (``auto`` takes numba when installed)."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {list(BACKENDS)}")
    if backend == "auto":
        return "numba" if physics_kernel.AVAILABLE else "numpy"
    if backend == "numba" and not physics_kernel.AVAILABLE:
        raise RuntimeError("backend='numba' needs numba: pip install numba")
    return backend


class Termination(enum.IntFlag):
    """Why an episode ended early (bits may combine)."""

    NONE = 0
    SINGULARITY = 1  #: inner loop singular: thrust near zero or roll near ±90°
    NONFINITE = 2  #: the integration produced NaN/inf (the last finite state is kept)
    TILT = 4  #: tilt above SafetyLimits.max_tilt
    THRUST = 8  #: thrust outside SafetyLimits.thrust_range
    RATE = 16  #: an Euler rate above SafetyLimits.max_rate
    DIVERGENCE = 32  #: formation error above SafetyLimits.max_formation_error
    COLLISION = 64  #: two agents closer than SafetyLimits.collision_distance

    def describe(self) -> str:
        """Reason as text, e.g. ``"tilt limit, thrust limit"`` (``"none"`` if no flag)."""
        if self == Termination.NONE:
            return "none"
        words = {
            Termination.SINGULARITY: "inner-loop singularity",
            Termination.NONFINITE: "non-finite state",
            Termination.TILT: "tilt limit",
            Termination.THRUST: "thrust limit",
            Termination.RATE: "angular rate limit",
            Termination.DIVERGENCE: "divergence bound",
            Termination.COLLISION: "collision",
        }
        return ", ".join(text for flag, text in words.items() if flag in self)


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angle mapped to [−π, π) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class StepQuantities:
    """Per-step quantities of B teams, computed once per step.

    Attributes:
        slot_error: (B, N, 3) p_i − p_L − d_iL [m].
        slot_distance: (B, N) ‖slot_error‖ [m].
        velocity_distance: (B, N) ‖ṗ_i − ṗ_L‖ [m/s].
        yaw_error: (B, N) ψ_i − ψ_L wrapped to [−π, π) [rad].
        tilt: (B, N + 1) arccos(cos φ cos θ) [rad].
        agent_termination: (B, N + 1) :class:`Termination` bits per agent.
        termination: (B,) OR of the team's agent bits (team-wide events included).
    """

    slot_error: np.ndarray
    slot_distance: np.ndarray
    velocity_distance: np.ndarray
    yaw_error: np.ndarray
    tilt: np.ndarray
    agent_termination: np.ndarray
    termination: np.ndarray


class Team:
    """``batch_size`` independent teams of ``scenario``.

    ``backend="auto"`` uses the compiled kernels of :mod:`quadform_env.kernels` when numba is
    installed (:meth:`step_actions` does a whole learning step in one call, :meth:`advance`
    takes commands and makes two), and the numpy reference code otherwise; both give the same
    numbers to ~1e-12.

    Attributes (after :meth:`reset`):
        state: (B, N + 1, 14) quadrotor states, leader last.
        flat: (B, N + 1, 14) flat vectors [p, ṗ, p̈, p''', ψ, ψ̇].
        time: (B,) time since each team's reset [s].
        steps: (B,) control steps since each team's reset.
        follower_commands: (B, N, 4) the followers' last applied commands.
        leader_command: (B, 4) the leader's command for the coming step (law (21)).
        quantities: :class:`StepQuantities` of the current state.
    """

    def __init__(self, scenario: Scenario, batch_size: int = 1, backend: str = "auto") -> None:
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
        self.scenario = scenario
        self.backend = resolve_backend(backend)
        self.batch_size = int(batch_size)
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        n = scenario.num_followers
        self.num_followers = n
        self.state = np.zeros((self.batch_size, n + 1, L.STATE_DIM))
        self.flat = np.zeros_like(self.state)
        self.time = np.zeros(self.batch_size)
        self.steps = np.zeros(self.batch_size, dtype=np.int64)
        self.follower_commands = np.zeros((self.batch_size, n, 4))
        self._effort_commands = self.follower_commands
        self.leader_command = np.zeros((self.batch_size, 4))
        self.nonfinite = np.zeros(self.batch_size, dtype=bool)  #: teams whose integration blew up
        self.quantities: StepQuantities | None = None
        limits = scenario.limits
        hover = scenario.params.hover_thrust
        self._thrust_bounds = (limits.thrust_range[0] * hover, limits.thrust_range[1] * hover)
        self._cos_max_tilt = math.cos(limits.max_tilt)
        leader = scenario.leader
        cfg = np.zeros(kernels.CFG_SIZE)
        cfg[kernels.CFG_PHYSICS : kernels.CFG_PHYSICS + 10] = physics_kernel.constants(scenario.params)
        cfg[kernels.CFG_SETPOINT : kernels.CFG_SETPOINT + 2] = (leader.altitude, leader.heading)
        cfg[kernels.CFG_LAMBDA_Z : kernels.CFG_LAMBDA_Z + 4] = leader.gains.altitude
        cfg[kernels.CFG_LAMBDA_PSI : kernels.CFG_LAMBDA_PSI + 2] = leader.gains.yaw
        small_team = self.num_followers + 1 <= 64  # larger teams check collisions with a k-d tree
        cfg[kernels.CFG_LIMITS : kernels.CFG_LIMITS + 6] = (
            self._cos_max_tilt,
            *self._thrust_bounds,
            limits.max_rate,
            limits.max_formation_error,
            limits.collision_distance if small_team else 0.0,
        )
        cfg[kernels.CFG_DT] = scenario.control_period
        cfg[kernels.CFG_SUBSTEPS] = scenario.substeps
        self._kernel_config = cfg
        self._previous = np.empty_like(self.state)
        self._effort_buffer = np.zeros_like(self.follower_commands)
        self._offsets = np.ascontiguousarray(scenario.formation.offsets)
        self._xy_terms_cache = None
        self._no_baseline = np.zeros((1, 1, 4))
        self.rewards = np.zeros((self.batch_size, n))  #: (B, N) rewards of the last step when enabled

    def configure_actions(self, residual: bool, residual_scale: float, command_limits: np.ndarray) -> None:
        """How :meth:`step_actions` turns normalised actions into commands (see :mod:`quadform_env.task`)."""
        cfg = self._kernel_config
        cfg[kernels.CFG_RESIDUAL] = 1.0 if residual else 0.0
        cfg[kernels.CFG_RESIDUAL_SCALE] = residual_scale
        cfg[kernels.CFG_COMMAND_LIMITS : kernels.CFG_COMMAND_LIMITS + 4] = command_limits

    def step_actions(self, actions: np.ndarray, baseline: np.ndarray | None, law: int, gains, obs: np.ndarray) -> None:
        """The whole step in one compiled call (numba backend): normalised actions (B, N, 4) to
        commands, physics, quantities, rewards and observations (written to ``obs``); the
        residual ``baseline`` (B, N, 4) is read, then overwritten with the next one."""
        sc = self.scenario
        self.time = self.time + sc.control_period
        self.steps = self.steps + 1
        ff, ref, lam = self._xy_terms()
        q = self.quantities
        outputs = (
            self.flat, self.leader_command, q.slot_error, q.slot_distance, q.velocity_distance, q.yaw_error, q.tilt,
            q.agent_termination, q.termination, self.rewards,
        )  # fmt: skip
        if baseline is None:
            baseline = self._no_baseline
        kernels.step_teams(  # compiled code raises no floating-point warnings; blow-ups are flagged
            self.state, self._previous, self.nonfinite, actions, self.follower_commands, self._effort_buffer,
            self.leader_command, baseline, ff, ref, lam, self._kernel_config, self._offsets, sc.topology,
            gains[0], gains[1], law, outputs, obs,
        )  # fmt: skip
        self._effort_commands = self._effort_buffer
        if sc.limits.collision_distance > 0.0 and self.num_followers + 1 > 64:
            colliding = self._colliding(self.state[..., L.POSITION], sc.limits.collision_distance)
            q.agent_termination |= np.where(colliding, int(Termination.COLLISION), 0)
            q.termination[:] = np.bitwise_or.reduce(q.agent_termination, axis=1)

    def enable_rewards(self, weights, command_limits: np.ndarray) -> None:
        """Let the fused kernel compute the task's rewards (see :mod:`quadform_env.task`)."""
        cfg = self._kernel_config
        cfg[kernels.CFG_REWARD : kernels.CFG_REWARD + 5] = (
            weights.position,
            weights.velocity,
            weights.yaw,
            weights.effort,
            weights.termination,
        )
        cfg[kernels.CFG_INV_LIMITS : kernels.CFG_INV_LIMITS + 4] = 1.0 / np.asarray(command_limits)
        cfg[kernels.CFG_WITH_REWARD] = 1.0

    # ------------------------------------------------------------------ lifecycle
    def reset(self, rng: np.random.Generator, teams: np.ndarray | None = None) -> None:
        """Draw new initial states for ``teams`` (indices or a boolean mask; default all)."""
        index = np.arange(self.batch_size) if teams is None else np.flatnonzero(_as_mask(teams, self.batch_size))
        if index.size == 0:
            return
        sc = self.scenario
        self.state[index] = sc.initial_state.sample(rng, sc.formation, sc.params, (index.size,))
        self.time[index] = 0.0
        self.steps[index] = 0
        self.follower_commands[index] = 0.0
        self._effort_commands = self.follower_commands
        self.nonfinite[index] = False
        self._refresh()

    def advance(self, follower_commands: np.ndarray, effort_commands: np.ndarray | None = None) -> StepQuantities:
        """Apply (B, N, 4) follower commands and the leader's law for one control period;
        ``effort_commands`` (default: the commands) enter the effort term of fused rewards."""
        sc = self.scenario
        commands = np.empty((self.batch_size, self.num_followers + 1, 4))
        commands[:, :-1] = follower_commands
        commands[:, -1] = self.leader_command
        previous = self.state
        if self.backend == "numba":
            self.state = previous.copy()
            physics_kernel.step_in_place(
                self.state.reshape(-1, L.STATE_DIM), commands.reshape(-1, 4), sc.control_period, sc.params, sc.substeps
            )
        else:
            with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is caught just below
                self.state = step(previous, commands, sc.control_period, sc.params, sc.substeps, backend="numpy")
            finite = np.isfinite(self.state).all(axis=(1, 2))
            if not finite.all():  # keep the last finite state of a team that blew up
                self.state[~finite] = previous[~finite]
                self.nonfinite |= ~finite
        self.follower_commands = np.array(follower_commands, dtype=np.float64, copy=True)
        self._effort_commands = (
            self.follower_commands
            if effort_commands is None
            else np.ascontiguousarray(effort_commands, dtype=np.float64)
        )
        self.time = self.time + sc.control_period
        self.steps = self.steps + 1
        self._refresh(previous)
        return self.quantities

    # ------------------------------------------------------------------- derived
    def neighbourhood(self) -> Neighbourhood:
        """What each follower's links deliver now, batch shape (B, N)."""
        sc = self.scenario
        return team_neighbourhood(
            self.flat[:, :-1], self.flat[:, -1], self.follower_commands, self.leader_command, sc.topology, sc.formation
        )

    def _refresh(self, previous: np.ndarray | None = None) -> None:
        """Recompute the derived quantities; ``previous`` (the states before a step) lets
        the fused kernel roll back a team whose integration blew up."""
        sc = self.scenario
        if self.backend == "numba":
            self._refresh_fused(self.state if previous is None else previous)
            return
        self.flat = flat_vector(self.state, sc.params)
        self.leader_command = sc.leader.command(self.time, self.flat[:, -1])
        self.quantities = self._quantities()

    def _refresh_fused(self, previous: np.ndarray) -> None:
        out = kernels.refresh_teams(
            self.state, previous, self.nonfinite, *self._xy_terms(), self._kernel_config, self._offsets,
            self._effort_commands,
        )  # fmt: skip
        flat, leader_cmd, slot_error, slot_distance, velocity_distance, yaw_error, tilt, flags, termination, rewards = (
            out
        )
        if self.scenario.limits.collision_distance > 0.0 and self.num_followers + 1 > 64:
            colliding = self._colliding(self.state[..., L.POSITION], self.scenario.limits.collision_distance)
            flags |= np.where(colliding, int(Termination.COLLISION), 0)
            termination = np.bitwise_or.reduce(flags, axis=1)
        self.flat = flat
        self.leader_command = leader_cmd
        self.rewards = rewards
        self.quantities = StepQuantities(
            slot_error=slot_error,
            slot_distance=slot_distance,
            velocity_distance=velocity_distance,
            yaw_error=yaw_error,
            tilt=tilt,
            agent_termination=flags,
            termination=termination,
        )

    def _xy_terms(self):
        """The leader reference's (ff, ref, lam) as contiguous arrays, cached when constant."""
        if self._xy_terms_cache is not None:
            return self._xy_terms_cache
        leader = self.scenario.leader
        terms = tuple(
            np.ascontiguousarray(term, dtype=np.float64) for term in leader.reference.xy_terms(self.time, leader.gains)
        )
        if leader.reference.time_invariant:
            self._xy_terms_cache = terms
        return terms

    def _quantities(self) -> StepQuantities:
        sc, limits = self.scenario, self.scenario.limits
        positions = self.state[..., L.POSITION]
        slot_error = positions[:, :-1] - positions[:, -1:] - sc.formation.offsets
        slot_distance = np.linalg.norm(slot_error, axis=-1)
        velocity_distance = np.linalg.norm(self.state[:, :-1, L.VELOCITY] - self.state[:, -1:, L.VELOCITY], axis=-1)
        yaw_error = wrap_angle(self.state[:, :-1, L.YAW] - self.state[:, -1:, L.YAW])
        cos_tilt = np.cos(self.state[..., L.ROLL]) * np.cos(self.state[..., L.PITCH])
        tilt = np.arccos(np.clip(cos_tilt, -1.0, 1.0))
        thrust = self.state[..., L.THRUST]
        flags = np.where(singularity_flags(self.state, sc.params) != 0, int(Termination.SINGULARITY), 0)
        flags |= np.where(cos_tilt < self._cos_max_tilt, int(Termination.TILT), 0)
        flags |= np.where(
            (thrust < self._thrust_bounds[0]) | (thrust > self._thrust_bounds[1]), int(Termination.THRUST), 0
        )
        flags |= np.where(
            np.abs(self.state[..., L.EULER_RATES]).max(axis=-1) > limits.max_rate, int(Termination.RATE), 0
        )
        flags[:, :-1] |= np.where(slot_distance > limits.max_formation_error, int(Termination.DIVERGENCE), 0)
        if self.nonfinite.any():
            flags[self.nonfinite] |= int(Termination.NONFINITE)
        if limits.collision_distance > 0.0:
            flags |= np.where(self._colliding(positions, limits.collision_distance), int(Termination.COLLISION), 0)
        return StepQuantities(
            slot_error=slot_error,
            slot_distance=slot_distance,
            velocity_distance=velocity_distance,
            yaw_error=yaw_error,
            tilt=tilt,
            agent_termination=flags,
            termination=np.bitwise_or.reduce(flags, axis=1),
        )

    @staticmethod
    def _colliding(positions: np.ndarray, distance: float) -> np.ndarray:
        """(B, N + 1) True for agents closer than ``distance`` to another agent."""
        count = positions.shape[1]
        if count <= 64:
            gaps = np.linalg.norm(positions[:, :, None, :] - positions[:, None, :, :], axis=-1)
            gaps[:, np.arange(count), np.arange(count)] = np.inf
            return gaps.min(axis=2) < distance
        from scipy.spatial import cKDTree

        out = np.zeros(positions.shape[:2], dtype=bool)
        for b in range(positions.shape[0]):  # large teams only: a k-d tree per team
            pairs = cKDTree(positions[b]).query_pairs(distance, output_type="ndarray")
            out[b, pairs.ravel()] = True
        return out


def _as_mask(teams, batch_size: int) -> np.ndarray:
    teams = np.asarray(teams)
    if teams.dtype == bool:
        if teams.shape != (batch_size,):
            raise ValueError(f"team mask must have shape ({batch_size},), got {teams.shape}")
        return teams
    mask = np.zeros(batch_size, dtype=bool)
    mask[teams.astype(np.int64)] = True
    return mask
