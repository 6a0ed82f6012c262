"""The shared policy's RLModule: RLlib's default PPO module with two initialisation options.

:class:`FormationPPOModule` is ``DefaultPPOTorchRLModule`` (actor and critic MLPs from
``model_config``: ``fcnet_hiddens``, ``fcnet_activation``, ``vf_share_layers``,
``free_log_std``, …) plus, like the SB3 path's hyperparameters:

- ``zero_init_actions``: the action mean's output layer starts at zero, so the initial
  deterministic action is exactly 0 (with ``action_mode="residual"``: exactly the baseline law);
- ``log_std_init``: the initial log standard deviation of the Gaussian actions (the free
  log-std parameter with ``free_log_std``, otherwise the bias of the log-std outputs).
"""

from __future__ import annotations

import torch
from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule

#: model_config keys this module reads itself (RLlib's catalog ignores them).
INIT_KEYS = ("zero_init_actions", "log_std_init")


class FormationPPOModule(DefaultPPOTorchRLModule):
    """``DefaultPPOTorchRLModule`` with ``zero_init_actions`` and ``log_std_init`` (see the module docstring)."""

    def setup(self) -> None:
        super().setup()
        config = self.model_config if isinstance(self.model_config, dict) else {}
        zero = bool(config.get("zero_init_actions", False))
        log_std = config.get("log_std_init")
        if not zero and log_std is None:
            return
        dim = self.action_space.shape[0]
        last = [m for m in self.pi.modules() if isinstance(m, torch.nn.Linear)][-1]
        with torch.no_grad():
            if zero:
                last.weight[:dim].zero_()
                last.bias[:dim].zero_()
            if log_std is not None:
                free = getattr(self.pi, "log_std", None)
                if isinstance(free, torch.nn.Parameter):
                    free.fill_(float(log_std))
                else:
                    last.weight[dim:].zero_()
                    last.bias[dim:].fill_(float(log_std))

    # RLlib's TorchRLModule switches to eval mode and back on every call (recursive walks over
    # the submodules, ~2 ms); the batched env runner puts its module in eval mode once and
    # calls these once per step, so they skip the switch when the module is in eval mode.
    def forward_exploration(self, batch, **kwargs):
        if self.training:
            return super().forward_exploration(batch, **kwargs)
        return self._forward_exploration(batch, **kwargs)

    def forward_inference(self, batch, **kwargs):
        if self.training:
            return super().forward_inference(batch, **kwargs)
        return self._forward_inference(batch, **kwargs)
