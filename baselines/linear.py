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
(1, 0.0938, 0.7813, 2.1875, 2.5, 1, 0.4, 1.3). A follower without links (K_i = 0) commands
nothing.

:mod:`training.episodic` learns θ from θ = 0 (``--policy linear-snap``): an action
a ∈ [−1, 1]⁸ sets θ = c ⊙ a, c = :data:`THETA_BOUNDS`.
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


def law_action(gains) -> np.ndarray:
    """The action a = θ / c of the ``feedforward`` law with ``gains`` (a
    :class:`~quadform_env.control.gains.FollowerGains`): θ = (1, α_p¹ … α_p⁴, 1, α_ψ¹, α_ψ²),
    each entry clipped to [−1, 1] (a gain beyond its bound in :data:`THETA_BOUNDS` is held at it)."""
    theta = np.array([1.0, *gains.position, 1.0, *gains.yaw])
    return np.clip(theta / THETA_BOUNDS, -1.0, 1.0)


class LinearSnapPolicy:
    """The linear law of the module docstring.

    Args:
        theta: (8,) θ, or (P, 8) a population of P policies acting on P teams of ``followers``
            (rows team-major).
        followers: N, the followers per team (needed for a population).
    """

    def __init__(self, theta, followers: int | None = None) -> None:
        theta = np.asarray(theta, dtype=np.float64)
        if theta.ndim not in (1, 2) or theta.shape[-1] != THETA_BOUNDS.size:
            raise ValueError(f"theta must have shape (8,) or (P, 8), got {theta.shape}")
        if not np.all(np.isfinite(theta)):
            raise ValueError("theta must be finite")
        if theta.ndim == 2 and not (isinstance(followers, int) and followers >= 1):
            raise ValueError("a population of theta (P, 8) needs followers (N per team)")
        self.theta = theta
        self.followers = followers
        self.command_limits = np.ones(4)
        self._degree: int | None = None

    @classmethod
    def from_actions(cls, actions, followers: int | None = None) -> LinearSnapPolicy:
        """θ = c ⊙ a for actions a in [−1, 1] ((8,) or (P, 8))."""
        actions = np.asarray(actions, dtype=np.float64)
        if not np.all(np.isfinite(actions)) or np.any(np.abs(actions) > 1.0):
            raise ValueError("actions must be finite and in [-1, 1]")
        return cls(actions * THETA_BOUNDS, followers)

    def bind(self, task) -> None:
        """Read the command limits ℓ and the graph's largest degree from ``task``."""
        self.command_limits = np.asarray(task.command_limits, dtype=np.float64)
        self._degree = task.scenario.topology.max_degree

    def commands(self, obs: np.ndarray) -> np.ndarray:
        """r (K, 4) [m/s⁴, rad/s²] for observations (K, D)."""
        errors, heard, linked = mean_consensus(_layout_for(obs.shape[-1], self._degree).unpack(obs)[0])
        theta = self.theta if self.theta.ndim == 1 else np.repeat(self.theta, self.followers, axis=0)
        if theta.ndim == 2 and theta.shape[0] != obs.shape[0]:
            p = self.theta.shape[0]
            rows = obs.shape[0]
            raise ValueError(f"a population of {p} policies acts on {p} teams of {self.followers}: got {rows} rows")
        theta = np.broadcast_to(theta, (obs.shape[0], THETA_BOUNDS.size))
        levels = errors[:, :12].reshape(-1, 4, 3)
        r = np.empty((obs.shape[0], 4))
        r[:, :3] = theta[:, :1] * heard[:, :3] - np.einsum("kl,klj->kj", theta[:, 1:5], levels)
        r[:, 3] = theta[:, 5] * heard[:, 3] - theta[:, 6] * errors[:, 12] - theta[:, 7] * errors[:, 13]
        return np.where(linked[:, None], r, 0.0)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's protocol: actions (K, 4) for observations (K, D), (4,) for (D,), or a PettingZoo dict."""
        if isinstance(observation, dict):
            return predict_agents(self.predict, observation, state, episode_start)
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        actions = np.clip(self.commands(obs[None] if single else obs) / self.command_limits, -1.0, 1.0)
        return (actions[0] if single else actions), state

    def __repr__(self) -> str:
        return f"LinearSnapPolicy(theta {'x'.join(map(str, self.theta.shape))})"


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
