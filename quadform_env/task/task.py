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

- ``gains`` mode (a ∈ [−1, 1]⁶): the policy scales the feed-forward law's gains per step,
  α_p^k → f_k α_p^k (k = 1 … 4, all axes alike), α_ψ^k → f_{4+k} α_ψ^k, with log-scale factors in
  the box [low_k, high_k] ∋ 1 of ``gain_box``: f_k = high_k^{a_k} (a_k ≥ 0), low_k^{−a_k}
  (a_k < 0); r = sat_ℓ((H_a^i r_L + Σ_j a_ij r_j − Σ_k f_k α^k C_i(S^k)) / K_i). a = 0 is the law.
  At construction the box is certified (:func:`~quadform_env.control.gain_box.certify_gain_box`:
  every *frozen* factor vector in it, the same for all followers, keeps the sampled-data closed
  loop stable on the topology at the control period; edge theorem, exact for undirected graphs)
  and an unstable box raises ``ValueError`` naming ``gain_box``. **Gains that switch from step to
  step, and different factors on different followers, are not covered by the certificate.**
  Default box (:data:`~quadform_env.control.gain_box.DEFAULT_GAIN_BOX`): [1/1.4, 1.4] per gain,
  α_p⁴ only [1/1.4, 1].
- ``setpoint`` mode (a ∈ [−1, 1]¹⁰): bounded offsets applied before the law — the follower's own
  slot moves by δp = Δp a₁…₃ [m], its velocity and acceleration feed-forward by δv = Δv a₄…₆
  [m/s] and δa = Δa a₇…₉ [m/s²], its heading by δψ = Δψ a₁₀ [rad] (``setpoint_bounds`` =
  (Δp, Δv, Δa, Δψ), default (1.0, 0.25, 0.1, 0.5)). Replacing C_i(S¹) by C_i(S¹) − K_i δp (and
  S², S³, s¹ alike) in the feed-forward law gives r = sat_ℓ(r_base + α_p¹ δp + α_p² δv + α_p³ δa,
  r⁴_base + α_ψ¹ δψ). A constant δp moves the team's steady slot errors by P⁻¹δp (P = K⁻¹(L + H̄)),
  where a snap residual δr moves them by P⁻¹δr/α_p¹: the error sensitivity is 1/α_p¹ = 10.7 times
  lower (the defaults bound each level's snap to 0.094, 0.195, 0.219 m/s⁴ and 0.2 rad/s²).

(:mod:`quadform_env.sim.stages.commands` implements all four.)

**Rewards** (per follower, per control step of length dt; weights in :class:`RewardWeights`;
implemented by :mod:`quadform_env.sim.stages.rewards`):

.. math::

    R_i = −dt\,\big(w_p ‖e_i‖ + w_v ‖ė_i‖ + w_ψ |ψ_i − ψ_L| + w_u ‖u_i ⊘ ℓ‖²\big)
          − w_T\,[\text{the episode terminated this step}],

with e_i = p_i − p_L − d_iL and u_i the agent's own part of its command: the command in
``snap``, ``gains`` and ``setpoint`` modes (these two reshape the whole command, so they pay its
whole effort and their costs compare with ``snap`` mode's), the (saturated) residual r_i − r_base
in ``residual`` mode. (Charging the
residual agent for the baseline's effort would reward it for cancelling the baseline; in a
first version it learned exactly that.) The sum over an episode approximates an integral, so
returns do not depend on the control period.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass

import numpy as np

from quadform_env._numba import AVAILABLE as COMPILED
from quadform_env._numba import njit
from quadform_env._validation import check_count, check_name, check_positive, real_array
from quadform_env.control.certificate import stability_certificate
from quadform_env.control.gain_box import DEFAULT_GAIN_BOX, certify_gain_box, gain_box_factors
from quadform_env.physics import layout as L
from quadform_env.sim.engine import Engine
from quadform_env.sim.observation import LINK_SIZE, OWN_SIZE, ObservationLayout
from quadform_env.sim.scenario import Scenario
from quadform_env.sim.settings import configure_actions, configure_law, configure_output_bound, configure_rewards
from quadform_env.sim.stages.commands import ACTION_MODE_CODES, ACTION_SIZES
from quadform_env.sim.stages.outputs import outputs_beyond_numpy, values_within
from quadform_env.sim.stages.rewards import RewardWeights
from quadform_env.sim.team import Team, Termination

ACTION_MODES = tuple(ACTION_MODE_CODES)
#: Default (Δp [m], Δv [m/s], Δa [m/s²], Δψ [rad]) of the ``setpoint`` mode.
DEFAULT_SETPOINT_BOUNDS = (1.0, 0.25, 0.1, 0.5)


@dataclass
class TaskStep:
    """Result of one step of B teams (arrays; the adapters turn them into dicts).

    Attributes:
        observations: (B, N, obs_size) in the task's ``observation_dtype``.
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


#: Largest magnitude of a number the task returns (observations, rewards, metrics,
#: commands). Beyond it (or at NaN/inf) the team's episode ends with
#: ``Termination.OVERFLOW``; the entry is returned clipped to ±OUTPUT_BOUND (NaN as 0), so
#: that float32 casts and squares downstream stay finite.
OUTPUT_BOUND = 1e18


#: Observation dtypes of the task and the environments (their ``observation_dtype`` option).
#: The physics, the metrics and the baseline law compute in float64 whatever the choice;
#: ``float32`` (the environments' default) is what learners consume, ``float64`` (the task's
#: default) keeps the analytic law exact through observations.
OBSERVATION_DTYPES = {"float32": np.float32, "float64": np.float64}


def check_observation_dtype(value) -> type:
    """``np.float32`` or ``np.float64`` from the ``observation_dtype`` option (``"float32"``,
    ``"float64"`` or one of the two numpy types); anything else raises ``ValueError`` naming it."""
    if isinstance(value, str) and value in OBSERVATION_DTYPES:
        return OBSERVATION_DTYPES[value]
    if isinstance(value, (type, np.dtype)) and not isinstance(value, str):
        try:
            dtype = np.dtype(value)
        except TypeError:
            dtype = None
        if dtype in (np.dtype(np.float32), np.dtype(np.float64)):
            return dtype.type
    raise ValueError(f"observation_dtype must be one of {list(OBSERVATION_DTYPES)}, got {value!r}")


def check_actions(actions, shape: tuple[int, ...], what: str = "action", locate=None) -> np.ndarray:
    """``actions`` as a native float64 array of exactly ``shape``: nothing is reshaped or coerced
    (an array in the other byte order, ``">f4"`` say, is converted to native order: the same values).

    Args:
        actions: an array or nested list of real numbers (float or integer dtype; a list holding a
            Python or numpy bool is refused like a bool array, not read as 0 or 1).
        shape: the required shape.
        what: the name in messages (``"action of follower_2"``, ``"actions"``).
        locate: ``index tuple -> text`` naming the agent of an entry (e.g. ``"team 0,
            follower 3"``); by default the index itself.

    Raises:
        TypeError: complex, bool, object or string entries (a bool in a list named where).
        ValueError: another shape, or NaN/inf entries (the message names where).
    """
    try:
        array = np.asarray(actions)
    except ValueError as error:  # ragged nested lists
        raise ValueError(f"{what} must be an array of shape {shape}: {error}") from None
    if array.dtype.kind not in "fiu":
        raise TypeError(f"{what} must hold real numbers (a float or integer array), got dtype {array.dtype}")
    if array.shape != tuple(shape):
        raise ValueError(f"{what} must have shape {tuple(shape)}, got {array.shape}")
    if not isinstance(actions, np.ndarray):
        index = _bool_entry(actions)  # np.asarray reads [True, 0.5] as [1.0, 0.5]
        if index is not None:
            where = locate(index) if locate else str(index)
            raise TypeError(f"{what} must hold real numbers (a float or integer array), got a bool at {where}")
    array = array.astype(np.float64, copy=False)
    if not np.isfinite(array).all():
        bad = [tuple(int(i) for i in index) for index in np.argwhere(~np.isfinite(array))[:3]]
        where = ", ".join(locate(index) if locate else str(index) for index in bad)
        raise ValueError(f"{what} has NaN or inf entries at {where}")
    return array


def _bool_entry(value, index: tuple = ()) -> tuple | None:
    """The index of the first bool (Python or numpy, or a bool array's entry) in a nested list
    or tuple of actions, or None."""
    if isinstance(value, (bool, np.bool_)):
        return index
    if isinstance(value, np.ndarray):
        return index + (0,) * value.ndim if value.dtype == np.bool_ and value.size else None
    if isinstance(value, (list, tuple)):
        for i, entry in enumerate(value):
            found = _bool_entry(entry, index + (i,))
            if found is not None:
                return found
    return None


def follower_locator(num_followers: int, flat: bool = False, batched: bool = True, size: int = 4):
    """``locate`` for :func:`check_actions`: the team and follower of an index into actions
    shaped (B, N, A), (B, A N) (``flat``), (N, A) or (A N,) (``batched=False``), A = ``size``
    entries per follower. A partial of a module-level function, so that the envs holding it pickle."""
    return functools.partial(_locate_follower, flat=bool(flat), batched=bool(batched), size=int(size))


def _locate_follower(index: tuple, flat: bool, batched: bool, size: int) -> str:
    team, rest = (index[0], index[1:]) if batched else (None, index)
    follower, entry = (rest[0] // size, rest[0] % size) if flat else (rest[0], rest[1])
    prefix = "" if team is None else f"team {team}, "
    return f"{prefix}follower_{follower} entry {entry}"


#: :func:`~quadform_env.sim.stages.outputs.values_within` compiled on its own (and cached on
#: disk), for calls from Python
_values_within = njit(cache=True)(getattr(values_within, "py_func", values_within))


def all_finite(array: np.ndarray) -> bool:
    """Whether every entry of a real array is finite (compiled for float32 and float64 in native
    byte order, on the entries as one row: one specialisation per dtype whatever the shape;
    numpy for the rest, big-endian arrays included, which numba cannot type)."""
    if COMPILED and array.dtype.char in "fd" and array.dtype.isnative:
        return _values_within(array.reshape(-1), _FLOAT64_MAX)
    return bool(np.isfinite(array).all())


_FLOAT64_MAX = float(np.finfo(np.float64).max)


def _clip_in_place(array: np.ndarray, teams: np.ndarray, bound: float) -> None:
    part = array[teams]
    np.nan_to_num(part, copy=False, nan=0.0, posinf=bound, neginf=-bound)
    np.clip(part, -bound, bound, out=part)
    array[teams] = part


class FormationTask:
    """B teams of ``scenario`` seen by learning agents.

    Args:
        scenario: the task's physics, graph, formation, leader and limits.
        batch_size: number of teams B.
        max_cycles: control steps before truncation (default: the scenario's horizon).
        action_mode: ``snap``, ``residual``, ``gains`` or ``setpoint`` (module docstring); one
            follower's action has :attr:`action_size` entries (4, 4, 6, 10).
        snap_limit: s_max [m/s⁴], the snap that a = ±1 commands.
        yaw_accel_limit: ψ̈_max [rad/s²].
        reward_weights: :class:`RewardWeights`.
        baseline_variant: law behind ``residual`` mode (``feedforward``; ``printed`` also
            allowed; ``joint`` needs the whole team and is not offered here).
        residual_scale: ρ, the fraction of the limits that a residual action spans.
        gain_box: ``gains`` mode: a number s ≥ 1 (every factor in [1/s, s]) or six (low, high)
            factor pairs for α_p¹ … α_p⁴, α_ψ¹, α_ψ² (certified at construction).
        setpoint_bounds: ``setpoint`` mode: (Δp [m], Δv [m/s], Δa [m/s²], Δψ [rad]), each > 0.
        link_ages: whether observations carry each link block's age (:mod:`~quadform_env.sim.observation`);
            ``None`` (default): exactly when a link effect (delay, loss, switching) is on. ``True``
            in a world without link effects gives ages of 0 (fresh data), ``False`` drops them: a
            policy keeps the observation layout it was trained with in every world.
        observation_dtype: ``"float64"`` (default) or ``"float32"``, the dtype of the observations
            returned (:data:`OBSERVATION_DTYPES`). The engine writes them in it directly; the
            physics, the metrics and the baseline law stay float64 either way.
        backend: ``auto`` (the compiled engine when numba is installed), ``numba``, ``numpy``
            or an :class:`~quadform_env.sim.engine.Engine`.
        action_period: K ≥ 1 (an int, default 1), the control steps one call of :meth:`step`
            holds its actions for (see *Held decisions* below); :attr:`decision_period` =
            K · dt [s]. ``max_cycles`` stays in control steps.
        obstacle_block: whether observations carry the obstacle slots
            (:mod:`~quadform_env.sim.observation`); ``None`` (default): exactly when the scenario
            has obstacles. ``False`` among obstacles gives a policy trained in free space the
            layout it knows (it flies blind to the obstacles, which still end its episodes).

    **Held decisions** (``action_period`` K > 1). One call of :meth:`step` (or
    :meth:`step_checked`) applies the same actions for K control steps: K calls of
    :meth:`control_step`, each one step of the team's kernel for all B teams. For team b:

    - the reward returned is the sum, over the control steps of the call while the team is
      live, of each follower's reward R_i (so returns stay integrals over control steps, and
      the termination penalty counts once);
    - a team whose episode ends at sub-step k < K (it terminates, or reaches ``max_cycles``
      control steps) ends there: the call returns for it the observations, flags and commands
      of sub-step k and the rewards summed up to k; nothing after sub-step k counts for it. Its
      arrays (state, step count, time, metrics, termination bits) are put back as they were
      after sub-step k when the call returns, so :meth:`step_infos`, :meth:`global_state` and
      the adapters' infos describe sub-step k too;
    - the batch steps every team until all have ended or K sub-steps are done: the sub-steps an
      ended team is carried through are computed but not returned (and the internal state of
      its disturbances is not rolled back). An ended team is to be reset before it is stepped
      again; every adapter does so.

    K = 1 is exactly one :meth:`control_step` per call. K larger than ``max_cycles`` is
    allowed: one decision then holds for the rest of the episode, and the call returns once
    every team has ended (after at most ``max_cycles`` control steps from a reset).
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
        backend: str | Engine = "auto",
        gain_box=DEFAULT_GAIN_BOX,
        setpoint_bounds=DEFAULT_SETPOINT_BOUNDS,
        link_ages: bool | None = None,
        observation_dtype="float64",
        action_period: int = 1,
        obstacle_block: bool | None = None,
    ) -> None:
        check_name(action_mode, "action_mode", ACTION_MODES)
        self.action_period = check_count(action_period, "action_period")
        self.observation_dtype = check_observation_dtype(observation_dtype)
        if link_ages is not None and not isinstance(link_ages, (bool, np.bool_)):
            raise TypeError(f"link_ages must be True, False or None, got {link_ages!r}")
        if baseline_variant not in ("feedforward", "printed"):
            raise ValueError(f"baseline_variant must be 'feedforward' or 'printed', got {baseline_variant!r}")
        if action_mode == "gains" and baseline_variant != "feedforward":
            raise ValueError(
                "action_mode 'gains' scales the feedforward law's gains: baseline_variant must be 'feedforward'"
            )
        self.scenario = scenario
        self.team = Team(scenario, batch_size, backend=backend)
        self.batch_size = self.team.batch_size
        self.num_followers = scenario.num_followers
        self.max_cycles = scenario.num_steps if max_cycles is None else check_count(max_cycles, "max_cycles")
        self.action_mode = action_mode
        self.action_size = ACTION_SIZES[action_mode]
        self.baseline_variant = baseline_variant
        self.gain_box = gain_box_factors(gain_box)
        bounds = real_array(setpoint_bounds, "setpoint_bounds")
        if bounds.shape != (4,) or not np.all(np.isfinite(bounds)) or np.any(bounds <= 0):
            raise ValueError(
                f"setpoint_bounds must be four finite numbers > 0 (dp [m], dv [m/s], da [m/s^2], dpsi [rad]), "
                f"got {setpoint_bounds!r}"
            )
        self.setpoint_bounds = bounds
        self.gain_box_certificate = None
        self.residual_scale = check_positive(residual_scale, "residual_scale")
        self.command_limits = np.array(
            [check_positive(snap_limit, "snap_limit")] * 3 + [check_positive(yaw_accel_limit, "yaw_accel_limit")]
        )
        self.reward_weights = RewardWeights() if reward_weights is None else reward_weights
        if not isinstance(self.reward_weights, RewardWeights):
            raise TypeError(f"reward_weights must be a RewardWeights, got {type(self.reward_weights).__name__}")
        team_layout = self.team.layout
        ages = team_layout.link_age if link_ages is None else bool(link_ages)
        if obstacle_block is not None and not isinstance(obstacle_block, (bool, np.bool_)):
            raise TypeError(f"obstacle_block must be True, False or None, got {obstacle_block!r}")
        if obstacle_block and scenario.obstacles is None:
            raise ValueError("obstacle_block=True applies only with obstacles (the obstacles option)")
        sensed = scenario.obstacles is not None and obstacle_block is not False
        slots = scenario.obstacle_sensing.slots if sensed else 0
        #: the observation layout the task returns; the team's own differs when ``link_ages`` asks,
        #: and with obstacles (their block follows the link blocks)
        self.layout = team_layout
        if ages != team_layout.link_age or slots:
            self.layout = ObservationLayout(team_layout.max_degree, ages, obstacle_slots=slots)
        self._relayout = self.layout is not team_layout
        settings = self.team.settings
        configure_output_bound(settings, OUTPUT_BOUND)
        self._check_representable()
        configure_actions(
            settings, ACTION_MODE_CODES[action_mode], self.residual_scale, self.command_limits,
            self.gain_box, self.setpoint_bounds,
        )  # fmt: skip
        configure_rewards(settings, self.reward_weights, self.command_limits)
        if action_mode != "snap":
            configure_law(settings, baseline_variant, scenario.gains)
        if action_mode == "gains":
            self._certify_gain_box()
        elif action_mode != "snap":
            self._warn_if_baseline_unstable()

    def _check_representable(self) -> None:
        """Refuse link weights and slot offsets that cannot give outputs within the bound B on
        returned numbers (:data:`OUTPUT_BOUND` = 1e18), at construction and naming the option,
        rather than at the first reset (which blamed ``initial_state`` and ``leader_reference``):

        - ``topology``: every weight a_ij and H_a^i must be at most B. Each is returned as is, in
          the ``link.weight`` entry of the observations (:mod:`~quadform_env.sim.observation`).
        - ``formation``: every component of every slot offset d_iL must be at most B [m] in
          magnitude. The observations return the follower's position p_i (``own.flat``), which in
          formation is p_L + d_iL, and every start puts the leader at the initial state's
          ``leader_position`` (the origin by default): a larger offset is an output beyond B
          there, and in formation around any leader position within B of the origin.
        """
        bound = self._output_bound
        topology = self.scenario.topology
        adjacency, access = topology.adjacency, topology.leader_access
        largest = max(float(adjacency.data.max(initial=0.0)), float(access.max()))
        if not largest <= bound:
            if float(access.max()) >= float(adjacency.data.max(initial=0.0)):
                where = f"H_a of follower_{int(np.argmax(access))}"
            else:
                k = int(np.argmax(adjacency.data))
                row = int(np.searchsorted(adjacency.indptr, k, side="right") - 1)
                where = f"a_ij of follower_{row} from follower_{int(adjacency.indices[k])}"
            raise ValueError(
                f"topology: link weights must be at most {bound:g} (observations return each weight, and every "
                f"returned number is bounded by {bound:g}), got {largest:g} ({where})"
            )
        offsets = self.scenario.formation.offsets
        worst = np.unravel_index(int(np.argmax(np.abs(offsets))), offsets.shape)
        if not abs(float(offsets[worst])) <= bound:
            raise ValueError(
                f"formation: slot offsets must be at most {bound:g} m per axis (observations return each "
                f"follower's position, p_L + d_iL in formation, and every returned number is bounded by {bound:g}), "
                f"got {float(offsets[worst]):g} m (slot of follower_{int(worst[0])}, axis {'xyz'[int(worst[1])]})"
            )

    def _certify_gain_box(self) -> None:
        """Reject a gain box whose frozen members are not all stable (see the module docstring)."""
        sc = self.scenario
        if sc.num_followers > 500:
            raise ValueError("action_mode 'gains' certifies its gain_box on the whole spectrum: at most 500 followers")
        certificate = certify_gain_box(sc.topology, sc.gains, self.gain_box, sc.control_period)
        if not certificate.stable:
            raise ValueError(
                f"gain_box {self.gain_box.tolist()} is not certified stable for the feedforward law on "
                f"{sc.topology.name} at control_period={sc.control_period} s: {certificate.verdict}; "
                "narrow the gain_box"
            )
        self.gain_box_certificate = certificate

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
    def reset(self, seed=None, teams=None, out: np.ndarray | None = None) -> np.ndarray:
        """New initial states for ``teams`` (indices or a boolean mask; default all); returns all
        observations (B, N, D). ``seed``: an int s (team b gets the seed s + b and its
        episode 0), one seed per team reset, or None (each team its next episode); see
        :meth:`~quadform_env.sim.team.Team.reset`.

        ``out``: the observations :meth:`step` just returned (B, N, D), unchanged since: the rows
        of the teams reset are written into it, the others left as they are, and ``out`` is
        returned. The autoreset of the vector adapters passes it: the engine then recomputes
        only the teams reset (in each piece of teams, the run from the first to the last one),
        where a reset without it recomputes the whole batch (at B = 256, one team's reset
        refreshes one team instead of 256). Keep what you need of the other rows first (a
        terminal observation, say).

        Only the teams reset are judged: the other teams keep their states, and one that ended
        its episode on an output beyond :data:`OUTPUT_BOUND` (its state near 1e290, say) keeps
        ``Termination.OVERFLOW`` and has its outputs returned clipped, as :meth:`step` returned
        them (the refresh of the batch recomputes them from its state).

        Raises:
            ValueError: the initial observations of a team reset are not finite or beyond
                :data:`OUTPUT_BOUND` (an initial state or a leader reference beyond what can be
                represented).
        """
        if out is not None:
            self._check_out(out)
            if not self._relayout:  # the rows are written in place, the other teams left alone
                reset = self.team.reset(seed, teams, out, others_current=True)
                self._judge_reset(reset, out)
                return out
        obs = self._team_observations()
        reset = self.team.reset(seed, teams, obs)
        obs = self._published(obs)
        self._judge_reset(reset, obs)
        if out is None:
            return obs
        out[reset] = obs[reset]  # the team's layout differs from the task's: its rows built apart
        return out

    def _check_out(self, out) -> None:
        """Raise ``ValueError`` unless ``out`` can be the observations of a step (see :meth:`reset`)."""
        shape = (self.batch_size, self.num_followers, self.layout.size)
        if not isinstance(out, np.ndarray) or out.shape != shape or out.dtype != self.observation_dtype:
            found = f"{out.dtype} {out.shape}" if isinstance(out, np.ndarray) else type(out).__name__
            raise ValueError(f"out must be the observations of a step, {self.observation_dtype} {shape}, got {found}")
        if not (out.flags.c_contiguous and out.flags.writeable):
            raise ValueError("out must be C-contiguous and writeable (the observations a step returned)")

    def _judge_reset(self, reset: np.ndarray, obs: np.ndarray) -> None:
        """The initial observations of the teams ``reset`` checked, and the other teams' outputs
        clipped again where their last step overflowed (see :meth:`reset`)."""
        if self.team.beyond_bound:
            bound = self._output_bound
            beyond = outputs_beyond_numpy(self.team.arrays, obs, bound)
            bad = np.flatnonzero(beyond[reset])
            if bad.size:
                raise ValueError(
                    f"the initial observations of team(s) {reset[bad[:5]].tolist()} are not finite or exceed "
                    f"{bound:g}: check initial_state and leader_reference"
                )
            # teams not reset whose last step overflowed: the refresh recomputed their outputs from
            # their states and dropped their OVERFLOW bit; clip those outputs again and set the bit
            self._end_overflowing(obs, None)

    def step(self, actions: np.ndarray) -> TaskStep:
        """Apply normalised actions (B, N, :attr:`action_size`) (finite, real; clipped to [−1, 1])
        to all teams; other shapes, dtypes and NaN/inf raise as in :func:`check_actions`.
        Arrays in either byte order are accepted (big-endian ones are converted to native order,
        which keeps every value). With :attr:`action_period` K > 1 the actions are held for K
        control steps (class docstring).

        Everything returned is finite: a team whose observations, rewards, metrics or
        commands hold NaN/inf or a magnitude above :data:`OUTPUT_BOUND` terminates with
        ``Termination.OVERFLOW`` (and the termination penalty), those entries clipped. The
        engine counts such teams in its step (stage 7), so a step without them costs no check.
        The returned arrays are fresh."""
        shape = (self.batch_size, self.num_followers, self.action_size)
        if (
            not isinstance(actions, np.ndarray)
            or actions.shape != shape
            or actions.dtype.kind not in "fiu"
            or not actions.dtype.isnative
            or not all_finite(actions)
        ):
            locate = follower_locator(self.num_followers, size=self.action_size)
            actions = check_actions(actions, shape, "actions", locate)
        return self.step_checked(actions)

    def step_checked(self, actions: np.ndarray) -> TaskStep:
        """:meth:`step` for actions an adapter has already checked: a real numpy array of shape
        (B, N, :attr:`action_size`), every entry finite. The PettingZoo, Gymnasium team,
        Gymnasium vector and TorchRL adapters check their actions in their own terms (naming
        the agent, the entry or the tensor key) and call this; checking them again took 4 µs
        of a 100 µs PettingZoo step. Nothing is checked here: for any other actions call
        :meth:`step`. Holds the actions for :attr:`action_period` control steps (class docstring)."""
        if self.action_period == 1:
            return self.control_step(actions)
        return self._held_step(actions)

    def _held_step(self, actions: np.ndarray) -> TaskStep:
        """K = :attr:`action_period` control steps with the same actions (the class docstring's
        *Held decisions*)."""
        out = self.control_step(actions)  # fresh arrays: ours to fill
        ended = out.terminated | out.truncated
        saved = np.zeros(self.batch_size, dtype=bool)
        rows: list[tuple[np.ndarray, list[np.ndarray]]] = []  # teams ended early, their arrays then
        for _ in range(1, self.action_period):
            if ended.all():
                break
            new = ended & ~saved
            if new.any():
                index = np.flatnonzero(new)
                rows.append((index, [np.array(x[index]) for x in self._team_rows()]))
                saved |= new
            result = self.control_step(actions)
            live = ~ended
            out.rewards[live] += result.rewards[live]
            out.observations[live] = result.observations[live]
            out.terminated[live] = result.terminated[live]
            out.truncated[live] = result.truncated[live]
            out.commands[live] = result.commands[live]
            ended |= live & (result.terminated | result.truncated)
        for index, values in rows:
            for x, value in zip(self._team_rows(), values, strict=True):
                x[index] = value
        return out

    def _team_rows(self) -> list[np.ndarray]:
        """The per-team arrays (leading axis B) that describe a team after a control step: its
        :class:`~quadform_env.sim.buffers.TeamArrays`, with switching links the effects'
        ``leader_reachable``, with obstacles their clearances and distances."""
        arrays = list(self.team.arrays)
        effects = self.team.effects
        if effects is not None and effects.world.check_leader_reachable[0]:
            arrays.append(effects.world.leader_reachable)
        if self.team.obstacles is not None:  # the infos' clearance (and the distances behind it)
            arrays += [self.team.obstacles.clearance, self.team.obstacles.distance]
        return arrays

    @property
    def decision_period(self) -> float:
        """K · dt [s]: the time one call of :meth:`step` advances a live team by."""
        return self.action_period * self.scenario.control_period

    def control_step(self, actions: np.ndarray) -> TaskStep:
        """One control step of every team with checked actions (as for :meth:`step_checked`),
        whatever :attr:`action_period`: the unit :meth:`step` repeats K times. The scorer
        calls it to hold a policy's decision itself while recording every control step."""
        obs = self._team_observations()
        team = self.team
        team.step(actions, obs)
        obs = self._published(obs)
        rewards = team.rewards.copy()
        if team.obstacles is not None:  # the step's own stages charged the penalty for their events only
            flags = team.arrays.termination
            rewards[flags == int(Termination.OBSTACLE)] -= self.reward_weights.termination
        if team.beyond_bound:
            self._end_overflowing(obs, rewards)
        terminated = team.arrays.termination.astype(bool)  # a third of the time of `!= 0`
        return TaskStep(
            observations=obs,
            rewards=rewards,
            terminated=terminated,
            truncated=(team.arrays.steps >= self.max_cycles) > terminated,  # reached it, and not terminated
            commands=team.follower_commands.copy(),
        )

    def observations(self) -> np.ndarray:
        """(B, N, D) observations of the current state, built from what each follower's links carry."""
        obs = self._team_observations()
        self.team.refresh(obs)
        obs = self._published(obs)
        if self.team.beyond_bound:
            self._end_overflowing(obs, None)
        return obs

    def _end_overflowing(self, obs: np.ndarray, rewards: np.ndarray | None) -> None:
        """End the episode of every team with a non-finite or overflowing output (see
        :meth:`step`) and clip those outputs in place."""
        a = self.team.arrays
        q = self.team.quantities
        outputs = [obs, a.commands, q.slot_distance, q.velocity_distance, q.yaw_error, q.tilt]
        if rewards is not None:
            outputs.append(rewards)
        # the 14-state is checked too (the global state returns it) but not clipped: the
        # physics keeps it, and the episode ends; global_state() returns it clipped
        bound = self._output_bound
        trouble = outputs_beyond_numpy(a, obs, bound)
        for x in outputs:
            _clip_in_place(x, trouble, bound)
        newly = trouble & (a.termination == 0)
        if rewards is not None:
            rewards[newly] -= self.reward_weights.termination
        a.termination[trouble] |= int(Termination.OVERFLOW)

    @property
    def _output_bound(self) -> float:
        """The settings' bound on returned numbers (:data:`OUTPUT_BOUND` unless changed)."""
        return float(self.team.settings[0]["limits"]["output_bound"])

    def _team_observations(self) -> np.ndarray:
        """A buffer for the team's observations (B, N, D_team) in the task's dtype."""
        return np.empty((self.batch_size, self.num_followers, self.team.layout.size), self.observation_dtype)

    def _published(self, obs: np.ndarray) -> np.ndarray:
        """The team's observations in :attr:`layout`: link ages of 0 added (every link carries
        fresh data when no link effect delays it), or the team's link ages dropped, and the
        obstacle block appended (:meth:`~quadform_env.sim.obstacles.TeamObstacles.block`)."""
        if not self._relayout:
            return obs
        out = np.zeros((self.batch_size, self.num_followers, self.layout.size), self.observation_dtype)
        out[..., :OWN_SIZE] = obs[..., :OWN_SIZE]
        width = LINK_SIZE + (1 if self.layout.link_age and self.team.layout.link_age else 0)
        self.layout.links(out)[..., :width] = self.team.layout.links(obs)[..., :width]
        obstacles = self.team.obstacles
        if obstacles is not None and self.layout.obstacle_slots:
            a = self.team.arrays
            positions = a.state[:, : self.num_followers, L.POSITION]
            out[..., self.layout.obstacle_start :] = obstacles.block(positions, a.time, self.observation_dtype)
        return out

    def global_state(self) -> np.ndarray:
        """(B, S) state for centralised critics: every agent's 14 states (leader last), the
        followers' last commands and the leader's command; S = 14 (N + 1) + 4 N + 4; entries
        bounded by :data:`OUTPUT_BOUND` (a state beyond it has ended its episode)."""
        b = self.batch_size
        state = np.concatenate(
            [self.team.state.reshape(b, -1), self.team.follower_commands.reshape(b, -1), self.team.leader_command],
            axis=1,
        )
        return np.clip(state, -OUTPUT_BOUND, OUTPUT_BOUND, out=state)  # bounded like every output

    @property
    def state_size(self) -> int:
        return L.STATE_DIM * (self.num_followers + 1) + 4 * self.num_followers + 4

    def step_infos(self, copy: bool = True) -> dict[str, np.ndarray]:
        """Per-follower metrics of the current state, arrays of shape (B, N) (or (B,)); with
        switching links ``leader_reachable`` (B,) (Lemma 1 on the live links), with obstacles
        ``obstacle_clearance_m`` (B, N) (each follower's least surface distance to one), with presets
        drawn per episode ``disturbance`` (B,) (see :attr:`disturbance_names`).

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
        effects = self.team.effects
        if effects is not None and effects.world.check_leader_reachable[0]:
            infos["leader_reachable"] = effects.world.leader_reachable  # Lemma 1 on the live links
        if effects is not None and len(effects.names) > 1:
            infos["disturbance"] = effects.choice  # index into disturbance_names
        if self.team.obstacles is not None:  # least surface distance to an obstacle [m]
            infos["obstacle_clearance_m"] = self.team.obstacles.clearance[:, : self.num_followers]
        if copy:
            infos = {key: np.array(value) for key, value in infos.items()}
        return infos

    @property
    def disturbance_names(self) -> tuple[str, ...]:
        """Names of the effect sets drawn per episode (``infos["disturbance"]`` indexes them)."""
        effects = self.team.effects
        return ("nominal",) if effects is None else effects.names

    def describe_termination(self, team: int = 0) -> str:
        """Reason the team ended early (``""`` if it did not)."""
        code = int(self.team.quantities.termination[team])
        return "" if code == 0 else Termination(code).describe()


def termination_reason(code: int) -> str:
    """The reason named by a ``termination`` code of the environments' infos (the
    :class:`~quadform_env.sim.team.Termination` bits), e.g. ``"tilt limit, collision"``;
    ``""`` for 0 (no termination). A code with bits no reason has raises ``ValueError``."""
    if isinstance(code, (bool, np.bool_)) or not isinstance(code, (int, np.integer)):
        raise TypeError(f"a termination code is an int, got {type(code).__name__}")
    code = int(code)
    known = sum(int(t) for t in Termination)
    if code < 0 or code & ~known:
        raise ValueError(f"termination code {code} has bits that name no reason (known bits: {known})")
    return "" if code == 0 else Termination(code).describe()


__all__ = [
    "ACTION_MODES",
    "OBSERVATION_DTYPES",
    "FormationTask",
    "RewardWeights",
    "TaskStep",
    "all_finite",
    "check_actions",
    "check_observation_dtype",
    "termination_reason",
]
