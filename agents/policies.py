"""Zero-initialised residual: an untrained agent outputs exactly the base controller's forces.

The last layer producing the action mean is set to zero weight and zero bias, so its output is
exactly 0 for every observation:

* PPO: ``policy.action_net`` (the Gaussian mean; the deterministic action is the mean, clipped
  to [-1, 1], hence exactly 0).
* SAC: ``actor.mu`` (the pre-squash mean; the deterministic action is tanh(0) = 0, and SB3's
  rescaling from [-1, 1] to the Box(-1, 1) action space maps 0 to -1 + 0.5·(0 + 1)·2 = 0 exactly).
* TD3: the last ``Linear`` of ``actor.mu`` (followed by tanh), copied into the target actor.

The exploration noise (log-std) is left as configured: stochastic actions still explore around
the base controller. The weights stay trainable, and the stored, learned quantity is the
residual itself (the env adds it to the base forces), not a blend applied at prediction time.
"""

from __future__ import annotations

from typing import Any


def _last_linear(module: Any) -> Any:
    from torch import nn

    if isinstance(module, nn.Linear):
        return module
    linears = [m for m in module.modules() if isinstance(m, nn.Linear)]
    if not linears:
        raise TypeError(f"no Linear layer in {type(module).__name__}")
    return linears[-1]


def action_mean_layers(model: Any) -> list[Any]:
    """The Linear layer(s) whose output is the action mean (target actor included)."""
    policy = model.policy
    if hasattr(policy, "action_net"):  # PPO / A2C ActorCriticPolicy
        return [_last_linear(policy.action_net)]
    layers = [_last_linear(policy.actor.mu)]
    target = getattr(policy, "actor_target", None)
    if target is not None:  # TD3
        layers.append(_last_linear(target.mu))
    return layers


def zero_init_residual(model: Any) -> None:
    """Set the action-mean layer(s) of an SB3 PPO/SAC/TD3 model to zero weight and bias."""
    import torch

    with torch.no_grad():
        for layer in action_mean_layers(model):
            layer.weight.zero_()
            if layer.bias is not None:
                layer.bias.zero_()


def is_zero_residual(model: Any) -> bool:
    """True if every action-mean layer is exactly zero (an untrained residual)."""
    return all(bool((layer.weight == 0).all()) and (layer.bias is None or
                                                    bool((layer.bias == 0).all()))
               for layer in action_mean_layers(model))
