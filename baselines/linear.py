r"""A linear snap-mode policy with the consensus law's structure and none of its numbers.

Each follower i computes, from its observation alone, the mean consensus errors of the 14 flat
quantities, C_i / K_i (K_i = H_a^i + Σ_j a_ij), and the mean command of the agents it hears,
u_i = (H_a^i r_L + Σ_j a_ij r_j) / K_i (both :func:`~quadform_env.control.consensus.mean_consensus`),
and commands

.. math::

    \bar r_i = θ_f\, \bar u_i − Σ_{k=1}^{4} θ_k\, C_i(S^k) / K_i, \qquad
    r^4_i = θ_{fψ}\, u^4_i − θ_{ψ1}\, C_i(s^1)/K_i − θ_{ψ2}\, C_i(s^2)/K_i,

clipped to the snap and yaw-acceleration limits (a = clip(r / ℓ, −1, 1)). θ = (θ_f, θ₁ … θ₄,
θ_fψ, θ_ψ1, θ_ψ2) are 8 numbers, the same for x, y and z and for every follower; θ = 0 commands
nothing. The paper's ``feedforward`` law is the point θ = (1, α_p¹ … α_p⁴, 1, α_ψ¹, α_ψ²) =
(1, 0.0938, 0.7813, 2.1875, 2.5, 1, 0.4, 1.3). A follower whose links are all down (K_i = 0, in
the ``links`` world) brakes its own motion with the same numbers, as the consensus law does:
r̄_i = −(θ₂ ṗ_i + θ₃ p̈_i + θ₄ p⃛_i), r⁴_i = −θ_ψ2 ψ̇_i.

:mod:`training.episodic` learns θ from θ = 0 (``--policy linear-snap``): an action
a ∈ [−1, 1]⁸ sets θ = c ⊙ a, c = :data:`THETA_BOUNDS`.

:class:`LinearIntegralPolicy` (``--policy linear-integral``) adds the integral law's fifth level
(:mod:`quadform_env.control.integral`): each follower accumulates its own position consensus
error weighted by θ₀, Z_i[n] = Z_i[n−1] + θ₀ dt C_i(S¹)[n] (Z_i[−1] = 0, held while K_i = 0,
when it brakes), and commands

.. math::

    \bar r_i = θ_f\, \bar u_i − Z_i / K_i − Σ_{k=1}^{4} θ_k\, C_i(S^k) / K_i,

with the same yaw channel: θ = (θ_f, θ₀ … θ₄, θ_fψ, θ_ψ1, θ_ψ2), 9 numbers, bounded by
:data:`INTEGRAL_THETA_BOUNDS`. At θ = (1, α_p⁰ … α_p⁴, 1, α_ψ¹, α_ψ²) it is the
:class:`~baselines.analytic.IntegralPolicy` with those gains (its braking without links
included); at θ₀ = 0 it is the linear snap law.
"""

from __future__ import annotations

import numpy as np

from quadform_env.control.consensus import mean_consensus

from .consensus import _layout_for, predict_agents

#: c, the bound of each θ an action sets (θ = c a): a command weight up to 2, and the gains of
#: (s + ω)⁴ = s⁴ + 4ω s³ + 6ω² s² + 4ω³ s + ω⁴ and (s + ω)² at ω = 1 rad/s, error first.
THETA_BOUNDS = np.array([2.0, 1.0, 4.0, 6.0, 4.0, 2.0, 1.0, 2.0])
#: θ of the paper's ``feedforward`` law (module docstring).
PAPER_THETA = np.array([1.0, 0.0938, 0.7813, 2.1875, 2.5, 1.0, 0.4, 1.3])
#: c of :class:`LinearIntegralPolicy`: the command weight up to 2, the five position gains of
#: (s + ω)⁵ = s⁵ + 5ω s⁴ + 10ω² s³ + 10ω³ s² + 5ω⁴ s + ω⁵ at ω = 1 rad/s (integral first), and
#: the yaw bounds of :data:`THETA_BOUNDS`.
INTEGRAL_THETA_BOUNDS = np.array([2.0, 1.0, 5.0, 10.0, 10.0, 5.0, 2.0, 1.0, 2.0])
#: θ of :class:`LinearIntegralPolicy` that flies the paper's law (θ₀ = 0).
PAPER_INTEGRAL_THETA = np.insert(PAPER_THETA, 1, 0.0)


def law_action(gains) -> np.ndarray:
    """The action a = θ / c of the law with ``gains``: for
    :class:`~quadform_env.control.gains.FollowerGains` the ``feedforward`` law, θ = (1, α_p¹ … α_p⁴,
    1, α_ψ¹, α_ψ²) of :class:`LinearSnapPolicy`; for
    :class:`~quadform_env.control.integral.IntegralGains` the integral law, θ = (1, α_p⁰ … α_p⁴, 1,
    α_ψ¹, α_ψ²) of :class:`LinearIntegralPolicy`. Each entry is clipped to [−1, 1] (a gain beyond
    its bound in :data:`THETA_BOUNDS` or :data:`INTEGRAL_THETA_BOUNDS` is held at it)."""
    theta = np.array([1.0, *gains.position, 1.0, *gains.yaw])
    bounds = INTEGRAL_THETA_BOUNDS if theta.size == INTEGRAL_THETA_BOUNDS.size else THETA_BOUNDS
    return np.clip(theta / bounds, -1.0, 1.0)


class LinearSnapPolicy:
    """The linear law of the module docstring.

    Args:
        theta: (8,) θ, or (P, 8) a population of P policies acting on P teams of ``followers``
            (rows team-major).
        followers: N, the followers per team (needed for a population).
    """

    #: c, the bound of each entry of θ (its size is θ's).
    BOUNDS = THETA_BOUNDS

    def __init__(self, theta, followers: int | None = None) -> None:
        theta = np.asarray(theta, dtype=np.float64)
        size = self.BOUNDS.size
        if theta.ndim not in (1, 2) or theta.shape[-1] != size:
            raise ValueError(f"theta must have shape ({size},) or (P, {size}), got {theta.shape}")
        if not np.all(np.isfinite(theta)):
            raise ValueError("theta must be finite")
        if theta.ndim == 2 and not (isinstance(followers, int) and followers >= 1):
            raise ValueError(f"a population of theta (P, {size}) needs followers (N per team)")
        self.theta = theta
        self.followers = followers
        self.command_limits = np.ones(4)
        self._degree: int | None = None

    @classmethod
    def from_actions(cls, actions, followers: int | None = None) -> LinearSnapPolicy:
        """θ = c ⊙ a for actions a in [−1, 1] ((8,) or (P, 8); 9 for the integral law)."""
        actions = np.asarray(actions, dtype=np.float64)
        if not np.all(np.isfinite(actions)) or np.any(np.abs(actions) > 1.0):
            raise ValueError("actions must be finite and in [-1, 1]")
        return cls(actions * cls.BOUNDS, followers)

    def bind(self, task) -> None:
        """Read the command limits ℓ and the graph's largest degree from ``task``."""
        self.command_limits = np.asarray(task.command_limits, dtype=np.float64)
        self._degree = task.scenario.topology.max_degree

    def _rows_theta(self, rows: int) -> np.ndarray:
        """θ of each of ``rows`` observation rows, (rows, size)."""
        theta = self.theta if self.theta.ndim == 1 else np.repeat(self.theta, self.followers, axis=0)
        if theta.ndim == 2 and theta.shape[0] != rows:
            p = self.theta.shape[0]
            raise ValueError(f"a population of {p} policies acts on {p} teams of {self.followers}: got {rows} rows")
        return np.broadcast_to(theta, (rows, self.BOUNDS.size))

    def _consensus(self, obs: np.ndarray):
        """The layout's view of ``obs`` and its :func:`mean_consensus` (errors, heard, linked)."""
        view = _layout_for(obs.shape[-1], self._degree).unpack(obs)[0]
        return view, *mean_consensus(view)

    def commands(self, obs: np.ndarray, episode_start=None) -> np.ndarray:
        """r (K, 4) [m/s⁴, rad/s²] for observations (K, D) (``episode_start`` is for the stateful
        :class:`LinearIntegralPolicy`)."""
        view, errors, heard, linked = self._consensus(obs)
        theta = self._rows_theta(obs.shape[0])
        return _linear_commands(theta[:, :5], theta[:, 5:], errors, heard, linked, view.own)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's protocol: actions (K, 4) for observations (K, D), (4,) for (D,), or a PettingZoo dict."""
        if isinstance(observation, dict):
            return predict_agents(self.predict, observation, state, episode_start)
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        r = self.commands(obs[None] if single else obs, None if episode_start is None else np.atleast_1d(episode_start))
        actions = np.clip(r / self.command_limits, -1.0, 1.0)
        return (actions[0] if single else actions), state

    def __repr__(self) -> str:
        return f"LinearSnapPolicy(theta {'x'.join(map(str, self.theta.shape))})"


def _linear_commands(position, yaw, errors, heard, linked, own, integral=None) -> np.ndarray:
    """r (K, 4) of the linear law: ``position`` (K, 5) = (θ_f, θ₁ … θ₄), ``yaw`` (K, 3) =
    (θ_fψ, θ_ψ1, θ_ψ2), the mean errors (K, 14) and heard commands (K, 4), and, for the integral
    law, its term θ₀ Z / K (K, 3) to subtract. Where ``linked`` is False the follower brakes its
    own flat state ``own`` (K, 14): r̄ = −(θ₂ ṗ + θ₃ p̈ + θ₄ p⃛), r⁴ = −θ_ψ2 ψ̇."""
    levels = errors[:, :12].reshape(-1, 4, 3)
    r = np.empty((errors.shape[0], 4))
    r[:, :3] = position[:, :1] * heard[:, :3] - np.einsum("kl,klj->kj", position[:, 1:5], levels)
    if integral is not None:
        r[:, :3] -= integral
    r[:, 3] = yaw[:, 0] * heard[:, 3] - yaw[:, 1] * errors[:, 12] - yaw[:, 2] * errors[:, 13]
    isolated = ~linked
    if np.any(isolated):
        motion = own[isolated, 3:12].reshape(-1, 3, 3)
        r[isolated, :3] = -np.einsum("kl,klj->kj", position[isolated, 2:5], motion)
        r[isolated, 3] = -yaw[isolated, 2] * own[isolated, 13]
    return r


class LinearIntegralPolicy(LinearSnapPolicy):
    """The linear law with the integral level (module docstring), optionally on a schedule.

    Args:
        theta: (9,) θ; (S, 9) a schedule of S segments; (P, 9) or (P, S, 9) a population of P
            policies acting on P teams of ``followers`` (rows team-major).
        followers: N, the followers per team (needed for a population).
        dt: the decision period [s] (the accumulator's step; :meth:`bind` reads it from the task).
        segment_starts_s: (S,) start times [s] of the segments, the first 0, increasing: a row
            flies θ_s, s = max{k : t_k ≤ t}, t its episode clock (decisions × dt), as
            :class:`~baselines.held.HeldActionPolicy` does.

    The integral level is Z_i[n] = Z_i[n−1] + θ₀(t) dt C_i(S¹)[n], the command's term −Z_i/K_i:
    for a constant θ₀ it is θ₀ times the accumulated error of the module docstring, and a
    segment with θ₀ = 0 accumulates nothing (no wind-up before the integral level starts).

    Stateful like :class:`~baselines.analytic.IntegralPolicy`: one accumulator Z (3,) and one
    clock per observation row, zeroed where ``episode_start`` is true, whenever the number of
    rows changes, and by :meth:`bind` and :meth:`reset`.
    """

    BOUNDS = INTEGRAL_THETA_BOUNDS

    def __init__(self, theta, followers: int | None = None, dt: float = 0.05, segment_starts_s=(0.0,)) -> None:
        theta = np.asarray(theta, dtype=np.float64)
        starts = np.asarray(segment_starts_s, dtype=np.float64)
        if starts.ndim != 1 or starts.size < 1 or starts[0] != 0.0 or np.any(np.diff(starts) <= 0):
            raise ValueError(f"segment_starts_s must start at 0 and increase, got {segment_starts_s!r}")
        size, segments, population = self.BOUNDS.size, starts.size, followers is not None
        shapes = {
            (False, 1): (size,),
            (False, 2): (segments, size),
            (True, 2): (None, size),
            (True, 3): (None, segments, size),
        }
        expected = shapes.get((population, theta.ndim))
        if expected is None or any(e is not None and e != n for e, n in zip(expected, theta.shape, strict=True)):
            raise ValueError(
                f"theta must have shape ({size},) or ({segments}, {size}) for {segments} segment(s), or "
                f"(P, {size}) or (P, {segments}, {size}) with followers, got {theta.shape}"
            )
        if theta.ndim == 2 and population and segments != 1:
            raise ValueError(f"a population of {segments} segments needs theta (P, {segments}, {size})")
        if not np.all(np.isfinite(theta)):
            raise ValueError("theta must be finite")
        if population and not (isinstance(followers, int) and followers >= 1):
            raise ValueError(f"a population of theta (P, ..., {size}) needs followers (N per team)")
        super().__init__(theta.reshape(-1, size)[0])  # the base's limits and graph; θ is kept whole below
        self.theta = theta
        self.followers = followers
        self.segment_starts_s = starts
        #: θ as (P or 1, S, 9)
        self._table = theta.reshape(-1 if population else 1, segments, size)
        self.dt = float(dt)
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
        self._accumulator: np.ndarray | None = None
        self._decisions: np.ndarray | None = None

    @classmethod
    def from_actions(cls, actions, followers: int | None = None, segment_starts_s=(0.0,)) -> LinearIntegralPolicy:
        """θ = c ⊙ a for actions a in [−1, 1] of θ's shapes."""
        actions = np.asarray(actions, dtype=np.float64)
        if not np.all(np.isfinite(actions)) or np.any(np.abs(actions) > 1.0):
            raise ValueError("actions must be finite and in [-1, 1]")
        return cls(actions * cls.BOUNDS, followers, segment_starts_s=segment_starts_s)

    def bind(self, task) -> None:
        """Read the limits and the graph (:meth:`LinearSnapPolicy.bind`), the decision period
        (control period × ``action_period``) as dt, and zero the accumulators and clocks."""
        super().bind(task)
        self.dt = float(task.decision_period)
        self.reset()

    def reset(self) -> None:
        """Zero every accumulator and clock (a new episode)."""
        self._accumulator = None
        self._decisions = None

    @property
    def accumulator(self) -> np.ndarray | None:
        """Z (K, 3) after the last call on K rows (None before the first)."""
        return self._accumulator

    def _rows_theta(self, rows: int) -> np.ndarray:
        """θ of each row at its clock's segment, (rows, 9)."""
        p = self._table.shape[0]
        if self.followers is not None and rows != p * self.followers:
            raise ValueError(f"a population of {p} policies acts on {p} teams of {self.followers}: got {rows} rows")
        team = np.zeros(rows, np.int64) if self.followers is None else np.arange(rows) // self.followers
        times = self._decisions * self.dt
        segment = np.searchsorted(self.segment_starts_s, times + 1e-9, side="right") - 1
        return self._table[team, segment]

    def commands(self, obs: np.ndarray, episode_start=None) -> np.ndarray:
        """r (K, 4) [m/s⁴, rad/s²] for observations (K, D); advances Z and the clocks."""
        view, errors, heard, linked = self._consensus(obs)
        rows = obs.shape[0]
        if self._accumulator is None or self._accumulator.shape[0] != rows:
            self._accumulator = np.zeros((rows, 3))
            self._decisions = np.zeros(rows, np.int64)
        elif episode_start is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(rows)
            self._accumulator[start] = 0.0
            self._decisions[start] = 0
        theta = self._rows_theta(rows)
        self._decisions += 1
        k_norm = view.leader_weight + view.neighbour_weight.sum(axis=-1)
        self._accumulator += np.where(linked[:, None], theta[:, 1:2] * (self.dt * k_norm[:, None] * errors[:, :3]), 0.0)
        integral = self._accumulator / np.where(linked, k_norm, 1.0)[:, None]
        position = theta[:, [0, 2, 3, 4, 5]]
        return _linear_commands(position, theta[:, 6:], errors, heard, linked, view.own, integral)

    def __repr__(self) -> str:
        shape = "x".join(map(str, self.theta.shape))
        return f"LinearIntegralPolicy(theta {shape}, segments at {self.segment_starts_s.tolist()} s, dt={self.dt})"


def is_hurwitz_on(theta, spectrum) -> bool:
    """Whether θ's feedback polynomials s⁴ + λ(θ₄ s³ + θ₃ s² + θ₂ s + θ₁) and s² + λ(θ_ψ2 s +
    θ_ψ1) are Hurwitz for every eigenvalue λ of ``spectrum`` (real parts of K⁻¹(L + H̄)): the
    continuous-time error modes of the law *without* its command weights (θ_f = θ_fψ = 0, the
    leader at rest). The paper's gains fail it (its printed law, which has no feed-forward, is
    unstable on the default graph); it is a filter for random starts, not a certificate."""
    from quadform_env.control.gains import NotHurwitzError, check_hurwitz

    theta = np.asarray(theta, dtype=np.float64)
    try:
        for lam in np.asarray(spectrum, dtype=np.float64):
            check_hurwitz(lam * theta[1:5], "theta position")
            check_hurwitz(lam * theta[6:8], "theta yaw")
    except NotHurwitzError:
        return False
    return True


def random_stable_action(rng: np.random.Generator, spectrum, tries: int = 100_000) -> np.ndarray:
    """An action a ~ U[−1, 1]⁸, redrawn until θ = c ⊙ a passes :func:`is_hurwitz_on` (a random
    start that is not the law's: about 1 draw in 900 passes on the default team's graph)."""
    for _ in range(tries):
        action = rng.uniform(-1.0, 1.0, THETA_BOUNDS.size)
        if is_hurwitz_on(action * THETA_BOUNDS, spectrum):
            return action
    raise RuntimeError(f"no stable draw in {tries} tries")
