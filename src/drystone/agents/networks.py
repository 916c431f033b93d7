"""Networks of the thesis (§4.2–4.5, facts §8.1–8.3, §8.7).

Every network maps a batch of :class:`~drystone.agents.codecs.Observations` to one number per legal
action, ``[B, K]`` (logits for an actor, Q-values for a critic), or to one value per state, ``[B]``
(A2C's value network).  The output layer of the grid networks, ``Linear(width → n)`` over the whole
base action set (25 920 actions in exp 5.1, 64 512 in exp 5.3), is evaluated only at the ``K`` legal
actions of each observation (:class:`ActionHead`, rows of its weight gathered): the same numbers as
the full layer at those entries — the others get probability 0 anyway — for a fraction of the cost.
The dueling mean over *all* actions stays exact: ``mean_a (W h + b)_a = W̄ h + b̄``.

* :class:`CNNTrunk` — ``Conv2d(C_in → C, 3×3, stride 1, no padding) + ReLU`` then ``conv_layers`` ×
  ``Conv2d(C → C, 3×3) + ReLU``, optional ``BatchNorm2d(C)``, flattened: ``[B, C_in, W+1, H+1] →
  [B, C · (W−1−2L) · (H−1−2L)]``.
* :class:`PolicyCNN` — trunk, ``fc_layers`` × ``Linear + ReLU``, ``Linear → n`` logits (facts §8.2).
* :class:`QCNN` — trunk and either one FC stack to ``n`` Q-values, or the dueling head (thesis §4.5.1,
  facts §8.3): separate V and A stacks (each followed by ``BatchNorm1d`` when ``batch_norm``),
  ``Q = V + A − mean A``.
* :class:`ValueCNN` — trunk, FC stack, ``Linear → 1`` (A2C's ``g``).
* :class:`GraphNet` — thesis §4.3: a typed projection (one ``Linear`` per node type to
  ``gnn_in_channels``), then ``to_hetero_with_bases`` (``gnn_bases`` bases) of a stack of
  ``gnn_layers`` residual gated graph convolutions (``ResGatedGraphConv``, ReLU between, the last one
  to width 1), one value per ``new_block`` node, laid out ``[B, A_max]`` by graph (padding 0; the
  batch's mask marks it illegal).  Used as actor and as critics (facts §8.7); it needs no
  torch-scatter or pyg-lib.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from drystone.agents.codecs import Observations
from drystone.agents.config import NetworkConfig


def trunk_output_size(width: int, height: int, conv_layers: int) -> tuple[int, int]:
    """Spatial size after the trunk's ``conv_layers + 1`` unpadded 3×3 convolutions."""
    n = conv_layers + 1
    return width - 2 * n, height - 2 * n


class CNNTrunk(nn.Module):
    """The convolutional trunk (module docstring).

    Args:
        in_shape: ``(C_in, W+1, H+1)`` of the grid encoding.
        channels: ``C``.
        conv_layers: ``L``, the ``C → C`` convolutions after the first.
        batch_norm: ``BatchNorm2d`` on the output.

    Raises:
        ValueError: the grid is too small for that many convolutions.
    """

    def __init__(self, in_shape: tuple[int, int, int], channels: int, conv_layers: int, batch_norm: bool) -> None:
        super().__init__()
        c_in, w, h = in_shape
        ow, oh = trunk_output_size(w, h, conv_layers)
        if ow < 1 or oh < 1:
            raise ValueError(
                f"{conv_layers + 1} unpadded 3x3 convolutions do not fit a {w}x{h} grid encoding; "
                f"use conv_layers <= {(min(w, h) - 1) // 2 - 1}"
            )
        layers: list[nn.Module] = [nn.Conv2d(c_in, channels, 3), nn.ReLU()]
        for _ in range(conv_layers):
            layers += [nn.Conv2d(channels, channels, 3), nn.ReLU()]
        if batch_norm:
            layers.append(nn.BatchNorm2d(channels))
        layers.append(nn.Flatten())
        self.body = nn.Sequential(*layers)
        self.out_features = channels * ow * oh

    def forward(self, x: Tensor) -> Tensor:
        """``[B, C_in, W+1, H+1] → [B, out_features]``."""
        return self.body(x)  # type: ignore[no-any-return]


def fc_stack(in_features: int, n_layers: int, width: int, batch_norm: bool = False) -> tuple[nn.Sequential, int]:
    """``n_layers`` × ``Linear + ReLU`` (then ``BatchNorm1d`` if asked) and its output width."""
    layers: list[nn.Module] = []
    n = in_features
    for _ in range(n_layers):
        layers += [nn.Linear(n, width), nn.ReLU()]
        n = width
    if batch_norm:
        layers.append(nn.BatchNorm1d(n))
    return nn.Sequential(*layers), n


class ActionHead(nn.Linear):
    """``Linear(width → n)`` over the base action set, evaluated at chosen actions only."""

    def forward(self, h: Tensor, actions: Tensor | None = None) -> Tensor:
        """``[B, width] → [B, K]`` at ``actions`` (``long [B, K]``), or ``[B, n]`` when ``None``."""
        if actions is None:
            return super().forward(h)
        w = self.weight[actions]  # [B, K, width]
        return torch.einsum("bkd,bd->bk", w, h) + self.bias[actions]

    def mean_output(self, h: Tensor) -> Tensor:
        """``[B, 1]`` the mean of the full output over all ``n`` actions."""
        return (h @ self.weight.mean(0) + self.bias.mean()).unsqueeze(-1)


class PolicyCNN(nn.Module):
    """Actor: grid → logits over the base action set (facts §8.2).

    Args:
        in_shape: ``(C_in, W+1, H+1)``.
        n_actions: ``n``.
        cfg: sizes.
    """

    def __init__(self, in_shape: tuple[int, int, int], n_actions: int, cfg: NetworkConfig) -> None:
        super().__init__()
        self.trunk = CNNTrunk(in_shape, cfg.channels, cfg.conv_layers, cfg.batch_norm)
        self.fc, n = fc_stack(self.trunk.out_features, cfg.fc_layers, cfg.fc_width)
        self.head = ActionHead(n, n_actions)

    def forward(self, obs: Observations) -> Tensor:
        """``[B, K]`` logits at ``obs.actions`` (``[B, n]`` if ``obs.actions`` is ``None``; unmasked)."""
        return self.head(self.fc(self.trunk(obs.inputs)), obs.actions)  # type: ignore[no-any-return]


class QCNN(nn.Module):
    """Critic: grid → Q-values over the base action set, dueling or plain (facts §8.3).

    Args:
        in_shape: ``(C_in, W+1, H+1)``.
        n_actions: ``n``.
        cfg: sizes; ``cfg.dueling`` and ``cfg.dueling_mean`` choose the head.
    """

    def __init__(self, in_shape: tuple[int, int, int], n_actions: int, cfg: NetworkConfig) -> None:
        super().__init__()
        self.trunk = CNNTrunk(in_shape, cfg.channels, cfg.conv_layers, cfg.batch_norm)
        self.dueling = cfg.dueling
        self.legal_mean = cfg.dueling_mean == "legal"
        f = self.trunk.out_features
        if self.dueling:
            self.v_fc, nv = fc_stack(f, cfg.fc_layers, cfg.fc_width, cfg.batch_norm)
            self.a_fc, na = fc_stack(f, cfg.fc_layers, cfg.fc_width, cfg.batch_norm)
            self.v_head = nn.Linear(nv, 1)
            self.a_head = ActionHead(na, n_actions)
        else:
            self.fc, n = fc_stack(f, cfg.fc_layers, cfg.fc_width)
            self.head = ActionHead(n, n_actions)

    def forward(self, obs: Observations) -> Tensor:
        """``[B, K]`` Q-values at ``obs.actions`` (``[B, n]`` if ``obs.actions`` is ``None``).

        The dueling mean is over all ``n`` base actions (``dueling_mean="all"``) or over the legal
        entries of ``obs.mask`` (``"legal"``).
        """
        z = self.trunk(obs.inputs)
        if not self.dueling:
            return self.head(self.fc(z), obs.actions)  # type: ignore[no-any-return]
        v = self.v_head(self.v_fc(z))
        ha = self.a_fc(z)
        a = self.a_head(ha, obs.actions)
        if self.legal_mean:
            m = obs.mask.to(a.dtype)  # [B, K] (or [B, n] for the full output)
            mean = (a * m).sum(-1, keepdim=True) / m.sum(-1, keepdim=True).clamp(min=1.0)
        else:
            mean = self.a_head.mean_output(ha)
        return v + a - mean  # type: ignore[no-any-return]


class ValueCNN(nn.Module):
    """A2C's state-value network ``g``: grid → ``[B]`` (facts §8.5)."""

    def __init__(self, in_shape: tuple[int, int, int], cfg: NetworkConfig) -> None:
        super().__init__()
        self.trunk = CNNTrunk(in_shape, cfg.channels, cfg.conv_layers, cfg.batch_norm)
        self.fc, n = fc_stack(self.trunk.out_features, cfg.fc_layers, cfg.fc_width)
        self.head = nn.Linear(n, 1)

    def forward(self, obs: Observations) -> Tensor:
        """``[B]`` state values."""
        return self.head(self.fc(self.trunk(obs.inputs))).squeeze(-1)  # type: ignore[no-any-return]


class _ResGatedStack(nn.Module):
    """``layers`` residual gated graph convolutions, ReLU between, the last to width 1."""

    def __init__(self, in_channels: int, hidden: int, layers: int) -> None:
        super().__init__()
        from torch_geometric.nn import ResGatedGraphConv

        dims = [in_channels] + [hidden] * (layers - 1) + [1]
        self.convs = nn.ModuleList(ResGatedGraphConv(dims[i], dims[i + 1]) for i in range(layers))

    def forward(self, x: Tensor, edge_index: Tensor) -> Tensor:
        n = len(self.convs)
        for i, conv in enumerate(self.convs):
            x = conv(x, edge_index)
            if i < n - 1:
                x = torch.relu(x)
        return x


def dense_by_graph(values: Tensor, ptr: Tensor) -> Tensor:
    """``[B, A_max]`` from per-node ``values`` ``[N]`` of graphs delimited by ``ptr`` ``[B + 1]``
    (padding 0, ``A_max ≥ 1``)."""
    counts = ptr[1:] - ptr[:-1]
    b = int(counts.shape[0])
    width = max(int(counts.max().item()) if b else 0, 1)
    out = values.new_zeros((b, width))
    if values.numel():
        graph = torch.repeat_interleave(torch.arange(b, device=values.device), counts)
        pos = torch.arange(values.shape[0], device=values.device) - ptr[:-1][graph]
        out[graph, pos] = values
    return out


class GraphNet(nn.Module):
    """One value per action node of each graph (module docstring), ``HeteroData`` batch → ``[B, A_max]``.

    Args:
        feature_dims: feature width of every node type.
        metadata: ``(node types, relations)`` of the batched graphs.
        cfg: ``gnn_*`` sizes.
    """

    def __init__(self, feature_dims: dict[str, int], metadata: tuple[list[str], list[tuple[str, str, str]]],
                 cfg: NetworkConfig) -> None:
        super().__init__()
        from torch_geometric.nn import to_hetero_with_bases

        self.node_types = list(metadata[0])
        self.proj = nn.ModuleDict({t: nn.Linear(feature_dims[t], cfg.gnn_in_channels) for t in self.node_types})
        stack = _ResGatedStack(cfg.gnn_in_channels, cfg.gnn_hidden, cfg.gnn_layers)
        self.gnn = to_hetero_with_bases(stack, metadata, num_bases=cfg.gnn_bases)

    def forward(self, obs: Observations) -> Tensor:
        """``[B, K]``: one value per action node of ``obs.inputs`` (a ``HeteroData`` batch)."""
        data = obs.inputs
        x = {t: self.proj[t](data[t].x) for t in self.node_types}
        out = self.gnn(x, data.edge_index_dict)["new_block"].squeeze(-1)
        return dense_by_graph(out, data["new_block"].ptr)


__all__ = [
    "QCNN",
    "ActionHead",
    "CNNTrunk",
    "GraphNet",
    "PolicyCNN",
    "ValueCNN",
    "dense_by_graph",
    "fc_stack",
    "trunk_output_size",
]
