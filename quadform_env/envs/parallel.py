"""PettingZoo parallel environment of the formation task (one team)."""

from __future__ import annotations

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv

from quadform_env._validation import check_count, check_seed
from quadform_env.task.config import build_task
from quadform_env.task.task import all_finite, check_actions

from .render import RENDER_MODES, TeamRenderingMixin
from .spaces import observation_space


def agent_names(num_followers: int) -> list[str]:
    return [f"follower_{i}" for i in range(num_followers)]


class FormationParallelEnv(TeamRenderingMixin, ParallelEnv):
    r"""Formation flight of nonlinear quadrotors behind a leader.

    ## Description

    A team of N followers and one leader, each the 14-state quadrotor of Soltanpour &
    Hooshmand with the feedback-linearisation inner loop built in: an agent's action is a
    *virtual input*, the snap of its position and the acceleration of its yaw (p'''' = r̄,
    ψ'' = r⁴ to RK4 accuracy). The leader belongs to the environment and flies law (21) with
    the chosen x/y reference. Each follower must reach and hold its slot ``p_L + d_iL`` while
    seeing only what its communication links carry. Frame: the paper's, z pointing down.

    ## Agents

    ``follower_0 … follower_{N−1}``; all act at once every control period.

    ## Action Space

    ``Box(-1, 1, (4,), float32)`` per follower: (snap x, snap y, snap z, yaw acceleration),
    clipped elementwise to [−1, 1] and scaled by ``snap_limit`` [m/s⁴] and
    ``yaw_accel_limit`` [rad/s²] (default 1 and 1). ``action_mode="snap"`` commands the
    virtual input itself; ``"residual"`` adds it to the reference consensus law's command and
    saturates the sum at the limits. Two modes act through the law instead (see
    :mod:`quadform_env.task.task` for the equations): ``"gains"``, ``Box(-1, 1, (6,))``, scales the
    law's gains α_p¹ … α_p⁴, α_ψ¹, α_ψ² by log-scale factors inside a certified ``gain_box``; and
    ``"setpoint"``, ``Box(-1, 1, (10,))``, offsets the follower's slot, velocity, acceleration
    (3 each) and heading before the law, within ``setpoint_bounds``. In both, zero is the law.
    float64 actions are used at full precision. NaN or inf entries, a wrong shape, an unknown or
    a missing agent raise ``ValueError``; complex, bool or object actions ``TypeError`` (each
    message names the agent). In the AEC view (``formation_v0.env()``) each action is checked
    at its own agent's turn, and a refused action leaves the environment as it was.

    ## Observation Space

    ``Box(low, high, (18 + 20 (M + 1),), float32)`` with M the largest degree of the graph
    (78 on the paper's ring; 18 + 21 (M + 1) with link ages, ``link_ages``). The physics runs
    in float64 and ``observation_dtype="float64"`` returns it unrounded (the analytic law is
    then exact through observations). Slot 0 of the link blocks is the leader, filled only for
    followers that hear it; slots 1 … M are the neighbours, zero-padded with mask 0. The bounds
    follow from the safety limits (E = ``max_formation_error``, thrust ζ within κ_lo … κ_hi M g,
    tilt limit θ_max, c = cos θ_max, rate limit ω_max) and the command limits ℓ (derivation in
    :mod:`quadform_env.envs.spaces`); "∞" marks entries that no limit bounds.

    ===================  ====  ===========================================  ============  =============================
    entries              size  content                                      unit          bounds
    ===================  ====  ===========================================  ============  =============================
    0-2                  3     own position p (absolute)                    m             ∞
    3-5                  3     own velocity p'                              m/s           ∞
    6-8                  3     own acceleration p'' = g e₃ − (ζ/M) a        m/s²          x, y: ±κ_hi g sin θ_max;
                                                                                          z: g − κ_hi g … g − κ_lo g c
    9-11                 3     own jerk p'''                                m/s³          ∞
    12                   1     own yaw ψ (not wrapped)                      rad           ∞
    13                   1     own yaw rate ψ'                              rad/s         ±ω_max
    14-17                4     own last command                             m/s⁴, rad/s²  ±ℓ
    per link: +0         1     mask (1 = link present)                      —             0 … 1
    per link: +1         1     weight (H_a^i for the leader, a_ij else)     —             0 … max H_a, 0 … max a_ij
    per link: +2 … +4    3     other − own position, slot offsets removed   m             leader ±E, neighbour ±2E
    per link: +5 … +7    3     other − own velocity                         m/s           ∞
    per link: +8 … +10   3     other − own acceleration                     m/s²          ± the own range's width
    per link: +11 … +13  3     other − own jerk                             m/s³          ∞
    per link: +14        1     other − own yaw (not wrapped)                rad           ∞
    per link: +15        1     other − own yaw rate                         rad/s         ±2 ω_max
    per link: +16 … +19  4     leader: its current command; neighbour: its  m/s⁴, rad/s²  leader ∞ (law (21) is not
                               last command                                               saturated), neighbour ±ℓ
    ===================  ====  ===========================================  ============  =============================

    Every observation of a state inside the safety limits lies in the box; the one that comes
    with ``terminated=True`` shows the state that broke a limit and may lie outside it (a yaw
    rate above ω_max, say). Wrappers that need finite bounds on every entry (SuperSuit's
    ``normalize_obs_v0``) still refuse the box; normalise with running statistics instead
    (SB3's ``VecNormalize``).

    :meth:`state` gives the global state (all 14-states, all commands) for centralised
    critics. The names of all entries: ``env.unwrapped.task.layout.names()``.

    ## Rewards

    Per follower and step: ``−dt (w_p ‖e_i‖ + w_v ‖ė_i‖ + w_ψ |ψ_i − ψ_L| + w_u ‖u_i/ℓ‖²)``
    with ``e_i = p_i − p_L − d_iL`` and ``u_i`` the agent's own part of its command (the
    command in ``snap`` mode, the residual in ``residual`` mode), minus ``w_T`` when the
    episode terminates; defaults
    w_p = 1, w_v = 0.1, w_ψ = 0.1, w_u = 0.01, w_T = 50 (:class:`~quadform_env.task.RewardWeights`).

    ## Starting State

    ``scenario="train"``: everyone hovering, the leader at the origin, followers uniformly
    within 1 m of their slots (pairwise ≥ 0.5 m apart), yaws within ±0.5 rad.
    ``scenario="paper"``: the paper's fixed initial state (formation error 3.08 m).

    ## Episode End

    Termination (all agents at once; ``infos[agent]["termination"]`` holds the reason's
    :class:`~quadform_env.sim.team.Termination` bits as an int, 0 while running, and
    :func:`~quadform_env.task.task.termination_reason` names them; infos hold numbers only): inner-loop
    singularity (thrust near zero or roll near ±90°), non-finite state, a non-finite or
    overflowing output (any returned number beyond ±1e18; it is returned clipped), tilt above 60°,
    thrust outside 0.1 … 3 M g, an Euler rate above 10 rad/s, a slot error above 100 m, or two
    agents closer than ``collision_distance`` (0.2 m in training). Truncation after
    ``max_cycles`` control steps (600 in training, 10 000 in the paper scenario).

    ## Copies

    ``pickle`` and ``copy.deepcopy`` copy the whole environment at any point, mid-episode
    included: the teams' states, step counters, last commands and the random generator of the
    initial states (and of the disturbances' per-step draws). The copy shares nothing with the
    original and, given the same actions, returns the same observations, rewards, flags and
    infos bit for bit, through later resets without a seed. Not copied: the window and the
    trail of the renderer (rebuilt at the next frame) and a video being recorded (the copy
    records none until its own :meth:`start_video`). The AEC view (``formation_v0.env()``)
    copies the same way, with its turn order.

    ## Arguments

    ``scenario`` ("train", "paper" or a Scenario), ``num_followers``, ``topology`` (name or
    Topology), ``topology_seed`` (seed of the ``random`` and ``geometric`` topologies, default
    0: the same options give the same graph), ``formation`` (name or Formation),
    ``leader_reference``, ``control_period``, ``substeps``, ``max_cycles``, ``action_period``
    (the control steps one step's actions are held for, default 1; see
    :class:`~quadform_env.task.task.FormationTask`), ``initial_state`` ("scatter", "paper" or an
    InitialState), ``action_mode``, ``snap_limit``,
    ``yaw_accel_limit``, ``reward_weights``, ``baseline_variant``, ``limits`` (SafetyLimits or
    a mapping of its fields), ``collision_distance``, ``disturbances``, ``link_ages``,
    ``observation_dtype`` ("float32", default, or "float64"), ``render_mode`` ("human" or
    "rgb_array"). Unknown arguments raise ``TypeError``; counts must be integers and names
    non-empty strings from their lists (``TypeError``/``ValueError`` naming the option).

    ## Version History

    * v0: initial release; the observation box got finite bounds where the limits give them
      (the observations themselves are unchanged).
      Hardening (same dynamics, rewards and observations): random topologies are drawn from
      ``topology_seed`` (default 0) instead of an unseeded generator; an output beyond ±1e18
      or non-finite ends the episode with the reason "non-finite or overflowing output".
      Learning release (before 0.2.0): observations are float32 by default
      (``observation_dtype="float64"`` restores float64) and ``infos[agent]["termination"]`` is
      the int code of the reason, not its text.
    """

    metadata = {"render_modes": list(RENDER_MODES), "name": "formation_v0", "is_parallelizable": True}

    def __init__(self, render_mode: str | None = None, **options) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"unknown render_mode {render_mode!r}; choose one of {list(RENDER_MODES)}")
        self.options = dict(options)
        options.setdefault("observation_dtype", "float32")
        self.task = build_task(batch_size=1, **options)
        self.observation_dtype = self.task.observation_dtype
        self.render_mode = render_mode
        self.possible_agents = agent_names(self.task.num_followers)
        self.agents: list[str] = []
        self._index = {agent: i for i, agent in enumerate(self.possible_agents)}
        self._observations: np.ndarray | None = None
        self.metadata = dict(self.metadata, render_fps=max(1, round(1.0 / self.task.decision_period)))
        space = observation_space(self.task, self.observation_dtype)
        self.observation_spaces = {agent: space for agent in self.possible_agents}
        self.action_spaces = {
            agent: gymnasium.spaces.Box(-1.0, 1.0, (self.task.action_size,), np.float32)
            for agent in self.possible_agents
        }
        self.state_space = gymnasium.spaces.Box(-np.inf, np.inf, (self.task.state_size,), np.float64)

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent: str) -> gymnasium.spaces.Box:
        """The same space object on every call (PettingZoo seeds spaces per agent)."""
        self._check_agent(agent)
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> gymnasium.spaces.Box:
        self._check_agent(agent)
        return self.action_spaces[agent]

    @property
    def max_cycles(self) -> int:
        return self.task.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        self.task.max_cycles = check_count(value, "max_cycles")

    # ---------------------------------------------------------------- dynamics
    def reset(self, seed: int | None = None, options: dict | None = None):
        """New episode; ``seed`` (an int >= 0) starts the stream it names at its first episode,
        None goes on to the stream's next episode (a bool, a float or a negative int raise,
        naming it)."""
        self._observations = self.task.reset(check_seed(seed))[0]
        self.agents = self.possible_agents[:]
        self._render_after_reset()
        observations = dict(zip(self.agents, self._observations, strict=True))
        infos = self._infos(np.zeros((self.task.num_followers, 4)), 0)
        return observations, infos

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode is over (or reset() was not called): call reset() first")
        array = self._action_array(actions)  # checked: float64 (N, A), finite
        result = self.task.step_checked(array[None])
        self._observations = result.observations[0]
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        agents = self.agents
        observations = dict(zip(agents, self._observations, strict=True))
        rewards = dict(zip(agents, result.rewards[0].tolist(), strict=True))
        terminations = dict.fromkeys(agents, terminated)
        truncations = dict.fromkeys(agents, truncated)
        infos = self._infos(result.commands[0], int(self.task.team.quantities.termination[0]))
        if terminated or truncated:
            self.agents = []
        self._render_after_step()
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """Global state (S,) for centralised critics; see ``FormationTask.global_state``."""
        return self.task.global_state()[0]

    # ----------------------------------------------------------------- helpers
    def _check_agent(self, agent: str) -> None:
        if agent not in self._index:
            raise ValueError(
                f"unknown agent {agent!r}; agents are {self.possible_agents[0]} … {self.possible_agents[-1]}"
            )

    def _action_array(self, actions: dict) -> np.ndarray:
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        if len(actions) == len(self.agents) == self.task.num_followers:  # fast path: every agent acts
            try:
                values = [actions[agent] for agent in self.possible_agents]
            except KeyError:
                values = None
            # float arrays only: a list may hold bools or complex numbers that np.array would coerce
            if values is not None and all(type(v) is np.ndarray and v.dtype.kind == "f" for v in values):
                try:
                    array = np.array(values, dtype=np.float64)
                except ValueError:
                    array = None
                shape = (self.task.num_followers, self.task.action_size)
                if array is not None and array.shape == shape and all_finite(array):
                    return array
        return self._checked_action_array(actions)

    def check_action(self, agent: str, action) -> np.ndarray:
        """``action`` of ``agent`` as float64 (A,) (A = 4, or 6 and 10 in the ``gains`` and
        ``setpoint`` modes), or the error that names the agent: the check of :meth:`step`, for
        one agent (the AEC view calls it at the agent's turn)."""
        self._check_agent(agent)
        size = self.task.action_size
        return check_actions(action, (size,), f"action of {agent}", lambda index: f"entry {index[0]}")

    def _checked_action_array(self, actions: dict) -> np.ndarray:
        """The slow path, which names the agent at fault."""
        unknown = [a for a in actions if a not in self._index]
        if unknown:
            raise ValueError(f"unknown agent(s) {unknown}; agents are {self.possible_agents}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"missing actions for agent(s) {missing}")
        size = self.task.action_size
        array = np.empty((self.task.num_followers, size))
        for agent, action in actions.items():
            array[self._index[agent]] = self.check_action(agent, action)
        return array

    def _infos(self, commands: np.ndarray, termination: int) -> dict:
        """One dict per agent: its entries of :meth:`FormationTask.step_infos` as Python
        numbers, its command (4,) and the team's time and termination code. Read straight from
        the team's quantities (the metrics dict and its arrays cost 40 % more)."""
        team = self.task.team
        q = team.quantities
        slot, velocity = q.slot_distance[0].tolist(), q.velocity_distance[0].tolist()
        yaw, tilt = q.yaw_error[0].tolist(), q.tilt[0, :-1].tolist()
        time = float(team.arrays.time[0])
        rows = zip(self.agents, slot, velocity, yaw, tilt, commands, strict=True)
        infos = {
            agent: {
                "slot_error_m": s,
                "velocity_error_mps": v,
                "yaw_error_rad": abs(y),
                "tilt_rad": t,
                "command": command,
                "time_s": time,
                "termination": termination,
            }
            for agent, s, v, y, t, command in rows
        }
        if team.effects is not None:  # the team's entries: Lemma 1 on the live links, the preset drawn
            metrics = self.task.step_infos(copy=False)
            extra = {key: metrics[key][0].item() for key in ("leader_reachable", "disturbance") if key in metrics}
            for info in infos.values():
                info.update(extra)
        return infos
