"""Pieces both learners share: soft target updates, evaluation mode, gradient clipping, the optimiser,
the protocol."""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Iterator
from typing import Any, Literal, Protocol

import torch
from torch import Tensor, nn
from torch.autograd.graph import increment_version

from drystone.agents.codecs import Observations
from drystone.agents.replay import TransitionBatch

ActMode = Literal["explore", "greedy", "sample"]
"""How a learner acts: ``"explore"`` its behaviour policy while training (SAC: sample π; A2C:
ε-greedy), ``"greedy"`` the most probable action, ``"sample"`` a draw from π."""


@torch.no_grad()
def soft_update(target: nn.Module, online: nn.Module, tau: float) -> None:
    """``θ′ ← (1 − τ) θ′ + τ θ`` over the whole ``state_dict``: weights **and** BatchNorm running
    statistics (facts §8.4); integer buffers (``num_batches_tracked``) are copied.

    Computed as ``θ′ + τ (θ − θ′)`` (``torch.lerp``), one multi-tensor call over the floating entries:
    the same value up to rounding (a few ulp), one pass over the tensors less than multiply-then-add.
    """
    src = online.state_dict()
    floats_t: list[Tensor] = []
    floats_o: list[Tensor] = []
    for name, t in target.state_dict().items():
        o = src[name]
        if t.dtype.is_floating_point:
            floats_t.append(t)
            floats_o.append(o)
        else:
            t.copy_(o)
    if floats_t:
        torch._foreach_lerp_(floats_t, floats_o, tau)


@contextlib.contextmanager
def evaluating(*modules: nn.Module) -> Iterator[None]:
    """Put modules in eval mode (BatchNorm running statistics) for the block, then restore."""
    modes = [m.training for m in modules]
    for m in modules:
        m.eval()
    try:
        yield
    finally:
        for m, mode in zip(modules, modes):
            m.train(mode)


@torch.no_grad()
def clip_and_norm(module: nn.Module, max_norm: float | None) -> float:
    """Clip the gradient of ``module`` to ``max_norm`` (if given); the norm before clipping.

    The same result as ``torch.nn.utils.clip_grad_norm_`` (gradients scaled by
    ``max_norm / (norm + 1e-6)`` when that is below 1), but on the CPU the gradients are not touched
    when no clipping is needed (``clip_grad_norm_`` multiplies them by 1 to avoid a device sync).
    """
    grads = [p.grad for p in module.parameters() if p.grad is not None]
    if not grads:
        return 0.0
    norm = torch.nn.utils.get_total_norm(grads)
    if max_norm is not None:
        coef = float(max_norm) / (norm + 1e-6)
        if norm.device.type != "cpu":
            torch._foreach_mul_(grads, torch.clamp(coef, max=1.0))
        elif float(coef) < 1.0:
            torch._foreach_mul_(grads, coef)
    return float(norm)


def module_device(module: nn.Module) -> torch.device:
    """The device of a module's first parameter (CPU for a module without any)."""
    for p in module.parameters():
        return p.device
    return torch.device("cpu")


def acting_actor(learner: Any) -> nn.Module:
    """The actor network a learner acts with: ``learner.acting_actor`` where it has one (expert
    iteration with weight averaging: the averaged actor), else ``learner.actor``."""
    net = getattr(learner, "acting_actor", None)
    return net if isinstance(net, nn.Module) else learner.actor


def frozen_copy(module: nn.Module) -> nn.Module:
    """A deep copy in eval mode without gradients (a target network)."""
    import copy

    target = copy.deepcopy(module)
    target.eval()
    for p in target.parameters():
        p.requires_grad_(False)
    return target


BLOCK_ELEMENTS = 131_072
"""Elements per block of :class:`BlockedNAdam` when torch runs several threads whose OpenMP workers
sleep when idle (``OMP_WAIT_POLICY=PASSIVE``, :func:`drystone.threads.configure_threads`): 512 KiB of
float32 per tensor, so that the six tensors one block touches stay in a 2–4 MiB L2 cache, and each
operation is split between the threads.  On the project's 2-core machine the step of a
``64 512 × 64`` output layer took 10 ms in such blocks against 18 ms unblocked (2 threads)."""

SERIAL_BLOCK_ELEMENTS = 32_000
"""Elements per block otherwise: below ATen's parallel grain (32 768 elements), so that every
operation runs on the calling thread.  With one thread this is as fast as larger blocks (17–18 ms for
that layer against 28–32 ms unblocked); with several spinning OpenMP workers (libgomp's default) on a
machine where another process holds a core, every parallel operation waits for a descheduled worker,
and the ten operations per block of larger blocks made an exp5.3-sac-cpu update take 10 s instead of
6 s (docs/performance.md, "SAC updates")."""


def block_elements() -> int:
    """:data:`BLOCK_ELEMENTS` with several torch threads and ``OMP_WAIT_POLICY=PASSIVE``, else
    :data:`SERIAL_BLOCK_ELEMENTS`."""
    passive = os.environ.get("OMP_WAIT_POLICY", "").upper() == "PASSIVE"
    return BLOCK_ELEMENTS if passive and torch.get_num_threads() > 1 else SERIAL_BLOCK_ELEMENTS


@functools.cache
def fused_nadam() -> Callable[..., None] | None:
    """:func:`drystone.agents.kernels.nadam_step`, or ``None`` where numba cannot be imported
    (``DRYSTONE_FUSED_NADAM=0`` in the environment also says ``None``).  Imported on first use."""
    if os.environ.get("DRYSTONE_FUSED_NADAM", "1") == "0":
        return None
    try:
        from drystone.agents.kernels import nadam_step
    except ImportError:
        return None
    return nadam_step


class BlockedNAdam(torch.optim.NAdam):
    """``torch.optim.NAdam`` with the elementwise update done in one compiled pass per tensor, or
    block by block.

    The multi-tensor NAdam makes ten passes over every parameter (weight decay, both moments, the
    square root, its bias correction, two ``addcdiv``), each over the whole tensor; for the output
    layers of the grid networks (``64 512 × 64`` weights in exp 5.3, 16 MiB) every pass goes to memory.

    - Where numba can be imported (:func:`fused_nadam`), every contiguous parameter takes one pass of
      :func:`drystone.agents.kernels.nadam_step`: the same operations and roundings as ATen's, with a
      correctly rounded square root (torch's is within one ulp of it), about 3 ms instead of 17 ms
      for that output layer.
    - Otherwise (or with ``fused = False``) the same ten operations as torch, in the same order and
      with the same scalars, run on blocks of one large contiguous tensor at a time
      (:func:`block_elements`), so that the later passes read the cache — bit for bit torch's result,
      about 1.8× faster on the large tensors; tensors up to one block take torch's multi-tensor path.

    Non-contiguous tensors (a channels-last gradient) take torch's multi-tensor path.  Its
    ``state_dict`` is ``NAdam``'s (``step``, ``mu_product``, ``exp_avg``, ``exp_avg_sq`` per
    parameter), so either loads the other's.

    Groups with ``maximize``, ``capturable``, ``differentiable`` or a tensor learning rate, and
    parameters off the CPU, not float32 or with sparse gradients, take ``torch.optim.NAdam.step``.
    """

    fused: bool = True
    """The compiled pass where numba is there (``False``: never, the torch operations)."""

    @torch.no_grad()
    def step(self, closure: Callable[[], float] | None = None) -> float | None:  # type: ignore[override]
        """One NAdam step (see the class docstring)."""
        if not all(self._blockable(g) for g in self.param_groups):
            return super().step(closure)  # type: ignore[no-any-return]
        loss = None
        if closure is not None:
            with torch.enable_grad():
                loss = closure()
        block = block_elements()
        fused = fused_nadam() if self.fused else None
        for group in self.param_groups:
            params = [p for p in group["params"] if p.grad is not None]
            scalars = [self._advance(p, group) for p in params]
            if fused is not None:      # contiguous tensors: one compiled pass each
                rest = []
                for p, sc in zip(params, scalars):
                    if self._flat(p):
                        self._fused(fused, p, sc, group)
                    else:
                        rest.append((p, sc))
                params, scalars = [p for p, _ in rest], [sc for _, sc in rest]
            # small tensors: one multi-tensor pass each (as torch); large ones block by block
            large = [p.numel() > block and self._flat(p) for p in params]
            small = [i for i, is_large in enumerate(large) if not is_large]
            if small:
                self._multi_tensor([params[i] for i in small], [scalars[i] for i in small], group)
            scratch: dict[str, Tensor] = {}
            for p, sc, is_large in zip(params, scalars, large):
                if is_large:
                    self._blocked(p, sc, group, block, scratch)
        return loss

    @staticmethod
    def _blockable(group: dict[str, Any]) -> bool:
        if group["maximize"] or group["capturable"] or group["differentiable"] or torch.is_tensor(group["lr"]):
            return False
        return all(p.grad is None or (p.device.type == "cpu" and p.dtype == torch.float32 and not p.grad.is_sparse)
                   for p in group["params"])

    def _flat(self, p: Tensor) -> bool:
        state = self.state[p]
        return all(t.is_contiguous() for t in (p, p.grad, state["exp_avg"], state["exp_avg_sq"]))

    def _advance(self, p: Tensor, group: dict[str, Any]) -> tuple[float, float, float]:
        """Count the step of ``p`` (creating its state as ``torch.optim.NAdam._init_group`` does);
        ``(bias_correction_sqrt, step size of the gradient, step size of exp_avg)``."""
        beta1, beta2 = group["betas"]
        lr, psi = group["lr"], group["momentum_decay"]
        state = self.state[p]
        if len(state) == 0:
            dtype = torch.get_default_dtype()
            state["step"] = torch.tensor(0.0, dtype=dtype)
            state["mu_product"] = torch.tensor(1.0, dtype=dtype)
            state["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
            state["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
        step_t, mu_product = state["step"], state["mu_product"]
        step_t.add_(1.0)
        step = float(step_t)
        mu = beta1 * (1.0 - 0.5 * (0.96 ** (step * psi)))
        mu_next = beta1 * (1.0 - 0.5 * (0.96 ** ((step + 1) * psi)))
        mu_product.mul_(mu)
        mp = float(mu_product)
        return ((1 - beta2**step) ** 0.5, (lr * (1.0 - mu) / (1.0 - mp)) * -1,
                (lr * mu_next / (1.0 - mp * mu_next)) * -1)

    def _fused(self, kernel: Callable[..., None], p: Tensor, scalars: tuple[float, float, float],
               group: dict[str, Any]) -> None:
        """The step of one contiguous parameter in one compiled pass (:mod:`drystone.agents.kernels`)."""
        beta1, beta2 = group["betas"]
        lr, wd = group["lr"], group["weight_decay"]
        if group["decoupled_weight_decay"] and wd != 0:
            p.mul_(1 - lr * wd)
            wd = 0.0
        state = self.state[p]
        arrays = [t.detach().view(-1).numpy() for t in (p, p.grad, state["exp_avg"], state["exp_avg_sq"])]  # type: ignore[union-attr]
        kernel(*arrays, weight_decay=wd, beta1=beta1, beta2=beta2, eps=group["eps"],
               bias_correction_sqrt=scalars[0], step_grad=scalars[1], step_avg=scalars[2])
        # written through numpy: count the in-place change as torch's own operations would, so that a
        # backward through a graph that saved the old values still raises
        for t in (p, state["exp_avg"], state["exp_avg_sq"]):
            increment_version(t)

    def _multi_tensor(self, params: list[Tensor], scalars: list[tuple[float, float, float]],
                      group: dict[str, Any]) -> None:
        """The ``foreach`` NAdam of torch on ``params``, operation by operation."""
        beta1, beta2 = group["betas"]
        lr, wd, eps = group["lr"], group["weight_decay"], group["eps"]
        grads: list[Tensor] = [p.grad for p in params]  # type: ignore[misc]
        exp_avgs = [self.state[p]["exp_avg"] for p in params]
        exp_avg_sqs = [self.state[p]["exp_avg_sq"] for p in params]
        if wd != 0:
            if group["decoupled_weight_decay"]:
                torch._foreach_mul_(params, 1 - lr * wd)
            else:
                grads = list(torch._foreach_add(grads, params, alpha=wd))
        torch._foreach_lerp_(exp_avgs, grads, 1 - beta1)
        torch._foreach_mul_(exp_avg_sqs, beta2)
        torch._foreach_addcmul_(exp_avg_sqs, grads, grads, 1 - beta2)
        denoms = torch._foreach_sqrt(exp_avg_sqs)
        torch._foreach_div_(denoms, [s[0] for s in scalars])
        torch._foreach_add_(denoms, eps)
        torch._foreach_addcdiv_(params, grads, denoms, [s[1] for s in scalars])
        torch._foreach_addcdiv_(params, exp_avgs, denoms, [s[2] for s in scalars])

    def _blocked(self, p: Tensor, scalars: tuple[float, float, float], group: dict[str, Any], block: int,
                 scratch: dict[str, Tensor]) -> None:
        """The same operations on one large contiguous tensor, ``block`` elements at a time."""
        beta1, beta2 = group["betas"]
        lr, wd, eps = group["lr"], group["weight_decay"], group["eps"]
        bias_correction_sqrt, step_grad, step_avg = scalars
        decoupled = group["decoupled_weight_decay"]
        if decoupled and wd != 0:
            p.mul_(1 - lr * wd)
        state = self.state[p]
        flat = [t.view(-1) for t in (p, p.grad, state["exp_avg"], state["exp_avg_sq"])]  # type: ignore[union-attr]
        if "grad" not in scratch:
            scratch["grad"] = torch.empty(block, dtype=p.dtype)
            scratch["denom"] = torch.empty(block, dtype=p.dtype)
        n = p.numel()
        for start in range(0, n, block):
            size = min(block, n - start)
            param, grad, exp_avg, exp_avg_sq = (t[start:start + size] for t in flat)
            if wd != 0 and not decoupled:
                grad = torch.add(grad, param, alpha=wd, out=scratch["grad"][:size])
            exp_avg.lerp_(grad, 1 - beta1)
            exp_avg_sq.mul_(beta2)
            exp_avg_sq.addcmul_(grad, grad, value=1 - beta2)
            denom = torch.sqrt(exp_avg_sq, out=scratch["denom"][:size])
            denom.div_(bias_correction_sqrt)
            denom.add_(eps)
            param.addcdiv_(grad, denom, value=step_grad)
            param.addcdiv_(exp_avg, denom, value=step_avg)


class Learner(Protocol):
    """What the training loop needs from a learner."""

    def act(self, obs: Observations, mode: ActMode, generator: torch.Generator | None = None) -> Tensor:
        """``[B]`` long actions (indices into the network output)."""
        ...

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        """One gradient update; returns the metrics of the update."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Networks, targets, optimisers and any learned scalars."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        ...


__all__ = [
    "BLOCK_ELEMENTS",
    "SERIAL_BLOCK_ELEMENTS",
    "ActMode",
    "BlockedNAdam",
    "Learner",
    "acting_actor",
    "block_elements",
    "clip_and_norm",
    "evaluating",
    "frozen_copy",
    "module_device",
    "soft_update",
]
