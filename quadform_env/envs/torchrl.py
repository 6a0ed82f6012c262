r"""A native batched TorchRL environment: B teams of the formation task in one ``EnvBase``.

Like VMAS's ``VmasEnv``, the batch is the environment's own (``batch_size = [B]``), the
followers form one agent group and every ``step`` is one call of the fused engine for all B
(N + 1) quadrotors; no per-team Python loop and no wrapper over the PettingZoo env. Needs the
``[torchrl]`` extra (``torchrl`` and ``tensordict``); importing this module imports torch, and
without the extra raises :class:`~quadform_env.extras.MissingExtra` (an ``ImportError``) that
names it.

Tensordict layout (shapes with the batch ``B``, ``N`` followers, ``D`` observation entries and
``S = 14 (N + 1) + 4 N + 4`` global-state entries; all floats are float32):

=====================================  ===========  =======================================================
key                                    shape        content
=====================================  ===========  =======================================================
``("followers", "action")``            (B, N, 4)    normalised snap x, y, z and yaw acceleration in [−1, 1]
                                                    (last axis 6 in ``gains``, 10 in ``setpoint`` mode)
``("followers", "observation")``       (B, N, D)    as ``formation_v0``; ``Bounded`` by the limits' box
``("followers", "reward")``            (B, N, 1)    the follower's reward of the step
``("followers", "info", key)``         (B, N, 1)    ``slot_error_m``, ``velocity_error_mps``,
                                                    ``yaw_error_rad``, ``tilt_rad`` (``infos=True``)
``"state"``                            (B, S)       global state for centralised critics (``state=True``)
``"done"``, ``"terminated"``,          (B, 1)       a team ends as one; ``done = terminated ∨ truncated``,
``"truncated"``                                     truncation at ``max_cycles``
``"termination"``                      (B, 1)       int64 :class:`~quadform_env.sim.team.Termination` bits
=====================================  ===========  =======================================================

Resets follow TorchRL's convention: ``reset()`` with a partial ``"_reset"`` mask (B, 1), as
``step_and_maybe_reset``, collectors and ``rollout(break_when_any_done=False)`` send it,
draws new initial states for the masked teams only (into the observations the env returned
last, so that the engine recomputes only the teams reset: see
:meth:`~quadform_env.task.task.FormationTask.reset`'s ``out``). Seeding: ``set_seed(seed)`` (or
``seed=`` in the constructor) reseeds the initial-state sampler.

``pickle`` and ``copy.deepcopy`` copy the full state, mid-episode included, with the random
generator: the copy goes on bit for bit like the original under the same actions and resets.
"""

from __future__ import annotations

import numpy as np

from quadform_env._validation import check_seed
from quadform_env.extras import raise_missing
from quadform_env.task.config import build_task

try:
    import torch
    from tensordict import TensorDict, TensorDictBase
    from torchrl.data import Bounded, Categorical, Composite, Unbounded
    from torchrl.envs import EnvBase
except ModuleNotFoundError as error:  # name the extra, not the first package that is missing
    raise_missing(
        error, ("torch", "tensordict", "torchrl"), "quadform_env.envs.torchrl", "pip install 'quadform-env[torchrl]'"
    )

from .parallel import agent_names
from .spaces import observation_bounds

GROUP = "followers"
INFO_KEYS = ("slot_error_m", "velocity_error_mps", "yaw_error_rad", "tilt_rad")


class FormationTorchRLEnv(EnvBase):
    """B teams of the formation task as one batched TorchRL environment (see the module docstring).

    Args:
        num_teams: B, the batch size.
        seed: seed of the initial-state sampler (default: fresh entropy).
        device: where the tensordicts live (the engine itself runs on the CPU).
        infos: put the per-follower metrics under ``("followers", "info")``.
        state: put the global state under ``"state"`` (for MAPPO-style centralised critics).
        **options: as for :class:`~quadform_env.envs.FormationParallelEnv` (``scenario``,
            ``num_followers``, ``action_mode``, ``max_cycles``, …); unknown ones raise.
    """

    def __init__(
        self,
        num_teams: int = 8,
        seed: int | None = None,
        device: str | torch.device = "cpu",
        infos: bool = True,
        state: bool = True,
        **options,
    ) -> None:
        if isinstance(num_teams, bool) or not isinstance(num_teams, (int, np.integer)) or num_teams < 1:
            raise ValueError(f"num_teams must be a positive integer, got {num_teams!r}")
        self.task = build_task(batch_size=int(num_teams), **options)
        self.num_teams = self.task.batch_size
        self.num_followers = self.task.num_followers
        self.options = dict(options)
        self.with_infos = bool(infos)
        self.with_state = bool(state)
        super().__init__(device=device, batch_size=torch.Size([self.num_teams]))
        self.agent_names = agent_names(self.num_followers)
        self.group_map = {GROUP: list(self.agent_names)}
        self._seed = check_seed(seed)  # the next reset's seed
        self._observations = None  # the task's last observations (its dtype), for a partial reset
        self._make_specs()

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        b, n, dev = self.num_teams, self.num_followers, self.device
        low, high = (torch.as_tensor(bound, dtype=torch.float32) for bound in observation_bounds(self.task))
        group = {
            "observation": Bounded(
                low=low.expand(b, n, -1), high=high.expand(b, n, -1), shape=(b, n, low.numel()), dtype=torch.float32
            )
        }
        if self.with_infos:
            group["info"] = Composite(
                {key: Unbounded(shape=(b, n, 1), dtype=torch.float32) for key in INFO_KEYS}, shape=(b, n)
            )
        observation = {GROUP: Composite(group, shape=(b, n)), "termination": Unbounded(shape=(b, 1), dtype=torch.int64)}
        if self.with_state:
            observation["state"] = Unbounded(shape=(b, self.task.state_size), dtype=torch.float32)
        self.full_observation_spec = Composite(observation, shape=(b,), device=dev)
        action = Bounded(low=-1.0, high=1.0, shape=(b, n, self.task.action_size), dtype=torch.float32)
        self.full_action_spec = Composite({GROUP: Composite({"action": action}, shape=(b, n))}, shape=(b,), device=dev)
        reward = Unbounded(shape=(b, n, 1), dtype=torch.float32)
        self.full_reward_spec = Composite({GROUP: Composite({"reward": reward}, shape=(b, n))}, shape=(b,), device=dev)
        self.full_done_spec = Composite(
            {key: Categorical(n=2, shape=(b, 1), dtype=torch.bool) for key in ("done", "terminated", "truncated")},
            shape=(b,),
            device=dev,
        )

    @property
    def max_cycles(self) -> int:
        """Control steps before truncation."""
        return self.task.max_cycles

    # --------------------------------------------------------------- dynamics
    def _set_seed(self, seed: int | None) -> None:
        self._seed = check_seed(seed)  # the next reset's seed

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(self.num_teams).cpu().numpy()
        if mask is None or mask.all():
            observations = self.task.reset(self._seed)
            self._seed = None
        elif mask.any():
            observations = self.task.reset(self._seed, teams=mask, out=self._observations)
            self._seed = None
        else:
            observations = self.task.observations()
        self._observations = observations
        false = torch.zeros((self.num_teams, 1), dtype=torch.bool)
        done = {"done": false, "terminated": false.clone(), "truncated": false.clone()}
        return self._output(observations, None, done)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get((GROUP, "action"))
        if action.dtype == torch.bool or action.dtype.is_complex:
            raise TypeError(f"('{GROUP}', 'action') must hold real numbers, got dtype {action.dtype}")
        array = action.detach().to("cpu", torch.float64).contiguous().numpy()  # float64: no overflow in the cast
        shape = (self.num_teams, self.num_followers, self.task.action_size)
        if array.shape != shape:
            raise ValueError(f"('{GROUP}', 'action') must have shape {shape}, got {tuple(array.shape)}")
        if not np.isfinite(array).all():
            bad = np.argwhere(~np.isfinite(array))[:5].tolist()
            raise ValueError(f"('{GROUP}', 'action') has NaN or inf entries at {bad}")
        result = self.task.step_checked(array)
        self._observations = result.observations  # fresh arrays; _output converts a copy
        terminated = torch.from_numpy(result.terminated[:, None])
        truncated = torch.from_numpy(result.truncated[:, None])
        done = {"done": terminated | truncated, "terminated": terminated, "truncated": truncated}
        return self._output(result.observations, result.rewards, done)

    def _output(self, observations: np.ndarray, rewards: np.ndarray | None, done: dict) -> TensorDict:
        """The output tensordict; every array is converted once (float32 copies, bool views)."""
        b, n = self.num_teams, self.num_followers
        group = {"observation": torch.from_numpy(observations.astype(np.float32))}
        if rewards is not None:
            group["reward"] = torch.from_numpy(rewards.astype(np.float32)[..., None])
        metrics = self.task.step_infos(copy=False)
        if self.with_infos:
            stacked = torch.from_numpy(np.stack([metrics[key] for key in INFO_KEYS], axis=-1).astype(np.float32))
            info = {key: stacked[..., k : k + 1] for k, key in enumerate(INFO_KEYS)}
            group["info"] = TensorDict(info, batch_size=(b, n))
        source = dict(done)
        source[GROUP] = TensorDict(group, batch_size=(b, n))
        source["termination"] = torch.from_numpy(metrics["termination"].astype(np.int64)[:, None])
        if self.with_state:
            source["state"] = torch.from_numpy(self.task.global_state().astype(np.float32))
        out = TensorDict(source, batch_size=(b,))
        return out if self.device.type == "cpu" else out.to(self.device)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(num_teams={self.num_teams}, num_followers={self.num_followers}, "
            f"batch_size={self.batch_size}, device={self.device})"
        )


__all__ = ["GROUP", "INFO_KEYS", "FormationTorchRLEnv"]
