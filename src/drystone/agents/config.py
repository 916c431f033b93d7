"""Frozen configurations of the networks and of the two learners (thesis appendix, tables 4–7).

Defaults are the thesis's Table 4 (both CNN agents of experiment 5.1); the presets of
:mod:`drystone.train.presets` set the other tables.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class NetworkConfig:
    """Network sizes (facts §8.1–8.3, §8.7).

    Attributes:
        channels: internal channels of the CNN trunk (thesis "Number of internal channels").
        conv_layers: ``C → C`` convolutions after the first ``C_in → C`` one (thesis "Convolution
            layers", facts §8.1): the trunk has ``conv_layers + 1`` convolutions, all 3×3, stride 1,
            no padding, so an input ``[C_in, W+1, H+1]`` leaves ``[C, W−1−2L, H−1−2L]``.
        fc_layers: fully connected ``Linear + ReLU`` layers after the trunk (thesis "Fully connected
            layers"), followed by the output layer.
        fc_width: neurons per fully connected layer.
        dueling: the critics are dueling Q-networks (thesis §4.5.1): ``Q = V + A − mean A``.
        dueling_mean: the advantage mean over ``"all"`` base actions (thesis code, Wang et al.) or
            over the ``"legal"`` ones.
        batch_norm: ``BatchNorm2d`` on the trunk output, and ``BatchNorm1d`` after each dueling stream
            (facts §8.1, §8.3).
        gnn_layers: residual gated graph convolutions (thesis Table 5 "Convolution layers").
        gnn_hidden: their hidden width (Table 5 "Number of internal channels").
        gnn_in_channels: width of the typed projection of every node type (facts §8.7: 16).
        gnn_bases: bases of ``to_hetero_with_bases`` (facts §8.7: 5).
    """

    channels: int = 64
    conv_layers: int = 4
    fc_layers: int = 3
    fc_width: int = 64
    dueling: bool = True
    dueling_mean: Literal["all", "legal"] = "all"
    batch_norm: bool = True
    gnn_layers: int = 5
    gnn_hidden: int = 64
    gnn_in_channels: int = 16
    gnn_bases: int = 5

    def __post_init__(self) -> None:
        for name in ("channels", "fc_width", "gnn_layers", "gnn_hidden", "gnn_in_channels", "gnn_bases"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("conv_layers", "fc_layers"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.dueling_mean not in ("all", "legal"):
            raise ValueError(f"dueling_mean must be 'all' or 'legal', got {self.dueling_mean!r}")


@dataclass(frozen=True)
class LearnerConfig:
    """Hyper-parameters of discrete SAC (thesis Alg. 8) and A2C (Alg. 6).

    Attributes:
        gamma: discount factor γ.
        lr: learning rate of the critics (SAC) / value network (A2C).
        policy_lr_ratio: the actor's learning rate is ``lr · policy_lr_ratio`` (the code's
            ``opt_pol_over_val``; 1 in the thesis).
        weight_decay: NAdam weight decay (L2, as ``torch.optim.NAdam``).
        batch_size: transitions per gradient update.
        tau: soft target update ``θ′ ← (1 − τ) θ′ + τ θ`` (weights and BatchNorm buffers).
        target_entropy: SAC's target entropy ``H_t`` (nats).
        init_alpha: SAC's initial entropy bonus α (the raw parameter; α⁺ = max(α, 0) is used).
        lr_alpha: learning rate of α (NAdam, no weight decay).
        lower_bound_v: the targets' bootstrapped value ``V(s′)`` is clamped from below at this value
            (thesis "Lower bound on V", the failure reward); ``None`` disables the clamp.
        huber_delta: δ of SAC's Huber critic loss.
        max_grad_norm: the actor's gradient is clipped to this norm (``None``: no clipping).
        critic_max_grad_norm: the critics' / value network's gradient clip (``None``: none, as the
            thesis code).
        epsilon: A2C's ε-greedy exploration rate.
        entropy_coef: A2C's optional entropy bonus in the policy loss (0 in the thesis).
        policy_log_eps: A2C's policy loss uses ``log(π(a|s) + policy_log_eps)`` (1e−10, the thesis
            code; 0: the exact ``log π``, as the text).
    """

    gamma: float = 0.9
    lr: float = 1e-4
    policy_lr_ratio: float = 1.0
    weight_decay: float = 1e-4
    batch_size: int = 512
    tau: float = 5e-4
    target_entropy: float = 1.8
    init_alpha: float = 1.0
    lr_alpha: float = 1e-3
    lower_bound_v: float | None = -2.0
    huber_delta: float = 1.0
    max_grad_norm: float | None = 2.0
    critic_max_grad_norm: float | None = None
    epsilon: float = 0.03
    entropy_coef: float = 0.0
    policy_log_eps: float = 1e-10

    def __post_init__(self) -> None:
        if self.policy_log_eps < 0:
            raise ValueError(f"policy_log_eps must be >= 0, got {self.policy_log_eps}")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma}")
        if not 0.0 < self.tau <= 1.0:
            raise ValueError(f"tau must be in (0, 1], got {self.tau}")
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {self.batch_size}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"epsilon must be in [0, 1], got {self.epsilon}")
        for name in ("lr", "lr_alpha", "huber_delta", "policy_lr_ratio"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


__all__ = ["LearnerConfig", "NetworkConfig"]
