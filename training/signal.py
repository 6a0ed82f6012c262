"""How much one step's action says about the return: the credit-assignment signal of a task.

Runs the law-shaped action modes under random exploration, a_t ~ N(μ, σ²) per follower, entry
and step (clipped to [−1, 1]), and measures per action entry k the correlation between the
exploration noise a_t,k − μ_k and the discounted return-to-go G_t = Σ_{s≥t} γ^{s−t} R_s, with the
batch mean of G_t at the same t as the baseline:

    corr_k = corr(a_t,k − μ_k, G_t − mean_b G_t),    t-statistic ≈ corr_k √(samples).

A policy gradient estimates exactly this covariance, so a t-statistic near 1 per batch of
transitions means the gradient of one PPO update is mostly noise, however clear the gain of a
constant shift of μ is (which the constant-action scores below show).

Usage::

    python -m training.signal --mode gains --teams 32 --std 0.3 --gamma 0.995
"""

from __future__ import annotations

import argparse
import shlex
import sys

import numpy as np


def credit_signal(
    action_mode: str = "gains",
    teams: int = 32,
    std: float = 0.3,
    gamma: float = 0.995,
    mean: float = 0.0,
    seed: int = 0,
    team_reward: bool = True,
    **options,
) -> dict:
    """Per action entry: ``corr`` and ``t`` (see the module docstring) over one episode of
    ``teams`` teams, exploring around μ = ``mean`` (every entry); ``samples`` is the number of
    follower transitions."""
    from quadform_env.envs.sb3 import FormationVecEnv

    env = FormationVecEnv(num_teams=teams, seed=seed, team_reward=team_reward, action_mode=action_mode, **options)
    rng = np.random.default_rng(seed + 1)
    env.reset()
    steps, n, size = env.task.max_cycles, env.num_envs, env.task.action_size
    noise = np.zeros((steps, n, size))
    rewards = np.zeros((steps, n))
    for t in range(steps):
        actions = np.clip(mean + std * rng.standard_normal((n, size)), -1.0, 1.0)
        noise[t] = actions - mean
        _, rewards[t], _, _ = env.step(actions.astype(np.float32))
    to_go = np.zeros_like(rewards)
    running = np.zeros(n)
    for t in range(steps - 1, -1, -1):
        running = rewards[t] + gamma * running
        to_go[t] = running
    centred = (to_go - to_go.mean(axis=1, keepdims=True)).ravel()
    out = {"samples": int(centred.size), "corr": [], "t": []}
    for k in range(size):
        corr = float(np.corrcoef(noise[:, :, k].ravel(), centred)[0, 1])
        out["corr"].append(corr)
        out["t"].append(corr * float(np.sqrt(centred.size)))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m training.signal", description=__doc__.split("\n\n")[0])
    parser.add_argument("--mode", default="gains", choices=["gains", "setpoint", "residual", "snap"])
    parser.add_argument("--teams", type=int, default=32)
    parser.add_argument("--std", type=float, default=0.3, help="exploration std of the normalised action")
    parser.add_argument("--gamma", type=float, default=0.995)
    parser.add_argument("--mean", type=float, default=0.0, help="the exploration's mean μ (every entry)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.teams < 1 or not 0.0 < args.std or not 0.0 < args.gamma <= 1.0:
        parser.error("need --teams >= 1, --std > 0 and 0 < --gamma <= 1")
    options = {"gain_box": "learning"} if args.mode == "gains" else {}
    result = credit_signal(args.mode, args.teams, args.std, args.gamma, args.mean, args.seed, **options)
    print(f"command: python -m training.signal {shlex.join(argv if argv is not None else sys.argv[1:])}".rstrip())
    print(f"{result['samples']} follower transitions, exploration std {args.std}, gamma {args.gamma}")
    print("entry   corr      t")
    for k, (corr, t) in enumerate(zip(result["corr"], result["t"], strict=True)):
        print(f"{k:>5} {corr:+.4f} {t:+6.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
