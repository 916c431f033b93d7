"""Compiled elementwise kernels of the learners (numba), for what torch does in many passes.

:func:`nadam_step` is one NAdam step of one parameter tensor in a single pass over its four arrays
(parameter, gradient, both moments), where ``torch.optim.NAdam`` makes ten: the step of a
``64 512 × 64`` output layer takes about 3 ms instead of 17 ms block by block (one thread,
docs/performance.md "SAC updates").  Every operation is the one ATen's vectorised CPU kernels
compute, in the same order and rounding — fused multiply–adds where ATen uses them (the weight decay
``g + λθ``, ``lerp``, ``addcmul``), a rounded product, quotient and sum where it does not
(``addcdiv``) — except the square root, which is correctly rounded here while torch's (MKL's vector
library) is within one ulp of it.  So the step equals torch's operations with a correctly rounded
square root bit for bit, and torch's own NAdam to about one ulp (``tests/test_agents.py``).

This module imports numba; :class:`~drystone.agents.common.BlockedNAdam` falls back to torch's
operations where it cannot be imported.  Kernels are compiled on first use and cached on disk
(numba's ``cache=True``: the package's ``__pycache__`` or numba's user cache directory).
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numba.core import types
from numba.extending import intrinsic


@intrinsic
def _fma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:  # pragma: no cover - compiled
    """``a · b + c`` rounded once (LLVM's ``llvm.fma.f32``; one instruction on CPUs with FMA)."""
    sig = types.float32(types.float32, types.float32, types.float32)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.fma(*args)

    return sig, codegen


@numba.njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def _nadam(param: Any, grad: Any, exp_avg: Any, exp_avg_sq: Any, weight_decay: Any, one_minus_beta1: Any,
           beta2: Any, one_minus_beta2: Any, bias_correction_sqrt: Any, eps: Any, step_grad: Any,
           step_avg: Any) -> None:  # pragma: no cover - compiled
    for i in range(param.size):
        p = param[i]
        g = _fma(p, weight_decay, grad[i])                       # torch.add(grad, param, alpha=wd)
        m = exp_avg[i]
        m = _fma(one_minus_beta1, g - m, m)                      # exp_avg.lerp_(grad, 1 - β1)
        exp_avg[i] = m
        v = _fma(one_minus_beta2 * g, g, exp_avg_sq[i] * beta2)  # mul_(β2).addcmul_(g, g, 1 - β2)
        exp_avg_sq[i] = v
        d = np.float32(np.sqrt(v)) / bias_correction_sqrt + eps  # sqrt, div_, add_(eps)
        p = p + (step_grad * g) / d                              # addcdiv_(grad, denom, step_grad)
        param[i] = p + (step_avg * m) / d                        # addcdiv_(exp_avg, denom, step_avg)


def nadam_step(param: np.ndarray, grad: np.ndarray, exp_avg: np.ndarray, exp_avg_sq: np.ndarray, *,
               weight_decay: float, beta1: float, beta2: float, eps: float, bias_correction_sqrt: float,
               step_grad: float, step_avg: float) -> None:
    """One NAdam step, in place, of one parameter: ``param``, ``exp_avg``, ``exp_avg_sq`` updated.

    All four arrays are 1-D, C-contiguous ``float32`` of one length (views of the tensors'
    storage); ``grad`` is only read.  ``weight_decay`` is the L2 coefficient added to the gradient
    (``0`` for none, or for decoupled decay applied before); ``bias_correction_sqrt`` is
    ``√(1 − β2ᵗ)``; ``step_grad`` and ``step_avg`` are the (negative) step sizes of the gradient and
    of ``exp_avg`` of torch's NAdam at this step.  Every scalar is rounded to float32 first, as ATen
    does.
    """
    f = np.float32
    _nadam(param, grad, exp_avg, exp_avg_sq, f(weight_decay), f(1.0 - beta1), f(beta2), f(1.0 - beta2),
           f(bias_correction_sqrt), f(eps), f(step_grad), f(step_avg))


__all__ = ["nadam_step"]
