"""Networks of the thesis (§4.2–4.5, facts §8.1–8.3, §8.7).

Every network maps a batch of :class:`~drystone.agents.codecs.Observations` to one number per legal
action, ``[B, K]`` (logits for an actor, Q-values for a critic), or to one value per state, ``[B]``
(A2C's value network).  The output layer of the grid networks, ``Linear(width → n)`` over the whole
base action set (25 920 actions in exp 5.1, 64 512 in exp 5.3), is evaluated only at the ``K`` legal
actions of each observation (:class:`ActionHead`, rows of its weight gathered): the same numbers as
the full layer at those entries — the others get probability 0 anyway — for a fraction of the cost.
The dueling mean over *all* actions stays exact: ``mean_a (W h + b)_a = W̄ h + b̄``.

How they are evaluated (the same numbers, up to rounding, as the plain modules; ``plain_kernels``
switches these off for reference computations):

* the trunk's convolutions run on channels-last tensors (15–20 % faster on the CPU; its BatchNorm on
  NCHW ones, see :meth:`CNNTrunk.finish`);
* :func:`forward_many` evaluates several networks of the same shape on one batch with each
  convolution of all their trunks as one (grouped) convolution, then each network's own
  normalisation and head;
* the output layer (:class:`ActionHead`) is one autograd node whose backward writes the
  ``[n, width]`` weight gradient in one pass — the dueling mean's share (the same row everywhere),
  then the gathered rows added — where autograd of gather + mean materialises three ``[n, width]``
  tensors; ``W̄`` is a matrix–vector product.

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

import contextlib
from collections.abc import Iterator, Sequence
from typing import Any

import torch
import torch.nn.functional as F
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

    fused = True
    """Channels-last convolutions and :func:`stacked_trunks` (off inside :func:`plain_kernels`)."""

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

    @property
    def convs(self) -> list[nn.Conv2d]:
        """The convolutions, in order."""
        return [m for m in self.body if isinstance(m, nn.Conv2d)]

    @property
    def norm(self) -> nn.BatchNorm2d | None:
        """The output ``BatchNorm2d`` (``None`` without batch norm)."""
        return next((m for m in self.body if isinstance(m, nn.BatchNorm2d)), None)

    def forward(self, x: Tensor) -> Tensor:
        """``[B, C_in, W+1, H+1] → [B, out_features]``."""
        if not self.fused:
            return self.body(x)  # type: ignore[no-any-return]
        h = x.contiguous(memory_format=torch.channels_last)
        for conv in self.convs:
            h = torch.relu_(conv(h))  # in place: a convolution's backward does not need its output
        return self.finish(h)

    def finish(self, h: Tensor) -> Tensor:
        """Normalisation and flattening of the last convolution's (ReLU'd) output ``h``.

        ``h`` is made NCHW-contiguous first: the CPU's channels-last ``BatchNorm2d`` computes the batch
        variance differently, off by up to 1e-3 (relative) on near-constant channels.
        """
        h = h.contiguous()
        norm = self.norm
        if norm is not None:
            h = norm(h)
        return h.flatten(1)

    def stacks_with(self, other: CNNTrunk) -> bool:
        """The two trunks have convolutions of the same shapes (so :func:`stacked_trunks` applies)."""
        mine, theirs = self.convs, other.convs
        return (len(mine) == len(theirs) and (self.norm is None) == (other.norm is None)
                and all(a.weight.shape == b.weight.shape and a.bias is not None and b.bias is not None
                        for a, b in zip(mine, theirs)))


def stacked_trunks(trunks: Sequence[CNNTrunk], x: Tensor) -> list[Tensor]:
    """``[t(x) for t in trunks]``, with each layer's convolutions of all trunks as one convolution.

    The first layer's weights of the ``G`` trunks are concatenated (``C_in → G·C`` on the shared
    input), each later one is a grouped convolution (``groups=G``); each trunk then applies its own
    ``BatchNorm2d`` (in its own train/eval mode) to its ``C`` channels.  Gradients reach every trunk's
    parameters through the concatenation.  Falls back to separate calls when the trunks differ in
    shape or one of them is in :func:`plain_kernels` mode.
    """
    first = trunks[0]
    if len(trunks) == 1 or not all(t.fused and first.stacks_with(t) for t in trunks):
        return [t(x) for t in trunks]
    g = len(trunks)
    h = x.contiguous(memory_format=torch.channels_last)
    for i, layer in enumerate(zip(*(t.convs for t in trunks))):
        weight = torch.cat([c.weight for c in layer])
        bias = torch.cat([c.bias for c in layer])  # type: ignore[misc]
        h = torch.relu_(F.conv2d(h, weight, bias, groups=1 if i == 0 else g))
    return [t.finish(part) for t, part in zip(trunks, h.chunk(g, dim=1))]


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


class _GatheredLinear(torch.autograd.Function):
    """``(W[a] h + b[a], [W̄ h + b̄])``: :class:`ActionHead`'s output at the candidates and, if asked,
    the mean of the full output, with a backward that writes each dense gradient once."""

    @staticmethod
    def forward(ctx: Any, h: Tensor, weight: Tensor, bias: Tensor, actions: Tensor,
                with_mean: bool) -> Tensor | tuple[Tensor, Tensor]:
        w = weight[actions]  # [B, K, width]
        out = torch.einsum("bkd,bd->bk", w, h) + bias[actions]
        ctx.with_mean = with_mean
        ctx.n = weight.shape[0]
        if not with_mean:
            ctx.save_for_backward(h, w, actions)
            return out
        w_mean = weight.new_ones(ctx.n) @ weight / ctx.n  # W̄ (a matrix-vector product: 2× mean(0)'s speed)
        mean = (h @ w_mean + bias.mean()).unsqueeze(-1)
        ctx.save_for_backward(h, w, actions, w_mean)
        return out, mean

    @staticmethod
    def backward(ctx: Any, *grads: Tensor | None) -> tuple[Tensor | None, ...]:
        h, w, actions = ctx.saved_tensors[:3]
        n = ctx.n
        g = grads[0] if grads[0] is not None else h.new_zeros(actions.shape)
        g_mean = grads[1] if ctx.with_mean else None  # [B, 1] or None
        need_h, need_w, need_b = ctx.needs_input_grad[:3]
        grad_h = grad_w = grad_b = None
        if need_h:
            grad_h = torch.einsum("bk,bkd->bd", g, w)
            if g_mean is not None:
                grad_h = grad_h + g_mean * ctx.saved_tensors[3]
        index = (actions.reshape(-1),)
        if need_w:
            width = h.shape[-1]
            if g_mean is None:
                grad_w = h.new_zeros((n, width))
            else:  # d(W̄ h)/dW: the same row (Σ_b g_b h_b) / n everywhere
                grad_w = (g_mean.reshape(-1) @ h / n).expand(n, width).contiguous()
            grad_w.index_put_(index, (g.unsqueeze(-1) * h.unsqueeze(1)).reshape(-1, width), accumulate=True)
        if need_b:
            if g_mean is None:
                grad_b = h.new_zeros(n)
            else:
                grad_b = (g_mean.sum() / n).expand(n).contiguous()
            grad_b.index_put_(index, g.reshape(-1), accumulate=True)
        return grad_h, grad_w, grad_b, None, None


class ActionHead(nn.Linear):
    """``Linear(width → n)`` over the base action set, evaluated at chosen actions only."""

    fused = True
    """Forward and backward at the candidates through one autograd node (off inside :func:`plain_kernels`)."""

    def forward(self, h: Tensor, actions: Tensor | None = None) -> Tensor:
        """``[B, width] → [B, K]`` at ``actions`` (``long [B, K]``), or ``[B, n]`` when ``None``."""
        if actions is None:
            return super().forward(h)
        if self.fused:
            return _GatheredLinear.apply(h, self.weight, self.bias, actions, False)  # type: ignore[no-any-return]
        w = self.weight[actions]  # [B, K, width]
        return torch.einsum("bkd,bd->bk", w, h) + self.bias[actions]

    def mean_output(self, h: Tensor) -> Tensor:
        """``[B, 1]`` the mean of the full output over all ``n`` actions."""
        return (h @ self.weight.mean(0) + self.bias.mean()).unsqueeze(-1)

    def forward_with_mean(self, h: Tensor, actions: Tensor) -> tuple[Tensor, Tensor]:
        """``(forward(h, actions), mean_output(h))`` in one autograd node."""
        if self.fused:
            out, mean = _GatheredLinear.apply(h, self.weight, self.bias, actions, True)
            return out, mean
        return self.forward(h, actions), self.mean_output(h)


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
        return self.head_forward(self.trunk(obs.inputs), obs)

    def head_forward(self, z: Tensor, obs: Observations) -> Tensor:
        """:meth:`forward` from the trunk's output ``z`` (``[B, trunk.out_features]``)."""
        return self.head(self.fc(z), obs.actions)  # type: ignore[no-any-return]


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
        return self.head_forward(self.trunk(obs.inputs), obs)

    def head_forward(self, z: Tensor, obs: Observations) -> Tensor:
        """:meth:`forward` from the trunk's output ``z`` (``[B, trunk.out_features]``)."""
        if not self.dueling:
            return self.head(self.fc(z), obs.actions)  # type: ignore[no-any-return]
        v = self.v_head(self.v_fc(z))
        ha = self.a_fc(z)
        if self.legal_mean or obs.actions is None:
            a = self.a_head(ha, obs.actions)
            if self.legal_mean:
                m = obs.mask.to(a.dtype)  # [B, K] (or [B, n] for the full output)
                mean = (a * m).sum(-1, keepdim=True) / m.sum(-1, keepdim=True).clamp(min=1.0)
            else:
                mean = self.a_head.mean_output(ha)
        else:
            a, mean = self.a_head.forward_with_mean(ha, obs.actions)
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
        return self.head_forward(self.trunk(obs.inputs), obs)

    def head_forward(self, z: Tensor, obs: Observations) -> Tensor:
        """:meth:`forward` from the trunk's output ``z``."""
        return self.head(self.fc(z)).squeeze(-1)  # type: ignore[no-any-return]


def channels_last(obs: Observations) -> Observations:
    """``obs`` with a grid batch (``[B, C, W+1, H+1]``) laid out channels-last, the trunks' layout,
    so that several networks evaluated on it do not each convert it; other inputs unchanged."""
    x = obs.inputs
    if not isinstance(x, Tensor) or x.dim() != 4:
        return obs
    return Observations(x.contiguous(memory_format=torch.channels_last), obs.mask, obs.actions)


def forward_many(nets: Sequence[nn.Module], obs: Observations) -> list[Tensor]:
    """``[net(obs) for net in nets]``; CNN networks with trunks of one shape share one
    :func:`stacked_trunks` pass (each in its own train/eval mode)."""
    trunks = [getattr(net, "trunk", None) for net in nets]
    if len(nets) < 2 or not all(isinstance(t, CNNTrunk) and hasattr(net, "head_forward")
                                for t, net in zip(trunks, nets)):
        return [net(obs) for net in nets]
    zs = stacked_trunks(trunks, obs.inputs)  # type: ignore[arg-type]
    return [net.head_forward(z, obs) for net, z in zip(nets, zs)]  # type: ignore[operator]


@contextlib.contextmanager
def plain_kernels(*modules: nn.Module) -> Iterator[None]:
    """Evaluate ``modules`` as plain PyTorch for the block: NCHW convolutions, separate trunks in
    :func:`forward_many`, output layers differentiated by autograd of gather + einsum + mean.  The
    same numbers up to rounding; used by the reference update the fast one is tested against."""
    saved: list[tuple[nn.Module, bool]] = []
    for root in modules:
        for m in root.modules():
            if isinstance(m, CNNTrunk | ActionHead):
                saved.append((m, m.fused))
                m.fused = False
    try:
        yield
    finally:
        for m, fused in saved:
            m.fused = fused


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
    "channels_last",
    "dense_by_graph",
    "fc_stack",
    "forward_many",
    "plain_kernels",
    "stacked_trunks",
    "trunk_output_size",
]
